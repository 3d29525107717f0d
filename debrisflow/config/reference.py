"""Generate ``docs/case_reference.md`` from the schema.

    python -m debrisflow.config.reference --write   # (re)write docs/case_reference.md
    python -m debrisflow.config.reference --check   # exit 1 if the file is stale
    python -m debrisflow.config.reference           # print it

Every section of the case file gets a table of its fields: type, what is
allowed (ranges, literal values, the kinds of a union), default and the
field's description (which states the unit). A test compares the committed
file with :func:`render_reference`, so the reference cannot go stale.
"""

from __future__ import annotations

import pathlib
import sys
from typing import Any, List

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from . import introspect as insp
from .schema import Case

DOC_PATH = pathlib.Path(__file__).resolve().parents[2] / "docs" / "case_reference.md"

_SCALARS = {float: "number", int: "integer", bool: "boolean", str: "string"}

_INTRO = """\
# Case file reference

<!-- Generated from the schema (debrisflow/config/schema.py, bed.py, regions.py, observed.py) by
     `python -m debrisflow.config.reference --write`.
     Do not edit by hand: tests/test_config_reference.py checks it is current. -->

A case is one YAML file. Units are SI (m, s, kg, Pa) and angles are in
degrees; each field's unit is given in its description. Unknown keys are
errors, so a misspelt field is reported rather than silently ignored.
Relative paths (`output.directory`) are relative to the case file.

`debrisflow init case.yaml` writes a commented, runnable template; any value
can be changed on the command line without editing the file:

```
debrisflow run case.yaml --set time.end=2 --set numerics.particle_spacing=0.05
debrisflow run case.yaml --set drag.law=none --set initial.0.height=3
```

`--set` takes a dotted path (list items by their index) and a YAML value.

Sections whose kind is chosen by a key (`law`, `type` or `shape`) list the
fields of each kind separately. In the tables, **required** fields have no
default.
"""

_RULES = """\
## Consistency rules

Checked when the case is loaded, after the fields themselves:

- a 1D case takes `interval` regions and `point` walls; a 2D case takes
  `rectangle`, `polygon` or `disk` regions and `polyline` walls;
- `initial[i].velocity` and `output.runout_direction` have one component per
  dimension;
- `profile: paraboloid` needs a `disk` region;
- a region with solid (fluid) height needs `phases.solid` (`phases.fluid`);
- the fluid density must be below the grain density;
- a drag law other than `none` needs both phases;
- on an inclined plane in 1D, `bed.direction_deg` is 0 or 180;
- `time.snapshot_times` lie in [0, `time.end`].
"""


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _literal(v: Any) -> str:
    return f"`{v}`"


def type_text(annotation: Any) -> str:
    """A short type name for a table: number, list of number, section, ..."""
    kind = insp.classify(annotation)
    if kind.kind == "scalar":
        text = _SCALARS.get(kind.scalar, kind.scalar.__name__)
    elif kind.kind == "literal":
        types = {type(v) for v in kind.values}
        text = "integer" if types == {int} else "string"
    elif kind.kind == "list":
        inner = type_text(kind.item)
        text = f"list of ({inner})" if inner.startswith("list") else f"list of {inner}"
        if insp.classify(kind.item).kind in ("model", "union"):
            text = "list of sections"
    elif kind.kind in ("model", "union"):
        text = "section"
    else:
        text = "value"
    return text + (" or null" if kind.optional else "")


def allowed_text(annotation: Any, field: FieldInfo) -> str:
    """Allowed values: literals, union kinds and numeric/length constraints."""
    kind = insp.classify(annotation)
    parts: List[str] = []
    if kind.kind == "literal":
        parts.append(", ".join(_literal(v) for v in kind.values))
    if kind.kind == "list":
        item = insp.classify(kind.item)
        if item.kind == "union":
            parts.append(f"each with `{item.tag}`: " + ", ".join(_literal(t) for t in insp.union_tags(item)))
    if kind.kind == "union":
        parts.append(f"`{kind.tag}`: " + ", ".join(_literal(t) for t in insp.union_tags(kind)))
    parts += insp.constraints(field)
    return "; ".join(parts)


def default_text(field: FieldInfo) -> str:
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        try:
            value = field.default_factory()
        except Exception:  # a default that does not build: describe, do not crash
            return "(section defaults)"
        if isinstance(value, BaseModel):
            return "(section defaults)"
        return "`[]`" if value == [] else f"`{value}`"
    v = field.default
    if v is None:
        return "`null`"
    if isinstance(v, bool):
        return "`true`" if v else "`false`"
    if isinstance(v, str):
        return f'`"{v}"`' if v == "" else f"`{v}`"
    return f"`{v:g}`" if isinstance(v, float) else f"`{v}`"


def _table(model: type) -> List[str]:
    rows = ["| Field | Type | Allowed | Default | Description |", "|---|---|---|---|---|"]
    for name, field in model.model_fields.items():
        rows.append(
            "| `{}` | {} | {} | {} | {} |".format(
                name,
                _cell(type_text(field.annotation)),
                _cell(allowed_text(field.annotation, field)),
                _cell(default_text(field)),
                _cell(field.description or ""),
            )
        )
    return rows


def _doc(model: type) -> str:
    doc = model.__dict__.get("__doc__") or ""
    return " ".join(doc.split())


def _sections(path: str, annotation: Any, out: List[str]) -> None:
    """Append the section(s) found at ``path`` (depth first, schema order)."""
    kind = insp.classify(annotation)
    if kind.kind == "list":
        _sections(path + "[i]", kind.item, out)
    elif kind.kind == "model":
        _model_section(f"## `{path}`", path, kind.model, out)
    elif kind.kind == "union":
        tags = insp.union_tags(kind)
        out += [f"## `{path}`", "",
                f"One of {len(tags)} kinds, chosen by `{kind.tag}`: "
                + ", ".join(_literal(t) for t in tags) + ".", ""]
        for member in kind.members:
            tag = insp.tag_value(member, kind.tag)
            _model_section(f"### `{path}` with `{kind.tag}: {tag}`", path, member, out)


def _model_section(heading: str, path: str, model: type, out: List[str]) -> None:
    out += [heading, ""]
    doc = _doc(model)
    if doc:
        out += [doc, ""]
    out += _table(model) + [""]
    for name, field in model.model_fields.items():
        if _has_sections(field.annotation):
            _sections(f"{path}.{name}" if path else name, field.annotation, out)


def _has_sections(annotation: Any) -> bool:
    kind = insp.classify(annotation)
    if kind.kind == "list":
        return _has_sections(kind.item)
    return kind.kind in ("model", "union")


def render_reference() -> str:
    """The whole Markdown reference (what docs/case_reference.md must contain)."""
    out: List[str] = [_INTRO, "## Top level", ""]
    out += _table(Case) + [""]
    for name, field in Case.model_fields.items():
        if _has_sections(field.annotation):
            _sections(name, field.annotation, out)
    out.append(_RULES)
    return "\n".join(out).rstrip() + "\n"


def main(argv: List[str]) -> int:
    text = render_reference()
    if "--check" in argv:
        current = DOC_PATH.read_text(encoding="utf-8") if DOC_PATH.exists() else ""
        if current != text:
            print(f"{DOC_PATH} is out of date: run python -m debrisflow.config.reference --write",
                  file=sys.stderr)
            return 1
        return 0
    if "--write" in argv:
        DOC_PATH.parent.mkdir(parents=True, exist_ok=True)
        DOC_PATH.write_text(text, encoding="utf-8")
        print(f"wrote {DOC_PATH}")
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(sys.argv[1:]))
