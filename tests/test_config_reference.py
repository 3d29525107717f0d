"""docs/case_reference.md is generated from the schema and must be current."""

from __future__ import annotations

from debrisflow.config import bed, regions, schema
from debrisflow.config.reference import DOC_PATH, render_reference


def test_committed_reference_is_current():
    assert DOC_PATH.exists(), "run: python -m debrisflow.config.reference --write"
    assert DOC_PATH.read_text(encoding="utf-8") == render_reference(), (
        "docs/case_reference.md is stale: run python -m debrisflow.config.reference --write"
    )


def test_reference_covers_every_field_and_kind():
    text = render_reference()
    for model in (schema.Case, schema.Numerics, schema.Time, schema.Output, regions.Region,
                  schema.AndersonDrag, schema.DarcyDrag, regions.Disk, regions.PolylineWall, bed.DtmBed):
        for name, field in model.model_fields.items():
            assert f"| `{name}` |" in text
            assert field.description.replace("|", "\\|") in text
    assert "## `drag`" in text and "chosen by `law`: `none`, `darcy`, `anderson`" in text
    assert "### `initial[i].region` with `shape: interval`" in text
    assert "`cubic_spline`, `wendland_c2`" in text  # literal values
    assert "| `smoothing_ratio` | number or null | >= 0.8; <= 3 |" in text  # a numeric range
