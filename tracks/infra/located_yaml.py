"""YAML parsing that remembers where each value came from, for errors that name FILE:LINE:COLUMN.

Parsing follows `yaml.safe_load` semantics (standard tags only, no Python objects) and bounds
the number of nodes visited, so that a small file full of aliases cannot expand without end.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

FieldPath = tuple[str | int, ...]
MAX_NODES = 200_000
MAX_DEPTH = 64  # nested lists and mappings; a track is 4 deep, a config 2

_SCALAR_TAGS = {
    "tag:yaml.org,2002:str",
    "tag:yaml.org,2002:int",
    "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool",
    "tag:yaml.org,2002:null",
}
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
_NULL = "tag:yaml.org,2002:null"
_STR = "tag:yaml.org,2002:str"
_NULL_TEXTS = ("", "~", "null", "Null", "NULL")
_BREAKING = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")  # control and line-break
MAX_INT_BITS = 400  # |integers| below 2**400 (~1e120): anything larger is a typo, not a value
_SURROGATE = re.compile("[\ud800-\udfff]")  # what "\ud800" escapes make: no UTF-8 text holds it


def shown(value: Any, limit: int = 60) -> str:
    """`repr(value)` for an error message, cut to `limit` characters (a value may be a whole
    list, a huge line or an integer of thousands of digits, which str() refuses)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**40:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: str) -> str:
    """`text` with every control or line-break character escaped (`\\n`), so that a message
    naming a file or key that holds one stays one line."""
    if not _BREAKING.search(text):
        return text
    return _BREAKING.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


_TAG_NAMES = {"int": "a whole number", "float": "a number", "bool": "true or false",
              "null": "null"}  # fmt: skip


class _TooDeep(yaml.YAMLError):
    def __init__(self, mark: yaml.Mark):
        self.mark = mark


class _TooMany(yaml.YAMLError):
    def __init__(self, mark: yaml.Mark, limit: int):
        self.mark, self.limit = mark, limit


class _DepthLimitedLoader(yaml.SafeLoader):
    """A SafeLoader that refuses nesting deeper than MAX_DEPTH before Python's recursion
    limit is reached (PyYAML composes nodes recursively), and that reads `1e3` and `1e300`
    as numbers, as YAML 1.2 and every user does (YAML 1.1 wants a dot and a signed exponent)."""

    depth = 0  # collections open around the node being composed
    composed = 0  # nodes composed so far (an alias counts one: _Builder counts what it expands)
    max_nodes = MAX_NODES

    def compose_node(self, parent, index):
        event = self.peek_event()
        self.composed += 1
        if self.composed > self.max_nodes:  # counted before the rest is even scanned
            raise _TooMany(event.start_mark, self.max_nodes)
        if not isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            return super().compose_node(parent, index)
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise _TooDeep(event.start_mark)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


# YAML 1.1 reads `1:30` as 90 (base 60); no user of a config means that: it stays text.
_SEXAGESIMAL = re.compile(r"^[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?$")
_DepthLimitedLoader.yaml_implicit_resolvers = {
    first: ([(_STR, _SEXAGESIMAL)] if first in "+-0123456789" else []) + list(resolvers)
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_DepthLimitedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


_CLoader = getattr(yaml, "CSafeLoader", None)


class _FastLoader(*((_CLoader,) if _CLoader is not None else (yaml.SafeLoader,))):  # type: ignore[misc]
    """libyaml's parser and composer (C) with _DepthLimitedLoader's resolvers: the same
    nodes, marks and values, about ten times faster. Used only for a document libyaml has
    already parsed whole within MAX_DEPTH and the node bound (`_count_first`); any error
    is left to _DepthLimitedLoader, whose messages are the located ones."""

    yaml_implicit_resolvers = _DepthLimitedLoader.yaml_implicit_resolvers


def format_path(path: FieldPath) -> str:
    """('walls', 0, 1) -> 'walls[0][1]'; () -> '<document>'."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "<document>"


class SourceError(ValueError):
    """A problem in a file, located: `FILE:LINE:COLUMN: field.path: what is wrong`.

    A line of 0 means the problem has no line (a command-line value): `SOURCE: field: ...`;
    a problem of no field (a syntax error, an unreadable file) leaves the field out.
    """

    located = True  # the message starts with its source; False: a bare message (no file)

    def __init__(self, source: str, line: int, column: int, path: FieldPath, message: str):
        self.source, self.line, self.column = source, line, column
        self.path, self.message = path, message
        where = f"{source}:{line}:{column}" if line > 0 else source
        if path:
            text_ = f"{where}: {format_path(path)}: {message}"
        else:  # about the whole file or value: `FILE:LINE:COLUMN: message`, `SOURCE: message`
            text_ = f"{where}: {message}"
        super().__init__(one_line(text_))  # a name with a newline in it must not break it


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


def _not_text(char: str) -> str:
    """What a surrogate code point is: a byte of no UTF-8 text (Python decodes a command
    line's such byte to U+DC80-U+DCFF), or half of a UTF-16 pair (an escape `"\\ud800"`)."""
    code = ord(char)
    if 0xDC80 <= code <= 0xDCFF:
        return f"not UTF-8 text: the byte 0x{code - 0xDC00:02x}"
    return f"not text: a surrogate (\\u{code:04x}, half of a UTF-16 pair)"


def _too_large(max_nodes: int) -> str:
    return f"document too large (more than {max_nodes} keys and values)"


class _Builder:
    def __init__(self, source: str, loader: yaml.SafeLoader, max_nodes: int, error: type):
        self.source, self.loader, self.max_nodes, self.error = source, loader, max_nodes, error
        self.visited = 0
        self.locations: dict[FieldPath, tuple[int, int]] = {}
        self.key_locations: dict[FieldPath, tuple[int, int]] = {}

    def fail(self, node: yaml.Node, path: FieldPath, message: str) -> SourceError:
        mark = node.start_mark
        return self.error(self.source, mark.line + 1, mark.column + 1, path, message)

    def _text(self, node: yaml.Node, path: FieldPath, text: str) -> None:
        """Refuse a string no UTF-8 file can hold: a surrogate, from an escape (`"\\ud800"`)."""
        bad = _SURROGATE.search(text)
        if bad:
            raise self.fail(node, path, f"{_not_text(bad.group())} at character {bad.start() + 1}")

    def build(self, node: yaml.Node, path: FieldPath) -> Any:
        self.visited += 1
        if self.visited > self.max_nodes:
            raise self.fail(node, path, _too_large(self.max_nodes))
        collection = isinstance(node, (yaml.SequenceNode, yaml.MappingNode))
        if collection and len(path) >= MAX_DEPTH:  # aliases nest a value in itself or others
            raise self.fail(node, path[:3], f"nested more than {MAX_DEPTH} levels deep")
        self.locations[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
        if isinstance(node, yaml.ScalarNode):
            if node.tag == _TIMESTAMP:  # a date-like plain scalar: keep its text, not a date
                return str(node.value)
            if node.tag not in _SCALAR_TAGS:
                raise self.fail(node, path, f"unsupported YAML tag (got {node.tag})")
            if node.tag == _NULL and node.value not in _NULL_TEXTS:  # `!!null abc`
                raise self.fail(node, path, f"expected null (got {node.value!r})")
            try:
                value = self.loader.construct_object(node)
            except (ValueError, KeyError, TypeError, IndexError, OverflowError, yaml.YAMLError):
                # `!!int abc`, `!!int` of nothing, a base-60 float of 200 parts, ...
                expected = _TAG_NAMES.get(node.tag.rpartition(":")[2], node.tag)
                raise self.fail(
                    node, path, f"expected {expected} (got {node.value[:60]!r})"
                ) from None
            if isinstance(value, int) and value.bit_length() > MAX_INT_BITS:
                raise self.fail(node, path, f"number too large (got {node.value[:40]!r}...)")
            if isinstance(value, str):
                self._text(node, path, value)
            return value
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
                key = str(key_node.value)  # as written: `0x10` stays "0x10", `!!int x` "x"
                self._text(key_node, path, key)
                self.visited += 1  # a key costs what a value costs
                if key in result:
                    raise self.fail(key_node, (*path, key), "duplicate key")
                mark = key_node.start_mark
                self.key_locations[(*path, key)] = (mark.line + 1, mark.column + 1)
                result[key] = self.build(value_node, (*path, key))
            return result
        raise self.fail(node, path, f"unsupported YAML node (got {node.tag})")


def _fast_node(text: str) -> tuple[yaml.Node | None, yaml.BaseLoader] | None:
    """The document's node composed by libyaml, and its loader (to construct scalars and
    then dispose of); None when libyaml refuses it (the Python composer then says why)."""
    loader = _FastLoader(text)
    try:
        return loader.get_single_node(), loader
    except yaml.YAMLError:
        loader.dispose()
        return None


def _line_column(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


_NODE_EVENTS = (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent, yaml.AliasEvent)


def _count_first(
    text: str, source: str, max_nodes: int, error: type[SourceError], aliases: bool = True
) -> bool:
    """Refuse a document of more than `max_nodes` nodes (keys and values) in one pass of
    libyaml's C parser (about 0.2 s for 80,000), before the located parse builds anything,
    and without `aliases` any anchor or alias; a document libyaml cannot parse is left to
    that parse, whose errors are located. True when libyaml parsed it whole within MAX_DEPTH."""
    if not yaml.__with_libyaml__:
        return False  # the composer's own count (_DepthLimitedLoader) still bounds it
    count = depth = 0
    try:
        for event in yaml.parse(text, Loader=yaml.CSafeLoader):
            if isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                depth -= 1
                continue
            if not aliases and getattr(event, "anchor", None) is not None:
                mark = event.start_mark
                message = "an anchor or alias (& or *): this file never holds one"
                raise error(source, mark.line + 1, mark.column + 1, (), message)
            if isinstance(event, _NODE_EVENTS):
                if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                    depth += 1
                    if depth > MAX_DEPTH:
                        return False  # too deep: the located parse says so, at once
                count += 1
                if count > max_nodes:
                    mark = event.start_mark
                    raise error(source, mark.line + 1, mark.column + 1, (), _too_large(max_nodes))
    except yaml.YAMLError:
        return False
    return True


def parse(
    text: str,
    source: str,
    *,
    max_nodes: int = MAX_NODES,
    error: type[SourceError] = SourceError,
    aliases: bool = True,
) -> LocatedDocument:
    """Parse one YAML document; syntax errors and unsafe tags raise `error` with a location.
    More than `max_nodes` keys and values are refused before any is built; without `aliases`,
    so is any anchor or alias (a file symnav writes, which a few aliases could make cost
    seconds)."""
    bad = _SURROGATE.search(text)  # (a file read as UTF-8 holds none; a command line may)
    if bad:
        line, column = _line_column(text, bad.start())
        raise error(source, line, column, (), _not_text(bad.group()))
    parsed = _count_first(text, source, max_nodes, error, aliases)
    try:
        loader = _DepthLimitedLoader(text)  # checks every character first
        loader.max_nodes = max_nodes
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow
        line, column = _line_column(text, exc.position)
        raise error(
            source,
            line,
            column,
            (),
            f"YAML syntax error: character U+{exc.character:04X} is not allowed in YAML",
        ) from None
    fast = _fast_node(text) if parsed and _CLoader is not None else None
    if fast is not None:
        node, fast_loader = fast
        try:
            return _document(source, node, fast_loader, max_nodes, error)
        finally:
            fast_loader.dispose()
            loader.dispose()
    try:
        try:
            node = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line, column = (mark.line + 1, mark.column + 1) if mark else (1, 1)
            problem = exc.problem or exc.context or "invalid YAML"
            raise error(source, line, column, (), f"YAML syntax error: {problem}") from None
        except _TooDeep as exc:
            line, column = exc.mark.line + 1, exc.mark.column + 1
            message = f"nested more than {MAX_DEPTH} levels deep"
            raise error(source, line, column, (), message) from None
        except _TooMany as exc:
            line, column = exc.mark.line + 1, exc.mark.column + 1
            message = _too_large(exc.limit)
            raise error(source, line, column, (), message) from None
        return _document(source, node, loader, max_nodes, error)
    finally:
        loader.dispose()


def _document(
    source: str,
    node: yaml.Node | None,
    loader: yaml.BaseLoader,
    max_nodes: int,
    error: type[SourceError],
) -> LocatedDocument:
    """The located values of a composed `node` (None: an empty document)."""
    if node is None:
        return LocatedDocument(source, None, {(): (1, 1)})
    builder = _Builder(source, loader, max_nodes, error)
    value = builder.build(node, ())
    return LocatedDocument(source, value, builder.locations, builder.key_locations)
