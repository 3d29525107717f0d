"""load_case: overrides, the canonical YAML and its hash, paths."""

from __future__ import annotations

import hashlib

import yaml

from debrisflow.config.loader import LineLoader, load_case

from test_config_errors import BASE, write


def test_loaded_case_fields(tmp_path):
    path = write(tmp_path, BASE)
    loaded = load_case(str(path))
    assert loaded.path == path.resolve() and loaded.path.is_absolute()
    assert loaded.directory == path.resolve().parent
    assert loaded.output_dir == path.resolve().parent / "results"
    assert loaded.source_text == BASE
    # canonical YAML: defaults filled, validates to the same case, hashed
    assert loaded.yaml_text == yaml.safe_dump(loaded.case.model_dump(mode="json"), sort_keys=False)
    assert "smoothing_ratio: 1.0" in loaded.yaml_text
    assert loaded.case_hash == hashlib.sha256(loaded.yaml_text.encode("utf-8")).hexdigest()
    assert load_case(path).case_hash == loaded.case_hash


def test_hash_ignores_comments_and_layout_but_not_values(tmp_path):
    a = load_case(write(tmp_path, BASE, "a.yaml"))
    b = load_case(write(tmp_path, "# a comment\n" + BASE.replace("cfl: 0.4", "cfl: 0.40  # same"), "b.yaml"))
    c = load_case(write(tmp_path, BASE.replace("cfl: 0.4", "cfl: 0.5"), "c.yaml"))
    assert a.case_hash == b.case_hash != c.case_hash


def test_overrides_used_by_scripts(tmp_path):
    path = write(tmp_path, BASE)
    loaded = load_case(path, ["time.end=2", "numerics.particle_spacing=0.01"])
    assert loaded.case.time.end == 2.0
    assert loaded.case.numerics.particle_spacing == 0.01
    assert loaded.overrides == ("time.end=2", "numerics.particle_spacing=0.01")
    assert "end: 2.0" in loaded.yaml_text
    assert loaded.case_hash != load_case(path).case_hash
    # the file itself is untouched
    assert path.read_text() == BASE


def test_changing_a_law_drops_the_old_laws_fields(tmp_path):
    path = write(tmp_path, BASE)
    assert load_case(path, ["drag.law=none"]).case.drag.law == "none"
    # the new law's own fields are kept, whatever the order
    case = load_case(path, ["drag.permeability=1.0e-8", "drag.law=darcy"]).case
    assert case.drag.law == "darcy" and case.drag.permeability == 1.0e-8
    case = load_case(path, ["phases.solid.basal.law=none"]).case
    assert case.phases.solid.basal.law == "none"


def test_overrides_of_lists_sections_and_new_sections(tmp_path):
    loaded = load_case(write(tmp_path, BASE), [
        "initial.0.height=3",
        "initial.0.velocity=[0.5]",
        "time.stop.min_time=0.5",
        "output.plots=false",
        "walls=[]",
        "drag={law: darcy, permeability: 1.0e-8}",
    ])
    case = loaded.case
    assert case.initial[0].height == 3.0
    assert case.initial[0].velocity == [0.5]
    assert case.time.stop.min_time == 0.5
    assert case.output.plots is False
    assert case.walls == []
    assert case.drag.law == "darcy" and case.drag.permeability == 1.0e-8


def test_later_override_wins(tmp_path):
    loaded = load_case(write(tmp_path, BASE), ["time.end=2", "time.end=3"])
    assert loaded.case.time.end == 3.0


def test_line_loader_records_keys_and_items():
    text = "a: 1\nb:\n  c: [1, 2]\n  d:\n    - x: 1\n    - x: 2\n"
    loader = LineLoader(text)
    try:
        data = loader.get_single_data()
    finally:
        loader.dispose()
    assert data == {"a": 1, "b": {"c": [1, 2], "d": [{"x": 1}, {"x": 2}]}}
    assert loader.lines[("a",)] == 1
    assert loader.lines[("b", "c")] == 3
    assert loader.lines[("b", "d", 1)] == 6
    assert loader.lines[("b", "d", 1, "x")] == 6
