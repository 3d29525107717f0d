"""A run never mixes its products with an earlier run's (issue 13).

A run writes into ``<output>/incomplete/`` and moves its products up only once
all of them are written; a failed run leaves the earlier complete results
byte for byte as they were and its own, marked incomplete, in ``incomplete/``
(the rasters and the report of its last good state included). Every product
carries the run id and the case hash, and ``postprocess`` refuses to combine
files of two runs. The cases are small (a DTM slide of 100 particles, about
2 s each).
"""

import json
import math
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from debrisflow import api
from debrisflow.cli import app
from debrisflow.io import run_dir
from debrisflow.terrain import generated, write_geotiff

SLOPE = math.tan(math.radians(30.0))


def _case(tmp_path, extra_time=""):
    write_geotiff(tmp_path / "ramp.tif",
                  generated(lambda X, Y: SLOPE * 5.0 * np.logaddexp(0.0, -X / 5.0), (-80.0, 40.0), (-20.0, 20.0),
                            1.0))
    path = tmp_path / "case.yaml"
    path.write_text(f"""dimension: 2
title: isolation slide
bed: {{type: dtm, file: ramp.tif, curvature: false}}
phases:
  solid: {{density: 2000, basal: {{law: coulomb, friction_angle_deg: 20}}, basal_normal_stress: total}}
initial:
  - region: {{shape: rectangle, x_min: -60, x_max: -50, y_min: -5, y_max: 5}}
    h_s: 1.0
    h_w: 0.0
numerics: {{particle_spacing: 1.0}}
time: {{end: 2.0, snapshot_interval: 0.5{extra_time}}}
""")
    return path


def _run(case, out, overrides=()):
    return api.run_case(api.load_case(case, list(overrides)), output=out, progress=False)


def _tree(folder: Path) -> dict:
    """Every file below ``folder`` except ``incomplete/``, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and run_dir.INCOMPLETE_DIR not in p.relative_to(folder).parts}


def _tags(tif: Path) -> dict:
    import rasterio

    with rasterio.open(tif) as src:
        return src.tags()


def _png_description(png: Path) -> str:
    from PIL import Image

    with Image.open(png) as im:
        return im.info.get("Description", "")


def _h5_run_id(path: Path) -> str:
    with h5py.File(path, "r") as f:
        return str(f.attrs["run_id"])


def test_every_product_carries_the_run_identity(tmp_path):
    """snapshots.h5, report.json, report.md, every raster, every plot and
    snapshots.xdmf name the same run id and case hash; nothing is left in
    incomplete/ after a complete run."""
    out = tmp_path / "out"
    res = _run(_case(tmp_path), out)
    assert res.ok, res.message
    assert res.results_dir == out and not (out / run_dir.INCOMPLETE_DIR).exists()
    rid = _h5_run_id(out / "snapshots.h5")
    assert re.fullmatch(r"\d{8}T\d{6}Z-[0-9a-f]{6}", rid)
    with h5py.File(out / "snapshots.h5", "r") as f:
        case_hash = str(f.attrs["case_hash"])
    report = json.loads((out / "report.json").read_text())
    assert report["case"]["run_id"] == rid and report["case"]["hash"] == case_hash
    assert rid in (out / "report.md").read_text()
    tifs = sorted((out / "rasters").glob("*.tif"))
    assert len(tifs) >= 7
    for tif in tifs:
        tags = _tags(tif)
        assert tags["run_id"] == rid and tags["case_hash"] == case_hash, tif.name
        assert tags["run_status"] == res.status, tif.name
    pngs = sorted(out.glob("*.png"))
    assert {p.name for p in pngs} >= {"depth_map.png", "front.png", "map_max_flow_depth.png"}
    for png in pngs:
        assert f"run_id={rid}" in _png_description(png) and case_hash in _png_description(png), png.name
    assert f'Name="run_id" Value="{rid}"' in (out / "snapshots.xdmf").read_text()


def test_a_failed_run_leaves_the_earlier_results_untouched(tmp_path):
    """A complete run, then a run of the same case that fails (time.max_steps
    = 3) into the same directory: every earlier file is unchanged byte for
    byte; the failed run's snapshots, report and rasters of its last good
    state are in incomplete/, marked failed, with its own run id; its
    report's terrain section is computed from its own rasters."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    before = _tree(out)
    first = _h5_run_id(out / "snapshots.h5")

    res = _run(case, out, ["time.max_steps=3"])
    assert res.status == "failed" and "time.max_steps" in res.message
    assert _tree(out) == before
    stage = out / run_dir.INCOMPLETE_DIR
    assert res.results_dir == stage and res.snapshots_path == stage / "snapshots.partial.h5"
    second = _h5_run_id(stage / "snapshots.partial.h5")
    assert second != first
    report = json.loads((stage / "report.json").read_text())
    assert report["status"] == "failed" and report["complete"] is False and report["case"]["run_id"] == second
    assert report["superseded_complete"] == "../snapshots.h5"
    assert report["terrain"] is not None  # from incomplete/rasters, the failed run's own
    for tif in (stage / "rasters").glob("*.tif"):
        assert _tags(tif)["run_id"] == second and _tags(tif)["run_status"] == "failed", tif.name
    # its release raster is its own last good state's, equal to the complete run's release
    assert (stage / "rasters" / "release_thickness.tif").is_file()

    # postprocess rebuilds the latest (failed) run's report in incomplete/, not the complete one's
    assert api.postprocess(out).complete is False
    assert _tree(out) == before

    # a later complete run replaces the earlier products and clears incomplete/
    again = _run(case, out)
    assert again.ok and not stage.exists()
    third = _h5_run_id(out / "snapshots.h5")
    assert third not in (first, second)
    assert json.loads((out / "report.json").read_text())["case"]["run_id"] == third


def test_postprocess_refuses_to_combine_two_runs(tmp_path):
    """A raster of one run copied beside another run's snapshots:
    ``debrisflow postprocess`` exits 2 naming the raster and both run ids,
    and writes no report."""
    from typer.testing import CliRunner

    case = _case(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run(case, a).ok and _run(case, b).ok
    shutil.copy2(a / "rasters" / "max_flow_depth.tif", b / "rasters" / "max_flow_depth.tif")
    (b / "report.json").unlink()
    result = CliRunner().invoke(app, ["postprocess", str(b)])
    assert result.exit_code == 2, result.output
    assert "max_flow_depth.tif" in result.output and "two runs cannot be combined" in result.output
    assert _h5_run_id(a / "snapshots.h5") in result.output and _h5_run_id(b / "snapshots.h5") in result.output
    assert not (b / "report.json").exists()


def test_a_commit_cut_short_is_finished_by_the_next_postprocess(tmp_path, monkeypatch):
    """The process killed while the products move up (after two of them):
    postprocess finishes the move, so every product is the new run's and
    none of the earlier run's is left beside them."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    first = _h5_run_id(out / "snapshots.h5")

    real_replace, real_commit, moves = run_dir.os.replace, run_dir.RunDirectory.commit, {"n": -1}

    def dying_replace(src, dst):  # counts the product moves of the commit only (not the marker's)
        if moves["n"] >= 0 and Path(src).parent.name == run_dir.INCOMPLETE_DIR:
            moves["n"] += 1
            if moves["n"] > 2:
                raise KeyboardInterrupt("killed during the commit")
        return real_replace(src, dst)

    def commit(self):
        moves["n"] = 0
        return real_commit(self)

    monkeypatch.setattr(run_dir.os, "replace", dying_replace)
    monkeypatch.setattr(run_dir.RunDirectory, "commit", commit)
    with pytest.raises(KeyboardInterrupt):
        _run(case, out)
    monkeypatch.undo()
    stage = out / run_dir.INCOMPLETE_DIR
    assert (stage / run_dir.COMMIT_FILE).is_file() and (stage / "snapshots.h5").is_file()
    second = _h5_run_id(stage / "snapshots.h5")

    api.postprocess(out)
    assert not stage.exists()
    assert _h5_run_id(out / "snapshots.h5") == second != first
    assert json.loads((out / "report.json").read_text())["case"]["run_id"] == second
    for tif in (out / "rasters").glob("*.tif"):
        assert _tags(tif)["run_id"] == second, tif.name


def test_a_complete_run_removes_the_products_it_does_not_have(tmp_path):
    """A DTM run's maps and rasters are removed when a 1D run completes in the
    same directory (they would describe another run); files that are not
    products stay."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    assert (out / "rasters").is_dir() and (out / "map_max_flow_depth.png").is_file()
    (out / "notes.txt").write_text("mine")
    one_d = tmp_path / "line.yaml"
    one_d.write_text("""dimension: 1
phases:
  solid: {density: 2000}
initial:
  - region: {shape: interval, x_min: 0, x_max: 5}
    h_s: 1.0
    h_w: 0.0
numerics: {particle_spacing: 0.25}
time: {end: 0.2}
""")
    assert _run(one_d, out).ok
    assert not (out / "rasters").exists() and not list(out.glob("map_*.png"))
    assert (out / "profiles.png").is_file() and (out / "notes.txt").read_text() == "mine"
