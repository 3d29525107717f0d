"""Bad case files give one clear message: file, field, line, value, what is allowed."""

from __future__ import annotations

import pytest

from debrisflow.config import schema
from debrisflow.config.loader import CaseError, load_case


def described(model, name: str) -> str:
    """The schema's description of a field (states unit, default, range)."""
    return model.model_fields[name].description

BASE = """\
title: error-message test case
dimension: 1
phases:
  solid:
    density: 2650
    basal: {law: coulomb, friction_angle_deg: 30}
  fluid:
    density: 1000
drag:
  law: anderson
  terminal_velocity: 1.0e-3
initial:
  - region:
      shape: interval
      x_min: 0.0
      x_max: 10.0
    height: 1.0
    porosity: 0.4
walls:
  - {type: point, x: 0.0}
numerics:
  particle_spacing: 0.1
  cfl: 0.4
time:
  end: 1.0
  snapshot_interval: 0.1
"""


def line_of(text: str, fragment: str) -> int:
    """1-based number of the first line containing ``fragment``."""
    for i, line in enumerate(text.splitlines(), start=1):
        if fragment in line:
            return i
    raise AssertionError(f"{fragment!r} not in the case text")


def write(tmp_path, text: str, name: str = "case.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path, overrides=()) -> str:
    with pytest.raises(CaseError) as info:
        load_case(path, overrides)
    message = str(info.value)
    assert "Traceback" not in message
    return message


def test_base_case_is_valid(tmp_path):
    loaded = load_case(write(tmp_path, BASE))
    assert loaded.case.numerics.cfl == 0.4


def test_unknown_top_level_key(tmp_path):
    text = BASE.replace("dimension: 1\n", "dimension: 1\ngravty: 9.8\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, 'gravty')}" in msg
    assert "unknown field 'gravty' at the top level" in msg
    assert "9.8" in msg  # the value given
    assert "did you mean 'gravity'?" in msg
    assert "dimension, gravity, bed, phases, drag, initial, walls, erosion, numerics, time, output" in msg


def test_unknown_nested_key(tmp_path):
    text = BASE.replace("  cfl: 0.4\n", "  cfl: 0.4\n  smoothing: 1.5\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, 'smoothing:')}" in msg
    assert "unknown field 'smoothing' in numerics" in msg
    assert "1.5" in msg
    assert "allowed fields of numerics:" in msg
    assert "particle_spacing" in msg and "smoothing_ratio" in msg


def test_unknown_key_in_list_item_of_union(tmp_path):
    text = BASE.replace("  - {type: point, x: 0.0}", "  - {type: point, x: 0.0, y: 1.0}")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert f"line {line_of(text, 'type: point')}" in msg
    assert "unknown field 'y' in walls[0]" in msg
    assert "allowed fields of walls[0]: type, x" in msg


def test_wrong_type(tmp_path):
    text = BASE.replace("particle_spacing: 0.1", "particle_spacing: ten cm")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, 'particle_spacing')}" in msg
    assert "numerics.particle_spacing = 'ten cm'" in msg
    assert "must be a valid number" in msg
    assert described(schema.Numerics, "particle_spacing") in msg


def test_out_of_range_value_names_the_range(tmp_path):
    text = BASE.replace("cfl: 0.4", "cfl: 9")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, 'cfl: 9')}: numerics.cfl = 9" in msg
    assert "allowed: 0 < cfl <= 1.4 with rk4" in msg  # the default integrator's stability limit
    assert described(schema.Numerics, "cfl") in msg  # states the default


def test_unknown_drag_law_lists_the_laws(tmp_path):
    text = BASE.replace("law: anderson", "law: stokes")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, 'law: stokes')}" in msg
    assert "drag.law = 'stokes'" in msg
    assert "allowed laws: none, darcy, anderson" in msg


def test_section_given_as_a_word(tmp_path):
    text = BASE.replace("drag:\n  law: anderson\n  terminal_velocity: 1.0e-3\n", "drag: darcy\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert f"line {line_of(text, 'drag: darcy')}: drag = 'darcy'" in msg
    assert "must be a section" in msg
    assert "law: <one of none, darcy, anderson>" in msg


def test_missing_required_field(tmp_path):
    text = BASE.replace("  end: 1.0\n", "")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert "time.end: required field 'end' is missing" in msg
    assert described(schema.Time, "end") in msg
    assert f"line {line_of(text, 'time:')}" in msg  # the section it is missing from


def test_missing_parameter_of_a_law(tmp_path):
    text = BASE.replace("  law: anderson\n  terminal_velocity: 1.0e-3\n", "  law: darcy\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert "drag.permeability: required field 'permeability' is missing" in msg
    assert described(schema.DarcyDrag, "permeability") in msg
    assert f"line {line_of(text, 'drag:')}" in msg


def test_yaml_syntax_error_gives_line_and_column(tmp_path):
    text = BASE.replace("  cfl: 0.4\n", "   cfl: 0.4\n")  # bad indentation
    path = write(tmp_path, text)
    msg = error_of(path)
    assert msg.startswith(f"YAML syntax error in file {path}, line {line_of(text, 'cfl: 0.4')}, column")
    assert "mapping values are not allowed here" in msg
    assert "   cfl: 0.4" in msg and "^" in msg  # the offending line is shown


def test_tab_indentation_hint(tmp_path):
    path = write(tmp_path, BASE.replace("  cfl: 0.4", "\tcfl: 0.4"))
    msg = error_of(path)
    assert "YAML syntax error" in msg and "spaces, not tabs" in msg


def test_2d_region_in_1d_case(tmp_path):
    text = BASE.replace(
        "      shape: interval\n      x_min: 0.0\n      x_max: 10.0\n",
        "      shape: rectangle\n      x_min: 0.0\n      x_max: 10.0\n      y_min: 0\n      y_max: 1\n",
    )
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert f"line {line_of(text, '- region:')}: initial[0]" in msg
    assert "got 'rectangle'" in msg
    assert "'interval'" in msg


def test_inverted_interval(tmp_path):
    text = BASE.replace("x_max: 10.0", "x_max: -1.0")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert f"line {line_of(text, 'region:')}: initial[0].region: x_max (-1.0) must be greater than x_min (0.0)" in msg


def test_duplicate_key(tmp_path):
    text = BASE.replace("  cfl: 0.4\n", "  cfl: 0.4\n  cfl: 0.8\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg
    assert "'numerics.cfl' is given twice, on lines" in msg


def test_several_errors_one_per_line(tmp_path):
    text = BASE.replace("cfl: 0.4", "cfl: -1").replace("density: 1000", "density: lots")
    text = text.replace("title:", "titel:")
    path = write(tmp_path, text)
    msg = error_of(path)
    lines = msg.splitlines()
    assert lines[0] == f"Invalid case file {path}: 3 problems"
    problems = [ln for ln in lines if ln.startswith("  - ")]
    assert len(problems) == 3
    # sorted by line
    assert "titel" in problems[0] and "phases.fluid.density" in problems[1] and "numerics.cfl" in problems[2]


def test_many_errors_are_capped(tmp_path):
    extra = "".join(f"  bogus_{i}: {i}\n" for i in range(15))
    path = write(tmp_path, BASE.replace("  cfl: 0.4\n", "  cfl: 0.4\n" + extra))
    msg = error_of(path)
    assert "15 problems" in msg.splitlines()[0]
    assert sum(ln.startswith("  - ") for ln in msg.splitlines()) == 10
    assert "... and 5 more" in msg


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert error_of(path) == f"case file not found: {path}"


def test_directory_instead_of_file(tmp_path):
    write(tmp_path, BASE, "mycase.yaml")
    msg = error_of(tmp_path)
    assert "is a directory, not a case file" in msg and "mycase.yaml" in msg


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n"])
def test_empty_file(tmp_path, text):
    path = write(tmp_path, text)
    msg = error_of(path)
    assert msg.startswith(f"case file {path} is empty")


def test_top_level_not_a_mapping(tmp_path):
    path = write(tmp_path, "- dimension: 1\n- phases: {}\n")
    msg = error_of(path)
    assert str(path) in msg
    assert "the top level must be a mapping of sections" in msg and "got a list" in msg


def test_bad_override_value_names_the_override(tmp_path):
    path = write(tmp_path, BASE)
    msg = error_of(path, ["numerics.cfl=9"])
    assert str(path) in msg
    assert "--set numerics.cfl=9: numerics.cfl = 9: above the stability limit of integrator 'rk4'" in msg
    assert "line" not in msg.splitlines()[1]  # not attributed to a file line


def test_override_of_unknown_key_is_an_unknown_field(tmp_path):
    path = write(tmp_path, BASE)
    msg = error_of(path, ["numerics.cfll=0.3"])
    assert "--set numerics.cfll=0.3: unknown field 'cfll' in numerics" in msg
    assert "did you mean 'cfl'?" in msg
    msg = error_of(path, ["time.stop.foo=1"])
    assert "--set time.stop.foo=1: unknown field 'foo' in time.stop" in msg
    assert "kinetic_energy_fraction, max_speed, min_time" in msg


def test_override_of_drag_law(tmp_path):
    path = write(tmp_path, BASE)
    msg = error_of(path, ["drag.law=stokes"])
    assert "--set drag.law=stokes: drag.law = 'stokes'" in msg
    assert "none, darcy, anderson" in msg
    msg = error_of(path, ["drag.law=darcy"])  # darcy needs its permeability
    assert "--set drag.law=darcy" in msg and "permeability" in msg


@pytest.mark.parametrize(
    "override, expected",
    [
        ("numerics.cfl", "expected KEY=VALUE"),
        ("=3", "expected KEY=VALUE"),
        ("numerics..cfl=3", "expected KEY=VALUE"),
        ("numerics.cfl=[1", "the value is not valid YAML"),
        ("initial.3.height=2", "initial has 1 item(s), so the index must be 0..0, got 3"),
        ("initial.height=2", "initial is a list; address an item by its index, e.g. initial.0.height"),
        ("numerics.cfl.x=2", "numerics.cfl is 0.4, not a section"),
    ],
)
def test_malformed_overrides(tmp_path, override, expected):
    msg = error_of(write(tmp_path, BASE), [override])
    assert expected in msg
    assert override.split("=")[0] in msg


WALL_2D = """\
dimension: 2
phases: {fluid: {density: 1000.0}}
initial:
  - region: {shape: rectangle, x_min: 0, x_max: 1, y_min: 0, y_max: 1}
    h_s: 0
    h_w: 1
walls:
  - {type: polyline, points: [[-1, -1], [3, -1], [3, 3]]}
numerics: {particle_spacing: 0.1}
time: {end: 0.1}
"""


@pytest.mark.parametrize("points, closed, pair", [
    ("[[-1, -1], [-1, -1], [3, -1]]", "false", "points 0 and 1"),
    ("[[-1, -1], [3, -1], [3, 3], [3, 3]]", "false", "points 2 and 3"),
    ("[[-1, -1], [3, -1], [3, 3], [-1, -1]]", "true", "points 3 and 0"),
])
def test_wall_with_a_zero_length_segment(tmp_path, points, closed, pair):
    """A repeated vertex (a segment of zero length) used to end the run in a
    ZeroDivisionError; now the case is refused, naming the wall, its line and
    the two points (a closed ring must not repeat its first point)."""
    text = WALL_2D.replace("points: [[-1, -1], [3, -1], [3, 3]]", f"points: {points}, closed: {closed}")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert str(path) in msg and f"line {line_of(text, 'polyline')}" in msg
    assert f"walls[0]: {pair} are the same point" in msg and "consecutive points must differ" in msg
    load_case(write(tmp_path, WALL_2D, "ok.yaml"))  # the same wall without the repeat is valid


@pytest.mark.parametrize("value", ["true", "false", "1.0"])
def test_dimension_is_not_a_boolean(tmp_path, value):
    """YAML true / false are not the dimensions 1 / 0 (true used to run as 1D), nor is 1.0."""
    text = BASE.replace("dimension: 1\n", f"dimension: {value}\n")
    path = write(tmp_path, text)
    msg = error_of(path)
    assert f"line {line_of(text, 'dimension:')}" in msg
    assert f"dimension = {value}" in msg and "must be the integer 1 or 2" in msg
