"""Load a case file: YAML with line numbers, ``--set`` overrides, validation.

    >>> loaded = load_case("case.yaml", ["time.end=2", "numerics.particle_spacing=0.05"])
    >>> loaded.case.time.end
    2.0

Every problem with the input becomes a :class:`CaseError` carrying one
message meant for the user (file, field, line, value given, what is allowed);
the command line prints it without a traceback.
"""

from __future__ import annotations

import copy
import os
import hashlib
import pathlib
import re
from dataclasses import dataclass
from typing import Any, Iterable, Optional, Sequence, Union

import yaml
from pydantic import ValidationError

from .errors import OverrideInfo, format_validation_error, show_value
from .introspect import annotation_at, classify, format_path, tag_value
from .schema import Case

PathLike = Union[str, os.PathLike]


class CaseError(Exception):
    """Bad input (case file or override). ``str(err)`` is the whole message."""

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message


@dataclass
class LoadedCase:
    """A validated case and where it came from.

    ``yaml_text`` is the validated case dumped back to YAML with every default
    filled in (what the run actually used); ``case_hash`` is the sha256 of it,
    so two runs with the same hash ran the same case. ``overrides`` are the
    ``--set`` strings applied, ``source_text`` the file as written."""

    case: Case
    path: pathlib.Path
    directory: pathlib.Path
    yaml_text: str
    case_hash: str
    overrides: tuple = ()
    source_text: str = ""

    def resolve(self, p: PathLike) -> pathlib.Path:
        """A path from the case, resolved against the case file's folder."""
        p = pathlib.Path(p).expanduser()
        return p if p.is_absolute() else (self.directory / p).resolve()

    @property
    def output_dir(self) -> pathlib.Path:
        """``output.directory`` resolved against the case file's folder."""
        return self.resolve(self.case.output.directory)


# ----------------------------------------------------------------- YAML + lines
#: The most values (mappings, lists and scalars, aliases expanded) a case file may
#: hold. A real case has a few hundred; a "billion laughs" of nested aliases would
#: take gigabytes to expand.
MAX_VALUES = 100_000


class _TooLarge(Exception):
    pass


class LineLoader(yaml.SafeLoader):
    """A SafeLoader that records the line (1-based) of every mapping key and
    list item, by path: ``loader.lines[("numerics", "cfl")] == 12``. Duplicate
    keys, which YAML forbids but PyYAML silently accepts, are collected in
    ``loader.duplicates`` as ``(path, first_line, second_line)``."""

    def __init__(self, stream):
        super().__init__(stream)
        self.lines: dict[tuple, int] = {}
        self.duplicates: list[tuple[tuple, int, int]] = []
        self.values = 0  # values met so far, aliases expanded (MAX_VALUES)
        self.data: Any = None  # the document, once _load has parsed it

    def construct_document(self, node):
        self._record(node, (), 0)
        return super().construct_document(node)

    def _record(self, node, path: tuple, depth: int) -> None:
        self.values += 1
        if self.values > MAX_VALUES:  # aliases expanding to more than any case holds
            raise _TooLarge()
        if depth > 64:  # recursive aliases
            return
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = self.construct_object(key_node)
                line = key_node.start_mark.line + 1
                if key in seen:
                    self.duplicates.append((path + (key,), seen[key], line))
                seen[key] = line
                self.lines[path + (key,)] = line
                self._record(value_node, path + (key,), depth + 1)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self.lines[path + (i,)] = item.start_mark.line + 1
                self._record(item, path + (i,), depth + 1)


# YAML 1.1 (PyYAML) reads 1e-3 as text, wanting 1.0e-3: case files write numbers both ways
LineLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


def _yaml_problem(exc: yaml.YAMLError, text: str) -> str:
    """'line L, column C: problem' plus the offending line with a caret."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    msg = problem if not context else f"{problem} ({context})"
    if "'\\t'" in msg or "\t" in msg:
        msg += "; YAML indentation must use spaces, not tabs"
    if mark is None:
        return msg
    out = f"line {mark.line + 1}, column {mark.column + 1}: {msg}"
    src = text.splitlines()
    if 0 <= mark.line < len(src):
        out += f"\n    {src[mark.line]}\n    {' ' * mark.column}^"
    return out


def _load(text: str) -> LineLoader:
    """Parse ``text`` with a LineLoader: the loader, its ``data`` set; raises
    yaml.YAMLError, or _TooLarge when aliases expand past MAX_VALUES."""
    loader = LineLoader(text)
    try:
        loader.data = loader.get_single_data()
    finally:
        loader.dispose()
    return loader


def parse_yaml(text: str, source: str) -> tuple[Any, dict]:
    """(data, lines) of a YAML document; raises CaseError naming ``source``."""
    try:
        loader = _load(text)
    except yaml.YAMLError as exc:
        raise CaseError(f"YAML syntax error in {source}, {_yaml_problem(exc, text)}") from None
    except _TooLarge:
        raise CaseError(f"{source} expands to more than {MAX_VALUES:,} values (YAML anchors and aliases "
                        "repeated within each other): a case file holds a few hundred; remove the aliases") from None
    if loader.duplicates:
        rows = [
            f"  - '{format_path(p)}' is given twice, on lines {a} and {b}"
            for p, a, b in loader.duplicates
        ]
        raise CaseError(f"Invalid case {source}: duplicate keys\n" + "\n".join(rows))
    return loader.data, loader.lines


#: The largest case file read (bytes); real ones are a few kB.
MAX_CASE_BYTES = 1 << 20


def _read(path: pathlib.Path) -> str:
    if not path.exists():
        raise CaseError(f"case file not found: {path}")
    if path.is_dir():
        found = sorted(p.name for p in path.glob("*.y*ml"))
        hint = f" (YAML files in it: {', '.join(found)})" if found else ""
        raise CaseError(f"{path} is a directory, not a case file; give the YAML file{hint}")
    try:
        if path.stat().st_size > MAX_CASE_BYTES:
            raise CaseError(f"case file {path} is {path.stat().st_size:,} bytes, more than a case file holds "
                            f"(at most {MAX_CASE_BYTES:,}): is it a YAML case file?")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise CaseError(f"case file {path} is not UTF-8 text (byte {exc.start}): is it a YAML file? "
                        "Save it as UTF-8") from None
    except OSError as exc:
        raise CaseError(f"cannot read case file {path}: {exc.strerror or exc}") from None
    nul = text.find("\x00")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        raise CaseError(f"case file {path} holds a NUL byte (line {line}, character {nul}): it is not a text "
                        "file, or it was damaged")
    return text


# -------------------------------------------------------------------- overrides
def parse_override(text: str) -> tuple[list[str], Any]:
    """``"initial.0.height=3"`` -> (["initial", "0", "height"], 3)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    parts = key.split(".") if key else []
    if not sep or not parts or any(not p.strip() for p in parts):
        raise CaseError(
            f"bad --set {text!r}: expected KEY=VALUE with a dotted KEY, "
            "e.g. --set time.end=2 or --set initial.0.height=3"
        )
    try:
        value = _load(raw).data if raw.strip() else None
    except yaml.YAMLError as exc:
        raise CaseError(f"bad --set {text}: the value is not valid YAML: {_yaml_problem(exc, raw)}") from None
    except _TooLarge:
        raise CaseError(f"bad --set {text[:80]}...: the value expands to more than {MAX_VALUES:,} values "
                        "(YAML aliases)") from None
    return [p.strip() for p in parts], value


def apply_override(data: dict, text: str) -> OverrideInfo:
    """Set one ``KEY=VALUE`` in the raw case mapping (in place).

    Missing sections on the way are created; list items are addressed by
    their index. Unknown keys are set anyway: validation then reports them
    as unknown fields, exactly as in the file. Changing the kind of a section
    (``drag.law=none``, ``bed.type=inclined_plane``) drops the fields of the
    section that the new kind does not take (``terminal_velocity``)."""
    parts, value = parse_override(text)
    node: Any = data
    path: list = []
    created: list = []
    for i, comp in enumerate(parts):
        last = i == len(parts) - 1
        where = format_path(path) or "the top level"
        if isinstance(node, list):
            try:
                index = int(comp)
            except ValueError:
                raise CaseError(
                    f"--set {text}: {where} is a list; address an item by its index, "
                    f"e.g. {'.'.join(parts[:i] + ['0'] + parts[i:])}"
                ) from None
            if not 0 <= index < len(node):
                raise CaseError(
                    f"--set {text}: {where} has {len(node)} item(s), so the index must be "
                    f"0..{len(node) - 1}, got {index}"
                )
            key: Any = index
        elif isinstance(node, dict):
            key = comp
        else:
            raise CaseError(f"--set {text}: {where} is {show_value(node)}, not a section")
        path.append(key)
        if last:
            if isinstance(node, dict):
                _drop_foreign_fields(node, path, value, data)
            node[key] = value
        else:
            if isinstance(node, dict) and node.get(key) is None:
                node[key] = {}
                created.append(tuple(path))
            node = node[key]
    return OverrideInfo(text, tuple(path), created)


def _drop_foreign_fields(section: dict, path: list, tag: Any, data: dict) -> None:
    """If ``path`` is the tag key of a tagged-union section and ``tag`` selects
    a known kind, remove the section's keys that kind does not accept."""
    kind = classify(annotation_at(path[:-1], Case, data) or type(None))
    if kind.kind != "union" or kind.tag != path[-1]:
        return
    member = next((m for m in kind.members if tag_value(m, kind.tag) == tag), None)
    if member is None:
        return  # an unknown kind: validation reports it with the allowed ones
    for name in [k for k in section if k not in member.model_fields]:
        del section[name]


# ------------------------------------------------------------------------- load
def canonical_yaml(case: Case) -> str:
    """The validated case as YAML, all defaults filled (what is hashed)."""
    return yaml.safe_dump(case.model_dump(mode="json"), sort_keys=False)


def validate(data: Any, *, source: str, lines: Optional[dict] = None,
             overrides: Sequence[OverrideInfo] = ()) -> Case:
    """Validate a raw case mapping; raises CaseError with the full message."""
    if not isinstance(data, dict):
        kind = "a list" if isinstance(data, list) else f"the value {show_value(data)}"
        raise CaseError(
            f"Invalid case {source}: the top level must be a mapping of sections "
            f"(dimension:, phases:, initial:, numerics:, time:, ...), got {kind}"
        )
    try:
        return Case.model_validate(data)
    except ValidationError as exc:
        if exc.title != Case.__name__:
            # A default of the schema itself failed: not the user's fault.
            raise CaseError(
                f"internal error while filling the defaults of {source}: the default "
                f"{exc.title} section does not validate ({exc.errors(include_url=False)[0]['msg']}). "
                "This is a bug in debrisflow's schema; as a workaround give that "
                "section explicitly in the case file."
            ) from None
        raise CaseError(
            format_validation_error(exc, source=source, root=Case, data=data,
                                    lines=lines or {}, overrides=overrides)
        ) from None


def load_case(path: PathLike, overrides: Iterable[str] = ()) -> LoadedCase:
    """Read, override and validate the case file at ``path``.

    ``overrides`` are ``"dotted.key=value"`` strings (values parsed as YAML),
    applied in order before validation. Raises :class:`CaseError`."""
    path = pathlib.Path(path).expanduser().resolve()
    overrides = tuple(overrides or ())
    source = f"file {path}"
    text = _read(path)
    if not text.strip() or all(
        not ln.strip() or ln.lstrip().startswith("#") for ln in text.splitlines()
    ):
        raise CaseError(f"case file {path} is empty (run `debrisflow init` for a commented template)")
    data, lines = parse_yaml(text, source)
    if data is None:
        raise CaseError(f"case file {path} is empty (run `debrisflow init` for a commented template)")
    if not isinstance(data, dict):
        validate(data, source=source)
    data = copy.deepcopy(data)
    applied = [apply_override(data, o) for o in overrides]
    case = validate(data, source=source, lines=lines, overrides=applied)
    yaml_text = canonical_yaml(case)
    return LoadedCase(
        case=case,
        path=path,
        directory=path.parent,
        yaml_text=yaml_text,
        case_hash=hashlib.sha256(yaml_text.encode("utf-8")).hexdigest(),
        overrides=overrides,
        source_text=text,
    )
