"""located_yaml.parse: bounded nesting and size, typed tags, YAML 1.2 numbers, located errors."""

from __future__ import annotations

import pytest

from symnav.tracks.infra.located_yaml import MAX_DEPTH, MAX_NODES, SourceError, parse


class MyError(SourceError):
    """A caller's own error class."""


def value(text: str):
    return parse(text, "s.yaml").value


def fail(text: str, **options) -> SourceError:
    with pytest.raises(SourceError) as info:
        parse(text, "s.yaml", **options)
    return info.value


def one_line(error: Exception) -> bool:
    text = str(error)
    return len(text.splitlines()) == 1 and "\n" not in text and "\r" not in text


def depth_of(item) -> int:
    """Nested lists and mappings around the innermost value."""
    levels = 0
    while isinstance(item, (list, dict)) and item:
        item = item[0] if isinstance(item, list) else next(iter(item.values()))
        levels += 1
    return levels + (1 if isinstance(item, (list, dict)) else 0)


def flow_lists(levels: int, inner: str = "") -> str:
    return "[" * levels + inner + "]" * levels


def block_mappings(levels: int, inner: str = "1") -> str:
    """`a:` `levels` deep, the innermost one holding `inner`."""
    lines = ["  " * i + "a:" for i in range(levels)]
    lines[-1] += f" {inner}"
    return "\n".join(lines) + "\n"


# --- nesting -------------------------------------------------------------------------------------

DEEP = {
    "flow lists": flow_lists(1000),
    "flow lists with a value": flow_lists(1000, "1"),
    "flow mappings": "{a: " * 1000 + "1" + "}" * 1000,
    "block mappings": block_mappings(1000),
    "block sequences": "".join("  " * i + "-\n" for i in range(1000)),
    "compact block sequences": "- " * 1000 + "1\n",
    "100000 flow lists": flow_lists(100_000),
}


@pytest.mark.parametrize("text", DEEP.values(), ids=DEEP.keys())
def test_deep_nesting_is_refused_without_recursion_error(text):
    error = fail(text)  # a RecursionError would not be a SourceError
    assert str(error).endswith(f"nested more than {MAX_DEPTH} levels deep")
    assert error.line >= 1 and error.column >= 1
    assert one_line(error)


def test_the_depth_bound_is_64():
    assert MAX_DEPTH == 64


def test_64_levels_are_accepted():
    assert depth_of(value(flow_lists(MAX_DEPTH))) == MAX_DEPTH
    assert depth_of(value(flow_lists(MAX_DEPTH - 1, "1"))) == MAX_DEPTH - 1


def test_65_levels_are_refused():
    error = fail(flow_lists(MAX_DEPTH + 1))
    assert str(error) == (f"s.yaml:1:{MAX_DEPTH + 1}: nested more than {MAX_DEPTH} levels deep")


@pytest.mark.parametrize(
    "text",
    [flow_lists(MAX_DEPTH, "1"), block_mappings(MAX_DEPTH)],
    ids=["flow lists", "block mappings"],
)
def test_64_levels_holding_a_value_are_accepted(text):
    assert depth_of(value(text)) == MAX_DEPTH


def test_nesting_made_by_aliases_is_bounded():
    """Each part is shallow, but an alias puts one inside the other."""
    text = f"a: &a {flow_lists(40, '1')}\nb: {flow_lists(30, '*a')}\n"
    error = fail(text)
    assert error.message == f"nested more than {MAX_DEPTH} levels deep"
    assert error.path[0] == "b"
    assert one_line(error)


@pytest.mark.parametrize("text", ["&a [*a]", "a: &a {b: *a}", "&a [1, [2, *a]]", "a: &x\n  - *x\n"])
def test_a_recursive_alias_is_refused(text):
    error = fail(text)
    assert f"nested more than {MAX_DEPTH} levels deep" in str(error)
    assert error.line >= 1
    assert one_line(error)


def test_an_alias_to_a_finished_anchor_is_a_copy():
    assert value("a: &a [1, 2]\nb: *a\n") == {"a": [1, 2], "b": [1, 2]}


# --- size ----------------------------------------------------------------------------------------


def test_billion_laughs_stops():
    levels = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi"):
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    error = fail("\n".join(levels) + "\n")  # 9**9 strings once expanded
    assert error.message == f"document too large (more than {MAX_NODES} keys and values)"
    assert one_line(error)


def test_max_nodes_counts_every_value():
    assert parse("[1, 2, 3]", "s.yaml", max_nodes=4).value == [1, 2, 3]  # the list and 3 items
    error = fail("[1, 2, 3]", max_nodes=3)  # counted before anything is built: no field yet
    assert str(error) == "s.yaml:1:8: document too large (more than 3 keys and values)"


def test_max_nodes_counts_keys_as_values_are_counted():
    """A mapping's keys cost what its values cost: {a: 1, b: 2} is five nodes."""
    assert parse("{a: 1, b: 2}", "s.yaml", max_nodes=5).value == {"a": 1, "b": 2}
    error = fail("{a: 1, b: 2}", max_nodes=4)
    assert str(error) == "s.yaml:1:11: document too large (more than 4 keys and values)"  # the 2


def test_aliases_count_what_they_expand():
    """The first count sees an alias as one value; building counts what it expands to."""
    text = "a: &x [1, 2, 3]\nb: [*x, *x, *x]\n"  # 1 + 2 keys + 4 + 1 + 3 x 4 nodes
    assert parse(text, "s.yaml", max_nodes=20).value["b"] == [[1, 2, 3]] * 3
    assert str(fail(text, max_nodes=19)) == (
        "s.yaml:1:14: b[2][2]: document too large (more than 19 keys and values)"  # built
    )
    assert str(fail(text, max_nodes=9)) == (
        "s.yaml:2:9: document too large (more than 9 keys and values)"  # counted first: the 10th
    )


# --- text ----------------------------------------------------------------------------------------


def test_a_surrogate_escape_in_a_value_or_a_key_is_refused_at_it():
    """No UTF-8 file holds a surrogate; a YAML escape makes one, and printing it would fail."""
    assert str(fail('a: "x\\ud800"\n')) == (
        "s.yaml:1:4: a: not text: a surrogate (\\ud800, half of a UTF-16 pair) at character 2"
    )
    assert str(fail('b: {"\\ud83d\\ude97": 1}\n')).startswith(
        "s.yaml:1:5: b: not text: a surrogate (\\ud83d, half of a UTF-16 pair) at character 1"
    )
    assert value('a: "ok \\u00e9 \\U0001F697"\n') == {"a": "ok \u00e9 \U0001f697"}


def test_a_command_lines_byte_that_is_not_utf8_is_refused_at_it():
    """Python decodes such a byte of argv to U+DC80-U+DCFF (surrogateescape)."""
    assert str(fail("a: 1\nb: x\udcff\n")) == "s.yaml:2:5: not UTF-8 text: the byte 0xff"


# --- tags ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("!!int abc", "expected a whole number (got 'abc')"),
        ("!!int 1.5", "expected a whole number (got '1.5')"),
        ("!!float abc", "expected a number (got 'abc')"),
        ("!!bool maybe", "expected true or false (got 'maybe')"),
    ],
)
def test_a_tagged_scalar_that_is_not_its_type(text, message):
    error = fail(f"x: 1\nvalue: {text}\n")
    assert str(error) == f"s.yaml:2:8: value: {message}"
    assert (error.line, error.column, error.path, error.message) == (2, 8, ("value",), message)


def test_a_tagged_scalar_in_a_list_is_located():
    error = fail("x: 1\nvalue: [1, !!float abc]\n")
    assert str(error) == "s.yaml:2:12: value[1]: expected a number (got 'abc')"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("!!int 42", 42),
        ("!!int 0x1f", 31),
        ("!!float 1", 1.0),
        ("!!float 1e3", 1000.0),
        ("!!bool yes", True),
        ("!!bool false", False),
        ("!!null ~", None),
        ("!!str abc", "abc"),
    ],
)
def test_a_tagged_scalar_of_its_type(text, expected):
    result = value(text)
    assert result == expected and type(result) is type(expected)


@pytest.mark.parametrize("text", ["10", "1e3", "1.5"])
def test_an_explicit_str_tag_keeps_the_text(text):
    assert value(f"!!str {text}") == text


def test_a_null_tag_on_text_is_refused():
    assert fail("!!null abc").message == "expected null (got 'abc')"


@pytest.mark.parametrize(
    ("text", "tag"),
    [
        ("!!python/object:os.system {}", "python/object:os.system"),
        ("!!python/object/apply:os.system ['echo hi']", "python/object/apply:os.system"),
        ("!!python/name:os.system", "python/name:os.system"),
        ("!!python/tuple [1]", "python/tuple"),
        ("!!binary aGk=", "binary"),
        ("!!set {a}", "set"),
        ("!!omap [a: 1]", "omap"),
    ],
)
def test_unsupported_tags_are_refused(text, tag):
    error = fail(f"x: {text}\n")
    assert str(error) == f"s.yaml:1:4: x: unsupported YAML tag (got tag:yaml.org,2002:{tag})"


def test_a_date_stays_text():
    assert value("2001-01-01") == "2001-01-01"
    assert value("!!timestamp 2001-01-01") == "2001-01-01"


# --- numbers -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "number"),
    [
        ("1e3", 1000.0),
        ("1E3", 1000.0),
        ("+1e3", 1000.0),
        ("1e+3", 1000.0),
        ("-2.5E-3", -0.0025),
        ("1e300", 1e300),
        (".5e1", 5.0),
        ("1.5", 1.5),
    ],
)
def test_exponent_numbers_are_floats(text, number):
    result = value(f"x: {text}\n")["x"]
    assert type(result) is float and result == number


def test_whole_numbers_stay_integers():
    assert value("[10, -3, 0]") == [10, -3, 0]
    assert all(type(v) is int for v in value("[10, -3, 0]"))


@pytest.mark.parametrize(
    "text", ["'1e3'", '"1e3"', "1.2.3", "1e", "e3", "1e3.5", "v1e3", "1e3 px", "'10'"]
)
def test_text_that_is_not_a_number_stays_text(text):
    result = value(f"x: {text}\n")["x"]
    assert isinstance(result, str)
    assert result == text.strip("'\"")


# --- characters YAML does not allow --------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "line", "column", "code"),
    [
        ("a: 1\nb: x\x07y\n", 2, 5, "0007"),
        ("a\x00", 1, 2, "0000"),
        ("\x1b[31m", 1, 1, "001B"),
        ("a: 1\n\n  \ufffe", 3, 3, "FFFE"),
    ],
)
def test_a_character_yaml_does_not_allow_is_located(text, line, column, code):
    error = fail(text)
    assert str(error) == (
        f"s.yaml:{line}:{column}: YAML syntax error: character U+{code} is not allowed in YAML"
    )
    assert (error.line, error.column) == (line, column)


def test_tabs_newlines_and_astral_characters_are_allowed():
    assert value('a: "x\ty"\r\nb: \U0001f697\n') == {"a": "x\ty", "b": "\U0001f697"}


# --- the error class and its text ----------------------------------------------------------------

BAD = [
    "name: t: u",
    "size: [400, 200",
    flow_lists(1000),
    "&a [*a]",
    "!!int abc",
    "!!python/object:os.system {}",
    "a: 1\nb: x\x07y\n",
    "a: {<<: {b: 1}}",
    "a: 1\na: 2\n",
    "[1, 2]: x",
]


@pytest.mark.parametrize("text", BAD)
def test_every_error_is_one_located_line(text):
    error = fail(text)
    assert one_line(error), repr(str(error))
    assert str(error).startswith(f"s.yaml:{error.line}:{error.column}: ")
    assert error.line >= 1 and error.column >= 1


@pytest.mark.parametrize("text", BAD)
def test_the_callers_error_class_is_raised(text):
    with pytest.raises(MyError) as info:
        parse(text, "s.yaml", error=MyError)
    assert type(info.value) is MyError


def test_an_empty_document_is_none():
    doc = parse("", "s.yaml")
    assert doc.value is None and doc.where(()) == (1, 1)
