"""Read the pydantic schema as data: what a field is, where a location points.

Used by the error messages (:mod:`debrisflow.config.errors`) and by the
reference generator (:mod:`debrisflow.config.reference`), so that both describe
the schema the same way and neither repeats what :mod:`.schema` says.

A *path* is a tuple of mapping keys (str) and list indices (int), exactly as
the keys appear in the case file: ``("initial", 0, "region", "x_max")``.
pydantic locations also contain the tag of a discriminated union
(``("drag", "darcy", "permeability")``); :func:`walk` removes those.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, Optional, Sequence, Union

from pydantic import BaseModel
from pydantic.fields import FieldInfo

Path = tuple  # tuple[str | int, ...]


@dataclass(frozen=True)
class Kind:
    """The shape of an annotation once Optional/Annotated are peeled off.

    ``kind`` is one of: ``model`` (``model`` is the class), ``union`` (a tagged
    union of models: ``members``, keyed by field ``tag``), ``list`` (``item``),
    ``literal`` (``values``), ``scalar`` (``scalar`` is the Python type) or
    ``unknown``."""

    kind: str
    optional: bool = False
    model: Optional[type] = None
    members: tuple = ()
    tag: Optional[str] = None
    item: Any = None
    values: tuple = ()
    scalar: Any = None


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _literal_values(tp: Any) -> Optional[tuple]:
    tp = _strip_annotated(tp)
    if typing.get_origin(tp) is Literal:
        return typing.get_args(tp)
    return None


def _strip_annotated(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def union_tag(members: Sequence[type]) -> Optional[str]:
    """The field that is a Literal in every member model (the discriminator)."""
    first = members[0]
    for name in first.model_fields:
        if all(
            name in m.model_fields and _literal_values(m.model_fields[name].annotation)
            for m in members
        ):
            return name
    return None


def tag_value(model: type, tag: str) -> Any:
    """The (first) literal value of ``model``'s tag field, e.g. ``"darcy"``."""
    return _literal_values(model.model_fields[tag].annotation)[0]


def classify(tp: Any) -> Kind:
    """Describe an annotation (see :class:`Kind`)."""
    tp = _strip_annotated(tp)
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        optional = len(args) < len(typing.get_args(tp))
        if len(args) == 1:
            inner = classify(args[0])
            return Kind(**{**inner.__dict__, "optional": optional or inner.optional})
        stripped = [_strip_annotated(a) for a in args]
        if all(_is_model(a) for a in stripped):
            return Kind("union", optional, members=tuple(stripped), tag=union_tag(stripped))
        return Kind("unknown", optional)
    if origin is Literal:
        return Kind("literal", values=typing.get_args(tp))
    if origin in (list, typing.List):
        args = typing.get_args(tp)
        return Kind("list", item=args[0] if args else Any)
    if _is_model(tp):
        return Kind("model", model=tp)
    if isinstance(tp, type):
        return Kind("scalar", scalar=tp)
    return Kind("unknown")


def union_tags(kind: Kind) -> list:
    """The allowed tag values of a tagged union, in schema order."""
    return [tag_value(m, kind.tag) for m in kind.members] if kind.tag else []


@dataclass
class Where:
    """What a pydantic location points at (see :func:`walk`).

    ``path``: the location with union tags removed. ``model``: the model that
    owns the last mapping key of the path (None at the top level when the path
    is empty). ``name``/``field``: that key and its FieldInfo (None if the key
    is not a field, e.g. an unknown key). ``annotation``: the type expected at
    the location, when known."""

    path: Path
    model: Optional[type]
    name: Optional[str]
    field: Optional[FieldInfo]
    annotation: Any


def walk(loc: Sequence, root: type) -> Where:
    """Follow a pydantic error location through the schema from ``root``."""
    ann: Any = root
    path: list = []
    model: Optional[type] = None
    name: Optional[str] = None
    field: Optional[FieldInfo] = None
    for comp in loc:
        kind = classify(ann) if ann is not None else Kind("unknown")
        if kind.kind == "union":
            member = next(
                (m for m in kind.members if kind.tag and str(tag_value(m, kind.tag)) == str(comp)),
                None,
            )
            if member is not None:
                ann = member
                continue
        if kind.kind == "list" and isinstance(comp, int):
            path.append(comp)
            ann = kind.item
            continue
        if kind.kind == "model" and isinstance(comp, str):
            path.append(comp)
            model, name = kind.model, comp
            field = kind.model.model_fields.get(comp)
            ann = field.annotation if field is not None else None
            continue
        path.append(comp)
        ann = None
    return Where(tuple(path), model, name, field, ann)


def annotation_at(path: Sequence, root: type, data: Any = None) -> Any:
    """The annotation describing the value at ``path`` (a case path, no tags).

    Tagged unions on the way are resolved by the tag found in ``data`` (the
    raw case mapping); None when the path leaves the schema."""
    ann: Any = root
    node = data
    for comp in path:
        kind = classify(ann)
        if kind.kind == "union":
            tag = node.get(kind.tag) if isinstance(node, dict) else None
            ann = next((m for m in kind.members if tag_value(m, kind.tag) == tag), None)
            if ann is None:
                return None
            kind = classify(ann)
        if kind.kind == "list" and isinstance(comp, int):
            ann = kind.item
        elif kind.kind == "model" and comp in kind.model.model_fields:
            ann = kind.model.model_fields[comp].annotation
        else:
            return None
        node = _child(node, comp)
    return ann


def _child(node: Any, comp: Any) -> Any:
    if isinstance(node, dict):
        return node.get(comp)
    if isinstance(node, list) and isinstance(comp, int) and 0 <= comp < len(node):
        return node[comp]
    return None


def format_path(path: Sequence) -> str:
    """``("initial", 0, "region")`` -> ``"initial[0].region"``."""
    out = ""
    for comp in path:
        if isinstance(comp, int):
            out += f"[{comp}]"
        else:
            out += ("." if out else "") + str(comp)
    return out


def constraints(field: FieldInfo) -> list[str]:
    """Human constraints from the field's annotated-types metadata: ``["> 0", "<= 2"]``."""
    out = []
    lo = hi = None
    for m in field.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(m, attr, None)
            if v is not None:
                out.append(f"{sym} {v:g}" if isinstance(v, (int, float)) else f"{sym} {v}")
        lo = getattr(m, "min_length", None) if getattr(m, "min_length", None) is not None else lo
        hi = getattr(m, "max_length", None) if getattr(m, "max_length", None) is not None else hi

    def items(n: int) -> str:
        return f"{n} item{'s' if n != 1 else ''}"

    if lo is not None and lo == hi:
        out.append(f"exactly {items(lo)}")
    else:
        if lo is not None:
            out.append(f"at least {items(lo)}")
        if hi is not None:
            out.append(f"at most {items(hi)}")
    return out
