"""Turn a pydantic ValidationError on a case into one readable message.

Each problem names the field as a dotted path (``numerics.cfl``,
``initial[0].region.x_max``), where it came from (a line of the case file or a
``--set`` override), the value given and what is allowed (from pydantic's
message and the field's description in the schema, which states the unit,
default and range).
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

from pydantic import ValidationError

from . import introspect as insp

#: At most this many problems are listed; the rest are counted.
MAX_PROBLEMS = 10

#: Keys that select the kind of a section (discriminators of the schema's
#: unions): changing one with --set makes other fields of that section required.
TAG_KEYS = frozenset({"law", "type", "shape"})


@dataclass
class OverrideInfo:
    """One applied ``--set``: its text, the path it set and the sections it created."""

    text: str
    path: tuple
    created: list = field(default_factory=list)

    @property
    def owned(self) -> list:
        return [self.path, *self.created]


@dataclass
class Problem:
    line: Optional[int]
    text: str


def _is_prefix(prefix: Sequence, path: Sequence) -> bool:
    return len(prefix) <= len(path) and tuple(path[: len(prefix)]) == tuple(prefix)


def show_value(value: Any, limit: int = 70) -> str:
    """A value as the user would write it in YAML (abbreviated)."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, (int, float)):
        text = f"{value!r}"
    else:
        try:
            text = json.dumps(value, default=str)
        except (TypeError, ValueError):
            text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _clean(msg: str) -> str:
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    msg = re.sub(r"^Input should be\b", "must be", msg)
    msg = re.sub(r"^(List|String|Tuple) should have\b", "must have", msg)
    msg = msg.replace(" after validation", "")
    return msg


def _data_at(data: Any, path: Sequence) -> tuple[bool, Any]:
    node = data
    for comp in path:
        if isinstance(node, dict) and comp in node:
            node = node[comp]
        elif isinstance(node, list) and isinstance(comp, int) and 0 <= comp < len(node):
            node = node[comp]
        else:
            return False, None
    return True, node


_PATH_RE = re.compile(r"^([A-Za-z_]\w*(?:\[\d+\]|\.[A-Za-z_]\w*)*)")


def _path_in_message(msg: str, data: Any) -> tuple:
    """The case path a model-level message starts with ("initial[0]: ..."), if any."""
    m = _PATH_RE.match(msg)
    if not m:
        return ()
    parts: list = []
    for name, index in re.findall(r"([A-Za-z_]\w*)|\[(\d+)\]", m.group(1)):
        parts.append(int(index) if index else name)
    best: tuple = ()
    for i in range(1, len(parts) + 1):
        if _data_at(data, parts[:i])[0]:
            best = tuple(parts[:i])
        else:
            break
    return best


class _Locator:
    """Where a path came from: a file line, an override, or both."""

    def __init__(self, lines: Mapping[tuple, int], overrides: Sequence[OverrideInfo]):
        self.lines = lines
        self.overrides = list(overrides)

    def line_of(self, path: Sequence) -> Optional[int]:
        for i in range(len(path), 0, -1):
            line = self.lines.get(tuple(path[:i]))
            if line is not None:
                return line
        return None

    def label(self, path: Sequence, prefer: Sequence = ()) -> tuple[Optional[int], Optional[str]]:
        """(line, label) of a problem at ``path``; ``prefer`` is a more precise
        path to look up first (the tag key of a union)."""
        for ov in reversed(self.overrides):
            if any(_is_prefix(owned, prefer or path) for owned in ov.owned):
                return None, f"--set {ov.text}"
        line = self.lines.get(tuple(prefer)) if prefer else None
        line = line or self.line_of(path)
        related = [
            f"--set {ov.text}"
            for ov in self.overrides
            if _is_prefix(path, ov.path)
            or (ov.path[-1] in TAG_KEYS and len(ov.path) > 1 and _is_prefix(ov.path[:-1], path))
        ]
        if line is not None:
            return line, f"line {line}" + (f" (with {', '.join(related)})" if related else "")
        return None, ", ".join(related) or None


def _is_section(annotation: Any) -> bool:
    return annotation is not None and insp.classify(annotation).kind in ("model", "union")


def _describe(err: Mapping, root: type, data: Any, loc: _Locator) -> Problem:
    """One problem from one pydantic error dict."""
    where = insp.walk(err["loc"], root)
    path = where.path
    etype = err["type"]
    msg = _clean(err.get("msg", ""))
    value = err.get("input")
    ctx = err.get("ctx") or {}
    details: list[str] = []
    prefer: tuple = ()
    describe_field = True

    if etype == "value_error" and not path:
        path = _path_in_message(msg, data)
    dotted = insp.format_path(path)

    if etype == "extra_forbidden":
        name = str(path[-1])
        section = insp.format_path(path[:-1])
        allowed = list(where.model.model_fields) if where.model else []
        head = f"unknown field '{name}' " + (f"in {section}" if section else "at the top level")
        head += f" (given {show_value(value)})" if not isinstance(value, dict) else ""
        close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
        if close:
            details.append(f"did you mean '{close[0]}'?")
        if allowed:
            details.append(f"allowed fields {('of ' + section) if section else 'at the top level'}: "
                           + ", ".join(allowed))
        describe_field = False
    elif etype in ("union_tag_invalid", "union_tag_not_found"):
        kind = insp.classify(where.annotation) if where.annotation is not None else None
        tag = (kind.tag if kind else None) or str(ctx.get("discriminator", "")).strip("'")
        allowed = insp.union_tags(kind) if kind and kind.kind == "union" else []
        allowed_text = ", ".join(str(a) for a in allowed) or str(ctx.get("expected_tags", ""))
        prefer = path + (tag,)
        if etype == "union_tag_invalid":
            head = f"{dotted}.{tag} = {show_value(ctx.get('tag'))}: unknown {tag}"
        else:
            head = f"{dotted}: '{tag}' is missing, so the kind of {dotted} is not known"
        details.append(f"allowed {tag}s: {allowed_text}")
        describe_field = False
    elif etype == "missing":
        what = "section" if _is_section(where.annotation) else "field"
        head = f"{dotted}: required {what} '{path[-1]}' is missing"
    elif etype in ("model_type", "model_attributes_type", "dict_type"):
        head = f"{dotted} = {show_value(value)}: must be a section (a mapping of fields)"
        kind = insp.classify(where.annotation) if where.annotation is not None else None
        if kind and kind.kind == "union":
            allowed = ", ".join(str(a) for a in insp.union_tags(kind))
            details.append(f"write it as a mapping with '{kind.tag}: <one of {allowed}>' and its fields")
    elif etype == "value_error" and dotted and not isinstance(value, (dict, list)):  # a field's own check
        head = f"{dotted} = {show_value(value)}: {msg}"
    elif etype == "value_error":
        text = msg if dotted and msg.startswith(dotted) else (f"{dotted}: {msg}" if dotted else msg)
        head = text
        describe_field = False
    else:
        shown = f" = {show_value(value)}" if not isinstance(value, dict) else ""
        head = f"{dotted}{shown}: {msg}" if dotted else msg

    if describe_field and where.field is not None and where.field.description:
        details.append(f"{where.name}: {where.field.description}")

    line, label = loc.label(path, prefer)
    text = f"{label}: {head}" if label else head
    for d in details:
        text += "\n      " + d
    return Problem(line, text)


def format_validation_error(
    exc: ValidationError,
    *,
    source: str,
    root: type,
    data: Any,
    lines: Mapping[tuple, int],
    overrides: Sequence[OverrideInfo] = (),
) -> str:
    """The message for a failed validation of ``data`` read from ``source``."""
    loc = _Locator(lines, overrides)
    problems = [_describe(e, root, data, loc) for e in exc.errors(include_url=False)]
    problems.sort(key=lambda p: (p.line is None, p.line or 0))
    n = len(problems)
    out = [f"Invalid case {source}: {n} problem{'s' if n != 1 else ''}"]
    for p in problems[:MAX_PROBLEMS]:
        out.append("  - " + p.text)
    if n > MAX_PROBLEMS:
        out.append(f"  ... and {n - MAX_PROBLEMS} more (fix the ones above first)")
    return "\n".join(out)
