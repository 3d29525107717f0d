"""The corpus of bad inputs (issue 13): every one ends in one clear message
naming the file, the field and the value, with exit code 2 (or 1 for a run
that starts and then cannot go on), never a traceback, and the earlier
complete results in the output directory survive byte for byte.

Each entry runs ``debrisflow run`` (or ``postprocess`` / ``init``) in-process
on a variant of one small DTM case; the output directory holds a complete
run made once for the module. The faults of a running process (signals, full
disks, file-size limits) are in tests/test_results_isolation.py.
"""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from debrisflow.cli import app
from debrisflow.terrain import generated, write_geotiff

BASE = """dimension: 2
title: corpus
bed: {type: dtm, file: ramp.tif}
phases:
  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}
initial:
  - region: {shape: rectangle, x_min: -10, x_max: -4, y_min: -3, y_max: 3}
    h_s: 1.0
    h_w: 0.0
numerics: {particle_spacing: 1.0}
time: {end: 0.3}
output: {plots: false}
"""
TWO_PHASE = BASE.replace("phases:\n  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}\n",
                         "phases:\n  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}\n"
                         "  fluid: {density: 1000}\ndrag: {law: darcy, permeability: 1.0e-8}\n")
RASTER_REGION = "{shape: raster, thickness: REL}"


def _edit(old: str, new: str, base: str = BASE) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


def _heights(new: str) -> str:
    return _edit("    h_s: 1.0\n    h_w: 0.0\n", new)


def _region(new: str, heights: str = "    h_s: 1.0\n    h_w: 0.0\n") -> str:
    return _edit("  - region: {shape: rectangle, x_min: -10, x_max: -4, y_min: -3, y_max: 3}\n    h_s: 1.0\n"
                 "    h_w: 0.0\n", f"  - region: {new}\n{heights}")


def _raster_case(name: str) -> str:
    return _region(RASTER_REGION.replace("REL", name), "    porosity: 0.0\n")


BOMB = "".join(f"{a}: &{a} [{', '.join([f'*{p}'] * 9) if p else ', '.join(['x'] * 9)}]\n"
               for a, p in zip("abcdefghi", [None, *"abcdefgh"]))

#: (id, case text (str or bytes), --set overrides, exit code, fragments of the message)
RUN_CASES = [
    # the file itself
    ("nul-byte", BASE.replace("title: corpus", "title: cor\x00pus"), [], 2, ["holds a NUL byte", "line 2"]),
    ("latin-1", BASE.encode().replace(b"corpus", "d\xe9bris".encode("latin-1")), [], 2,
     ["is not UTF-8 text", "Save it as UTF-8"]),
    ("alias-bomb", BOMB + BASE, [], 2, ["expands to more than 100,000 values", "aliases"]),
    ("empty", "", [], 2, ["empty"]),
    ("only-comment", "# nothing here\n", [], 2, ["empty"]),
    ("unclosed-bracket", _edit("numerics: {particle_spacing: 1.0}", "numerics: {particle_spacing: 1.0"), [], 2,
     ["YAML syntax error", "line"]),
    ("tab-indent", _edit("    h_s: 1.0", "\th_s: 1.0"), [], 2, ["YAML", "tabs"]),
    ("top-level-list", "- dimension: 2\n", [], 2, ["list"]),
    ("duplicate-key", _edit("time: {end: 0.3}", "time: {end: 0.3}\ntime: {end: 1.0}"), [], 2,
     ["'time' is given twice"]),
    ("unknown-top-field", BASE + "colour: red\n", [], 2, ["unknown field 'colour'"]),
    # types and bounds
    ("dimension-3", _edit("dimension: 2", "dimension: 3"), [], 2, ["dimension = 3", "1 or 2"]),
    ("dimension-true", _edit("dimension: 2", "dimension: true"), [], 2, ["dimension = true", "integer 1 or 2"]),
    ("dimension-float", _edit("dimension: 2", "dimension: 2.0"), [], 2, ["dimension = 2.0", "integer 1 or 2"]),
    ("dimension-text", _edit("dimension: 2", "dimension: two"), [], 2, ["dimension = 'two'"]),
    ("plots-integer", _edit("output: {plots: false}", "output: {plots: 1}"), [], 2,
     ["output.plots = 1", "valid boolean"]),
    ("threads-float", _edit("numerics: {particle_spacing: 1.0}", "numerics: {particle_spacing: 1.0, threads: 1.5}"),
     [], 2, ["numerics.threads = 1.5"]),
    ("max-steps-text", _edit("time: {end: 0.3}", "time: {end: 0.3, max_steps: many}"), [], 2,
     ["time.max_steps = 'many'"]),
    ("gravity-1e308", BASE + "gravity: 1e308\n", [], 2, ["gravity = 1e+308", "less than or equal to 100"]),
    ("gravity-zero", BASE + "gravity: 0\n", [], 2, ["gravity = 0", "greater than 0"]),
    ("height-1e308", _heights("    h_s: 1e308\n    h_w: 0.0\n"), [], 2,
     ["initial[0].h_s = 1e+308", "less than or equal to 1000"]),
    ("height-negative", _heights("    h_s: -1.0\n    h_w: 0.0\n"), [], 2, ["initial[0].h_s = -1"]),
    ("speed-1e300", _heights("    h_s: 1.0\n    h_w: 0.0\n    velocity: [1e300, 0]\n"), [], 2,
     ["initial[0].velocity", "at most 1000 m/s"]),
    ("velocity-components", _heights("    h_s: 1.0\n    h_w: 0.0\n    velocity: [1.0]\n"), [], 2,
     ["initial[0].velocity needs 2 component(s), got 1"]),
    ("end-inf", _edit("time: {end: 0.3}", "time: {end: .inf}"), [], 2, ["time.end = inf", "finite"]),
    ("end-nan", _edit("time: {end: 0.3}", "time: {end: .nan}"), [], 2, ["time.end = nan", "finite"]),
    ("end-zero", _edit("time: {end: 0.3}", "time: {end: 0}"), [], 2, ["time.end = 0"]),
    ("end-missing", _edit("time: {end: 0.3}", "time: {snapshot_interval: 0.1}"), [], 2, ["end", "required"]),
    ("cfl-nan", _edit("numerics: {particle_spacing: 1.0}", "numerics: {particle_spacing: 1.0, cfl: .nan}"), [], 2,
     ["numerics.cfl = nan"]),
    ("cfl-9", _edit("numerics: {particle_spacing: 1.0}", "numerics: {particle_spacing: 1.0, cfl: 9}"), [], 2,
     ["numerics.cfl = 9"]),
    ("spacing-zero", _edit("particle_spacing: 1.0", "particle_spacing: 0"), [], 2,
     ["numerics.particle_spacing = 0"]),
    ("spacing-negative", _edit("particle_spacing: 1.0", "particle_spacing: -1"), [], 2,
     ["numerics.particle_spacing = -1"]),
    ("spacing-missing", _edit("numerics: {particle_spacing: 1.0}", "numerics: {cfl: 0.3}"), [], 2,
     ["particle_spacing", "required"]),
    ("spacing-1e-5-memory", _edit("particle_spacing: 1.0", "particle_spacing: 1.0e-5"), [], 2,
     ["numerics.particle_spacing = 1e-05 m means about", "of memory; this machine has", "available"]),
    ("snapshots-1e10-memory", _edit("time: {end: 0.3}", "time: {end: 1.0e9, snapshot_interval: 0.1}"), [], 2,
     ["time.snapshot_interval = 0.1 s with time.end = 1e+09 s means 1e+10 snapshots", "available"]),
    ("snapshot-interval-negative", _edit("time: {end: 0.3}", "time: {end: 0.3, snapshot_interval: -1}"), [], 2,
     ["time.snapshot_interval = -1"]),
    ("phases-missing", _edit("phases:\n  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}\n",
                             ""), [], 2, ["phases", "required"]),
    ("phases-empty", _edit("  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}",
                           "  {}"), [], 2, ["phases"]),
    ("density-negative", _edit("density: 2000", "density: -5"), [], 2, ["phases.solid.density = -5"]),
    ("density-text", _edit("density: 2000", "density: heavy"), [], 2, ["phases.solid.density = 'heavy'"]),
    ("friction-95", _edit("friction_angle_deg: 20", "friction_angle_deg: 95"), [], 2,
     ["phases.solid.basal.friction_angle_deg = 95"]),
    ("basal-law-unknown", _edit("law: coulomb, friction_angle_deg: 20", "law: glue"), [], 2,
     ["phases.solid.basal.law = 'glue'", "allowed"]),
    ("drag-law-unknown", TWO_PHASE.replace("law: darcy, permeability: 1.0e-8", "law: stokes"), [], 2,
     ["drag.law = 'stokes'", "allowed laws"]),
    ("darcy-permeability-missing", TWO_PHASE.replace("law: darcy, permeability: 1.0e-8", "law: darcy"), [], 2,
     ["drag.permeability", "required"]),
    ("fluid-height-without-fluid", _heights("    h_s: 1.0\n    h_w: 0.5\n"), [], 2,
     ["initial[0] has fluid (h_w = 0.5 m) but phases.fluid is absent"]),
    ("porosity-1.5", _heights("    height: 1.0\n    porosity: 1.5\n"), [], 2, ["initial[0].porosity = 1.5"]),
    ("height-and-h_s", _heights("    height: 1.0\n    porosity: 0.3\n    h_s: 1.0\n"), [], 2, ["initial[0]"]),
    ("initial-empty", _edit("initial:\n", "initial: []\nunused:\n"), [], 2, ["initial"]),
    ("region-inverted", _region("{shape: rectangle, x_min: -4, x_max: -10, y_min: -3, y_max: 3}"), [], 2,
     ["initial[0].region"]),
    ("region-interval-in-2d", _region("{shape: interval, x_min: -10, x_max: -4}"), [], 2,
     ["a 2D case takes rectangle, polygon or disk regions, got 'interval'"]),
    ("polygon-two-vertices", _region("{shape: polygon, vertices: [[0, 0], [1, 1]]}"), [], 2,
     ["initial[0].region.vertices"]),
    ("disk-radius-zero", _region("{shape: disk, center: [-7, 0], radius: 0}"), [], 2,
     ["initial[0].region.radius = 0"]),
    ("region-shape-unknown", _region("{shape: blob}"), [], 2, ["initial[0].region.shape = 'blob'"]),
    ("bed-type-unknown", _edit("bed: {type: dtm, file: ramp.tif}", "bed: {type: moon}"), [], 2,
     ["bed.type = 'moon'"]),
    ("plane-angle-95", _edit("bed: {type: dtm, file: ramp.tif}", "bed: {type: inclined_plane, angle_deg: 95}"),
     [], 2, ["bed.angle_deg = 95"]),
    ("wall-repeated-vertex", BASE + "walls:\n  - {type: polyline, points: [[0, -5], [0, -5], [0, 5]]}\n", [], 2,
     ["walls[0]: points 0 and 1 are the same point"]),
    ("wall-one-point", BASE + "walls:\n  - {type: polyline, points: [[0, -5]]}\n", [], 2, ["walls[0].points"]),
    ("front-threshold-negative", _edit("output: {plots: false}", "output: {plots: false, front_threshold: -1}"),
     [], 2, ["output.front_threshold = -1"]),
    ("monitor-interval-zero", _edit("output: {plots: false}", "output: {plots: false, monitor_interval: 0}"),
     [], 2, ["output.monitor_interval = 0"]),
    ("observed-angle-100", _edit("output: {plots: false}", "output: {plots: false, observed_travel_angle_deg: 100}"),
     [], 2, ["output.observed_travel_angle_deg = 100"]),
    ("empty-release", _heights("    h_s: 0.0\n    h_w: 0.0\n"), [], 2,
     ["case.yaml: the release is empty", "no region of initial gives a particle"]),
    # --set
    ("set-no-equals", BASE, ["time.end"], 2, ["bad --set 'time.end'", "KEY=VALUE"]),
    ("set-unknown-path", BASE, ["time.finish=3"], 2, ["--set time.finish=3", "unknown field 'finish'"]),
    ("set-bad-yaml", BASE, ["time.end=[1"], 2, ["bad --set time.end=[1", "not valid YAML"]),
    ("set-bad-value", BASE, ["numerics.cfl=-1"], 2, ["--set numerics.cfl=-1", "numerics.cfl = -1"]),
    ("set-index-out-of-range", BASE, ["initial.5.h_s=1"], 2, ["initial.5"]),
    ("set-alias-bomb", BASE, ["title=" + "[&a [x,x,x,x,x,x,x,x,x,x], &b [*a,*a,*a,*a,*a,*a,*a,*a,*a,*a], "
                                       "&c [*b,*b,*b,*b,*b,*b,*b,*b,*b,*b], &d [*c,*c,*c,*c,*c,*c,*c,*c,*c,*c],"
                                       " &e [*d,*d,*d,*d,*d,*d,*d,*d,*d,*d]]"], 2,
     ["the value expands to more than 100,000 values"]),
    ("set-viscosity-type-unknown", BASE, ["numerics.viscosity.type=sticky"], 2,
     ["numerics.viscosity.type = 'sticky'", "allowed types: monaghan, none"]),
    # terrain and release files
    ("dtm-missing", _edit("file: ramp.tif", "file: nowhere.tif"), [], 2, ["nowhere.tif: bed.file: no such file"]),
    ("dtm-not-a-raster", _edit("file: ramp.tif", "file: notes.tif"), [], 2,
     ["notes.tif: bed.file: not a raster rasterio can read"]),
    ("dtm-truncated", _edit("file: ramp.tif", "file: truncated.tif"), [], 2,
     ["truncated.tif: bed.file:", "truncated or damaged"]),
    ("dtm-infinite-cells", _edit("file: ramp.tif", "file: infinite.tif"), [], 2,
     ["infinite.tif: bed.file: 6 cells are infinite", "finite or NODATA"]),
    ("dtm-geographic", _edit("file: ramp.tif", "file: geographic.tif"), [], 2,
     ["geographic.tif", "geographic (degrees)"]),
    ("dtm-no-crs", _edit("file: ramp.tif", "file: nocrs.tif"), [], 2, ["nocrs.tif: bed.file has no CRS", "bed.crs"]),
    ("dtm-in-1d", _region("{shape: interval, x_min: -10, x_max: -4}", "    h_s: 1.0\n    h_w: 0.0\n").replace(
        "dimension: 2", "dimension: 1"), [], 2, ["dtm"]),
    ("release-outside-dtm", _region("{shape: rectangle, x_min: 500, x_max: 510, y_min: -3, y_max: 3}"), [], 2,
     ["initial[0]", "DTM"]),
    ("release-raster-missing", _raster_case("absent.tif"), [], 2,
     ["absent.tif: initial[0].region.thickness: no such file"]),
    ("release-raster-truncated", _raster_case("release_truncated.tif"), [], 2,
     ["release_truncated.tif: initial[0].region.thickness:", "truncated or damaged"]),
    ("release-raster-negative", _raster_case("release_negative.tif"), [], 2,
     ["release_negative.tif: initial[0].region.thickness: 9 cells have negative thickness"]),
    ("release-raster-all-zero", _raster_case("release_zero.tif"), [], 2, ["release_zero.tif", "initial[0]"]),
    ("release-polygons-missing", _region("{shape: polygons, file: absent.gpkg}", "    height: 1.0\n    porosity: 0\n"),
     [], 2, ["absent.gpkg: initial[0].region.file: no such file"]),
    ("release-polygons-not-vector", _region("{shape: polygons, file: notes.tif}", "    height: 1.0\n    porosity: 0\n"),
     [], 2, ["notes.tif", "initial[0].region"]),
]


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """The folder of the case files and rasters, and an output directory
    holding a complete run of BASE."""
    import rasterio

    root = tmp_path_factory.mktemp("corpus")
    ramp = generated(lambda X, Y: 0.3 * np.logaddexp(0.0, -X / 3.0) * 3.0, (-20.0, 20.0), (-10.0, 10.0), 1.0)
    write_geotiff(root / "ramp.tif", ramp)
    data = (root / "ramp.tif").read_bytes()
    (root / "truncated.tif").write_bytes(data[: len(data) // 2])
    (root / "notes.tif").write_text("field notes, not a raster\n")
    with rasterio.open(root / "ramp.tif") as src:
        profile, z = src.profile, src.read(1)
    bad = z.copy()
    bad[3:5, 3:6] = np.inf
    with rasterio.open(root / "infinite.tif", "w", **profile) as dst:
        dst.write(bad, 1)
    with rasterio.open(root / "geographic.tif", "w", **{**profile, "crs": "EPSG:4326"}) as dst:
        dst.write(z, 1)
    with rasterio.open(root / "nocrs.tif", "w", **{**profile, "crs": None}) as dst:
        dst.write(z, 1)
    release = np.zeros_like(z)
    release[7:13, 10:16] = 1.0
    for name, values in (("release.tif", release), ("release_zero.tif", np.zeros_like(z)),
                         ("release_negative.tif", np.where(release > 0, release, 0.0) - 2.0 * (
                             (np.arange(z.size).reshape(z.shape) % 97) == 0))):
        with rasterio.open(root / name, "w", **{**profile, "nodata": None}) as dst:
            dst.write(values.astype(np.float32), 1)
    rel = (root / "release.tif").read_bytes()
    (root / "release_truncated.tif").write_bytes(rel[: len(rel) // 2])
    out = root / "out"
    (root / "base.yaml").write_text(BASE)
    result = CliRunner().invoke(app, ["run", str(root / "base.yaml"), "--output", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    return root, out


def _tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _invoke(args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    text = result.output + (result.stderr if result.stderr_bytes is not None and result.stderr not in result.output
                            else "")
    return result, text


def _check(result, text, code, fragments):
    assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
        f"raised {result.exception!r}:\n{text}")
    assert "Traceback" not in text, text
    assert result.exit_code == code, text
    for fragment in fragments:
        assert fragment in text, f"{fragment!r} not in:\n{text}"


@pytest.mark.parametrize("name, text, overrides, code, fragments", RUN_CASES, ids=[c[0] for c in RUN_CASES])
def test_bad_case_input(corpus, name, text, overrides, code, fragments):
    root, out = corpus
    before = _tree(out)
    case = root / "case.yaml"
    case.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    result, message = _invoke(["run", case, "--output", out, "--quiet", *sum((["--set", s] for s in overrides), [])])
    _check(result, message, code, fragments)
    assert str(case) in message or str(root) in message or "--set" in message, message  # the file (or --set) named
    assert _tree(out) == before  # the earlier complete results survive


def test_a_case_file_that_is_missing_or_a_folder(corpus):
    root, out = corpus
    before = _tree(out)
    result, text = _invoke(["run", root / "absent.yaml", "--output", out])
    _check(result, text, 2, [f"case file not found: {root / 'absent.yaml'}"])
    result, text = _invoke(["run", root, "--output", out])
    _check(result, text, 2, [f"{root} is a directory, not a case file"])
    assert _tree(out) == before


def test_a_case_file_too_large(corpus):
    root, out = corpus
    big = root / "big.yaml"
    big.write_text(BASE + "# " + "x" * (1 << 20) + "\n")
    before = _tree(out)
    result, text = _invoke(["run", big, "--output", out])
    _check(result, text, 2, [f"case file {big} is", "more than a case file holds"])
    assert _tree(out) == before


def test_an_output_directory_that_is_a_file(corpus):
    root, out = corpus
    (root / "case.yaml").write_text(BASE)
    (root / "plain_file").write_text("x")
    result, text = _invoke(["run", root / "case.yaml", "--output", root / "plain_file"])
    _check(result, text, 2, [f"output directory {root / 'plain_file'} exists and is not a directory"])
    assert (root / "plain_file").read_text() == "x"


def test_warnings_for_inputs_that_run(corpus):
    """Inputs that are legal but surprising run, with one warning each: a
    spacing larger than the region, 50,000 snapshots, NaN holes inside a
    release raster (with their count and the volume they leave out)."""
    import rasterio

    root, _ = corpus
    with rasterio.open(root / "release.tif") as src:
        profile, values = src.profile, src.read(1)
    values[9:11, 12:14] = np.nan
    with rasterio.open(root / "release_holes.tif", "w", **profile) as dst:
        dst.write(values, 1)
    for name, text, warning in [
        ("coarse", _edit("particle_spacing: 1.0", "particle_spacing: 5.0"),
         "initial[0].region is 6 m across, less than two particle spacings (numerics.particle_spacing = 5 m)"),
        ("snapshots", _edit("time: {end: 0.3}", "time: {end: 0.3, snapshot_interval: 6.0e-6}"),
         "means 5e+04 snapshots"),
        ("holes", _raster_case("release_holes.tif"),
         "initial[0].region.thickness: 4 cells without a value (NaN or NODATA) lie inside the release; they are "
         "taken as 0 m, leaving out about 4 m3"),
    ]:
        case = root / f"{name}.yaml"
        case.write_text(text if name != "snapshots" else text.replace("end: 0.3,", "end: 0.3,"))
        args = ["run", case, "--output", root / f"out_{name}", "--quiet"]
        if name == "snapshots":
            args += ["--set", "time.max_steps=2"]  # the warning is given before the run: two steps suffice
        result, message = _invoke(args)
        assert "Traceback" not in message and warning in message, message
        assert result.exit_code in (0, 1), message


# ------------------------------------------------------------------ postprocess
def _damaged(folder: Path, data: bytes) -> Path:
    folder.mkdir()
    (folder / "snapshots.h5").write_bytes(data)
    return folder


def test_postprocess_of_damaged_result_files(corpus):
    """Truncated, empty, text and header-damaged snapshot files: exit 2, the
    file named, no report written. Bytes flipped anywhere in the data: exit 0
    (undamaged metadata) or 2, never a traceback."""
    root, out = corpus
    good = (out / "snapshots.h5").read_bytes()
    head = bytearray(good)
    for k in range(100, 164):
        head[k] ^= 0x5A
    for name, data, reason in [("truncated", good[: len(good) // 3], "truncated file"),
                               ("zero", b"", "file signature not found"),
                               ("text", b"not hdf5\n", "file signature not found"),
                               ("header", bytes(head), "cannot be read as HDF5")]:
        folder = _damaged(root / f"pp_{name}", data)
        result, text = _invoke(["postprocess", folder])
        _check(result, text, 2, [str(folder / "snapshots.h5"), reason])
        assert not (folder / "report.json").exists()
    rng = np.random.default_rng(13)
    for trial in range(6):
        flipped = bytearray(good)
        for k in rng.integers(0, len(good), 8):
            flipped[k] ^= 0xFF
        folder = _damaged(root / f"pp_flip{trial}", bytes(flipped))
        result, text = _invoke(["postprocess", folder])
        assert "Traceback" not in text and result.exit_code in (0, 2), text
        if result.exit_code == 2:
            assert str(folder / "snapshots.h5") in text, text


def test_postprocess_of_folders_without_results(corpus):
    root, _ = corpus
    result, text = _invoke(["postprocess", root / "nowhere"])
    _check(result, text, 2, [f"no results: {root / 'nowhere'} does not exist"])
    (root / "pp_empty").mkdir()
    result, text = _invoke(["postprocess", root / "pp_empty"])
    _check(result, text, 2, ["neither snapshots.h5 nor incomplete/snapshots.partial.h5 is in"])
    result, text = _invoke(["postprocess", root / "ramp.tif"])
    _check(result, text, 2, ["is not a directory"])
    assert not (root / "pp_empty" / "report.json").exists()


def test_postprocess_of_an_hdf5_file_of_another_program(corpus):
    import h5py

    root, _ = corpus
    folder = root / "pp_foreign"
    folder.mkdir()
    with h5py.File(folder / "snapshots.h5", "w") as f:
        f["data"] = np.arange(3)
    result, text = _invoke(["postprocess", folder])
    _check(result, text, 2, [str(folder / "snapshots.h5"), "not debrisflow results"])
    assert not (folder / "report.json").exists()


# ------------------------------------------------------------------ init
def test_init_refuses_to_overwrite_and_unknown_cases(corpus):
    root, _ = corpus
    target = root / "mine.yaml"
    target.write_text("keep me\n")
    result, text = _invoke(["init", target])
    _check(result, text, 2, [str(target), "--force"])
    assert target.read_text() == "keep me\n"
    result, text = _invoke(["init", root / "new.yaml", "--case", "paper/no_such_case"])
    _check(result, text, 2, ["no_such_case"])
    assert not (root / "new.yaml").exists()


def test_run_with_jobs_zero(corpus):
    root, _ = corpus
    result, text = _invoke(["run", root / "base.yaml", "--jobs", "0"])
    assert result.exit_code == 2 and "Traceback" not in text and "--jobs" in text, text


def test_the_corpus_is_large_enough():
    """Issue 13 asks for at least 80 bad inputs and faults: the run cases here,
    the other tests of this file (about 25 more inputs) and the faults of
    tests/test_results_isolation.py."""
    assert len(RUN_CASES) >= 80
    assert len({c[0] for c in RUN_CASES}) == len(RUN_CASES)
