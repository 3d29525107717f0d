"""The template case and the shipped cases written by `debrisflow init`."""

from __future__ import annotations

import pytest

from debrisflow.config import templates
from debrisflow.config.loader import CaseError, load_case


def test_template_is_a_valid_small_two_phase_dam_break(tmp_path):
    path = templates.write_template(tmp_path / "case.yaml")
    assert path == tmp_path / "case.yaml"
    case = load_case(path).case
    assert case.dimension == 1 and case.bed.type == "horizontal"
    assert case.phases.solid is not None and case.phases.fluid is not None
    assert case.drag.law == "anderson" and case.drag.terminal_velocity == 1e-3
    assert case.phases.solid.basal.law == "coulomb" and case.phases.solid.basal.friction_angle_deg == 30
    assert case.numerics.particle_spacing == 0.1 and case.time.end == 1.0
    assert case.time.snapshot_interval is not None and len(case.walls) >= 1


def test_template_is_commented():
    text = templates.TEMPLATE_PATH.read_text()
    for section in ("dimension", "bed", "phases", "drag", "initial", "walls", "numerics", "time", "output"):
        i = text.index(f"\n{section}:")
        before = text[:i].rstrip().splitlines()[-1]
        assert before.lstrip().startswith("#"), f"section {section} has no comment above it"
    for unit in ("(m)", "(s)", "(kg/m^3)", "(deg)", "(m/s)"):
        assert unit in text


def test_refuses_to_overwrite(tmp_path):
    target = tmp_path / "case.yaml"
    target.write_text("mine\n")
    with pytest.raises(CaseError, match="exists; use --force"):
        templates.write_template(target)
    assert target.read_text() == "mine\n"
    templates.write_template(target, force=True)
    assert target.read_text() == templates.TEMPLATE_PATH.read_text()


def test_into_a_directory(tmp_path):
    assert templates.write_template(tmp_path) == tmp_path / "case.yaml"


def make_cases(root):
    (root / "paper").mkdir(parents=True)
    (root / "paper" / "dambreak.yaml").write_text(
        'title: "Paper dam break"\noutput: {directory: ../runs/dambreak}\n'
    )
    (root / "verification").mkdir()
    (root / "verification" / "ritter.yml").write_text("title: Ritter\n")
    (root / "notes.txt").write_text("not a case\n")
    return root


def test_list_and_write_shipped_cases(tmp_path):
    root = make_cases(tmp_path / "cases")
    cases = templates.list_shipped_cases(root)
    assert [c.name for c in cases] == ["template", "paper/dambreak", "verification/ritter"]
    assert cases[1].title == "Paper dam break"
    out = templates.write_template(tmp_path / "elsewhere" / "c.yaml", "paper/dambreak", root=root)
    # copied verbatim: relative paths stay relative to the case file
    assert out.read_text() == (root / "paper" / "dambreak.yaml").read_text()
    assert templates.write_template(tmp_path, "paper/dambreak.yaml", root=root) == tmp_path / "dambreak.yaml"
    with pytest.raises(CaseError, match="no shipped case named 'paper/nope'.*paper/dambreak"):
        templates.write_template(tmp_path / "x.yaml", "paper/nope", root=root)


def test_installed_package_without_cases_lists_the_template(tmp_path):
    cases = templates.list_shipped_cases(tmp_path / "missing")
    assert [c.name for c in cases] == ["template"]
    assert cases[0].title


def test_repository_cases_are_valid():
    """Every shipped case (and the template) validates; load_case raises
    CaseError with the reason otherwise."""
    import pathlib

    shipped = templates.list_shipped_cases(pathlib.Path(__file__).resolve().parents[1] / "cases")
    assert len(shipped) > 10  # the template, cases/paper and cases/verification
    for c in shipped:
        loaded = load_case(c.path)
        assert loaded.case.title, c.name


def test_a_shipped_case_written_elsewhere_keeps_its_data(tmp_path):
    """`debrisflow init --case terrain/ryggfonn` into another folder: its DTM
    and release paths become absolute (they named files relative to the
    repository's cases/), so the copy loads where it was written."""
    shipped = next(c for c in templates.list_shipped_cases() if c.name == "terrain/ryggfonn")
    written = templates.write_template(tmp_path / "mine.yaml", "terrain/ryggfonn")
    text = written.read_text()
    assert "../../../shared/data/ryggfonn/dtm.tif" in shipped.path.read_text()
    dtm = (shipped.path.parent / "../../../shared/data/ryggfonn/dtm.tif").resolve()
    assert f"file: {dtm}" in text
    for line in text.splitlines():  # no relative data path is left
        assert "../" not in line.split("#")[0], line
    if not dtm.is_file():
        pytest.skip(f"{dtm} is absent (../shared/data is not on this machine): the case cannot be loaded")
    load_case(written)
    again = templates.write_template(shipped.path.parent / "copy_in_place.yaml", "terrain/ryggfonn")
    try:  # in the shipped case's own folder the text stays as it is
        assert again.read_text() == shipped.path.read_text()
    finally:
        again.unlink()
