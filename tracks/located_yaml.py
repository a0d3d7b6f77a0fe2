"""YAML parsing that remembers where each value came from, for errors that name FILE:LINE:COLUMN.

Parsing follows `yaml.safe_load` semantics (standard tags only, no Python objects) and bounds
the number of nodes visited, so that a small file full of aliases cannot expand without end.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

FieldPath = tuple[str | int, ...]
MAX_NODES = 200_000

_SCALAR_TAGS = {
    "tag:yaml.org,2002:str",
    "tag:yaml.org,2002:int",
    "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool",
    "tag:yaml.org,2002:null",
}
_TIMESTAMP = "tag:yaml.org,2002:timestamp"


def format_path(path: FieldPath) -> str:
    """('walls', 0, 1) -> 'walls[0][1]'; () -> '<document>'."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "<document>"


class SourceError(ValueError):
    """A problem in a file, located: `FILE:LINE:COLUMN: field.path: what is wrong`.

    A line of 0 means the problem has no line (a command-line value): `SOURCE: field: ...`.
    """

    def __init__(self, source: str, line: int, column: int, path: FieldPath, message: str):
        self.source, self.line, self.column = source, line, column
        self.path, self.message = path, message
        where = f"{source}:{line}:{column}" if line > 0 else source
        super().__init__(f"{where}: {format_path(path)}: {message}")


@dataclass(frozen=True)
class LocatedDocument:
    """Plain Python values parsed from YAML, plus the 1-based line and column of every value."""

    source: str
    value: Any
    locations: dict[FieldPath, tuple[int, int]]
    key_locations: dict[FieldPath, tuple[int, int]] = field(default_factory=dict)

    def where(self, path: FieldPath) -> tuple[int, int]:
        """Location of the value at `path`, or of its nearest parent that exists."""
        for cut in range(len(path), -1, -1):
            if path[:cut] in self.locations:
                return self.locations[path[:cut]]
        return (1, 1)

    def error(self, path: FieldPath, message: str, error: type[SourceError] = SourceError):
        """An error of class `error` located at `path`."""
        line, column = self.where(path)
        return error(self.source, line, column, path, message)

    def key_error(self, path: FieldPath, message: str, error: type[SourceError] = SourceError):
        """An error located at the key of the mapping entry `path` (e.g. an unknown key)."""
        line, column = self.key_locations.get(path) or self.where(path)
        return error(self.source, line, column, path, message)


class _Builder:
    def __init__(self, source: str, loader: yaml.SafeLoader, max_nodes: int, error: type):
        self.source, self.loader, self.max_nodes, self.error = source, loader, max_nodes, error
        self.visited = 0
        self.locations: dict[FieldPath, tuple[int, int]] = {}
        self.key_locations: dict[FieldPath, tuple[int, int]] = {}

    def fail(self, node: yaml.Node, path: FieldPath, message: str) -> SourceError:
        mark = node.start_mark
        return self.error(self.source, mark.line + 1, mark.column + 1, path, message)

    def build(self, node: yaml.Node, path: FieldPath) -> Any:
        self.visited += 1
        if self.visited > self.max_nodes:
            raise self.fail(node, path, f"document too large (more than {self.max_nodes} values)")
        self.locations[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
        if isinstance(node, yaml.ScalarNode):
            if node.tag == _TIMESTAMP:  # a date-like plain scalar: keep its text, not a date
                return str(node.value)
            if node.tag not in _SCALAR_TAGS:
                raise self.fail(node, path, f"unsupported YAML tag (got {node.tag})")
            return self.loader.construct_object(node)
        if isinstance(node, yaml.SequenceNode):
            if node.tag != "tag:yaml.org,2002:seq":
                raise self.fail(node, path, f"unsupported YAML tag (got {node.tag})")
            return [self.build(item, (*path, i)) for i, item in enumerate(node.value)]
        if isinstance(node, yaml.MappingNode):
            if node.tag != "tag:yaml.org,2002:map":
                raise self.fail(node, path, f"unsupported YAML tag (got {node.tag})")
            result: dict[str, Any] = {}
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise self.fail(key_node, path, "merge keys (<<) are not supported")
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _SCALAR_TAGS:
                    raise self.fail(key_node, path, "keys must be plain strings")
                key = str(self.loader.construct_object(key_node))
                if key in result:
                    raise self.fail(key_node, (*path, key), "duplicate key")
                mark = key_node.start_mark
                self.key_locations[(*path, key)] = (mark.line + 1, mark.column + 1)
                result[key] = self.build(value_node, (*path, key))
            return result
        raise self.fail(node, path, f"unsupported YAML node (got {node.tag})")


def parse(
    text: str, source: str, *, max_nodes: int = MAX_NODES, error: type[SourceError] = SourceError
) -> LocatedDocument:
    """Parse one YAML document; syntax errors and unsafe tags raise `error` with a location."""
    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line, column = (mark.line + 1, mark.column + 1) if mark else (1, 1)
            problem = exc.problem or exc.context or "invalid YAML"
            raise error(source, line, column, (), f"YAML syntax error: {problem}") from None
        if node is None:
            return LocatedDocument(source, None, {(): (1, 1)})
        builder = _Builder(source, loader, max_nodes, error)
        value = builder.build(node, ())
        return LocatedDocument(source, value, builder.locations, builder.key_locations)
    finally:
        loader.dispose()
