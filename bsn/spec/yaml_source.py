"""Safe, bounded YAML loading that remembers where every value came from.

PyYAML's composer builds a node tree with line/column marks; we turn it into plain
Python data ourselves so that (a) only the core YAML tags are allowed, (b) aliases
cannot blow up time or memory (every expanded node counts against a budget), and
(c) each value's position is kept in a map keyed by its path in the document.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from bsn.errors import Problem, SpecError, format_path

MAX_FILE_BYTES = 1 << 20  # a spec is a few KB; anything this big is a mistake or an attack
MAX_NODES = 100_000  # expanded nodes, aliases included: bounds alias bombs
MAX_DEPTH = 64

_SAFE_TAGS = {"tag:yaml.org,2002:" + t for t in ("str", "int", "float", "bool", "null", "seq", "map")}


@dataclass
class SourceMap:
    """Where each value of a loaded document sits: path tuple -> (line, col), 1-based."""

    file: str
    values: dict[tuple, tuple[int, int]] = field(default_factory=dict)
    keys: dict[tuple, tuple[int, int]] = field(default_factory=dict)

    def locate(self, path: tuple, *, key: bool = False) -> tuple[int, int]:
        """Position of `path`, or of its nearest ancestor that has one."""
        path = tuple(path)
        while True:
            if key and path in self.keys:
                return self.keys[path]
            if path in self.values:
                return self.values[path]
            if not path:
                return (1, 1)
            path = path[:-1]

    def problem(self, path: tuple, message: str, *, key: bool = False) -> Problem:
        line, col = self.locate(path, key=key)
        return Problem(self.file, line, col, format_path(path), message)


def _mark(node: yaml.Node) -> tuple[int, int]:
    return (node.start_mark.line + 1, node.start_mark.column + 1)


class _Builder:
    def __init__(self, source: SourceMap):
        self.source = source
        self.count = 0
        self.problems: list[Problem] = []
        self._scalars = _Loader("")  # only used for its scalar constructors

    def build(self, node: yaml.Node, path: tuple, depth: int = 0):
        self.count += 1
        if self.count > MAX_NODES or depth > MAX_DEPTH:
            raise _TooBig(node)
        self.source.values.setdefault(path, _mark(node))
        if node.tag not in _SAFE_TAGS:
            self.problems.append(self.source.problem(path, f"YAML tag {node.tag!r} is not allowed (plain data only)"))
            return None
        if isinstance(node, yaml.MappingNode):
            out: dict = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    self.problems.append(self.source.problem(path, "mapping keys must be plain scalars"))
                    continue
                key = self._scalars.construct_object(key_node)
                if key in out:
                    line, col = _mark(key_node)
                    self.problems.append(
                        Problem(self.source.file, line, col, format_path(path + (key,)), f"duplicate key {key!r}")
                    )
                    continue
                self.source.keys[path + (key,)] = _mark(key_node)
                out[key] = self.build(value_node, path + (key,), depth + 1)
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self.build(item, path + (i,), depth + 1) for i, item in enumerate(node.value)]
        return self._scalars.construct_object(node)


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads YAML 1.2 floats such as 1e-3 (YAML 1.1, PyYAML's, wants 1.0e-3 and
    makes 1e-3 a string, which strict number fields would then refuse)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_value(text: str) -> object:
    """One YAML value read as spec files read it (so `--set train.critic_lr=3e-4` is a number)."""
    return yaml.load(text, Loader=_Loader)


class _TooBig(Exception):
    def __init__(self, node: yaml.Node):
        self.node = node


def load_yaml(path: str | Path) -> tuple[object, SourceMap]:
    """Load one YAML document; raise SpecError with positioned problems on any failure."""
    path = Path(path)
    name = str(path)
    source = SourceMap(name)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise SpecError([Problem(name, 1, 1, "", "file not found")]) from None
    except OSError as exc:
        raise SpecError([Problem(name, 1, 1, "", f"cannot read file: {exc.strerror}")]) from None
    if size > MAX_FILE_BYTES:
        raise SpecError([Problem(name, 1, 1, "", f"file is {size} bytes; specs are limited to {MAX_FILE_BYTES}")])
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError([Problem(name, 1, 1, "", f"cannot read file: {exc}")]) from None
    try:
        root = yaml.compose(text, Loader=_Loader)
    except RecursionError:  # PyYAML's composer recurses once per nesting level, before our depth check
        raise SpecError([Problem(name, 1, 1, "", f"the document nests deeper than {MAX_DEPTH} levels")]) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        raise SpecError([Problem(name, line, col, "", f"YAML syntax error: {what}")]) from None
    except yaml.YAMLError as exc:
        raise SpecError([Problem(name, 1, 1, "", f"YAML error: {exc}")]) from None
    if root is None:
        raise SpecError([Problem(name, 1, 1, "", "file is empty")])
    builder = _Builder(source)
    try:
        data = builder.build(root, ())
    except _TooBig as exc:
        line, col = _mark(exc.node)
        raise SpecError(
            [
                Problem(
                    name,
                    line,
                    col,
                    "",
                    f"document expands to more than {MAX_NODES} nodes or {MAX_DEPTH} levels "
                    "(alias bomb or runaway nesting?)",
                )
            ]
        ) from None
    except yaml.YAMLError as exc:  # a scalar the safe constructor rejects, e.g. a bad timestamp
        raise SpecError([Problem(name, 1, 1, "", f"YAML error: {exc}")]) from None
    if builder.problems:
        raise SpecError(builder.problems)
    return data, source
