"""The one typed reader: each check's value, and each rule's one wording."""

from __future__ import annotations

import math

import pytest

from symnav.tracks.infra import located_yaml
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.typed_reader import TypedReader


class _Error(SourceError):
    pass


def _reader() -> TypedReader:
    return TypedReader(lambda path, message: _Error("f.csv", 3, 1, path, message))


def _message(call) -> str:
    with pytest.raises(_Error) as info:
        call()
    return str(info.value)


def test_numbers():
    r = _reader()
    assert r.number(("x",), 3) == 3.0 and isinstance(r.number(("x",), 3), float)
    assert r.number(("x",), -0.5, minimum=-1) == -0.5
    assert _message(lambda: r.number(("x",), True)) == "f.csv:3:1: x: expected a number (got True)"
    assert _message(lambda: r.number(("x",), "1")) == "f.csv:3:1: x: expected a number (got '1')"
    nan = _message(lambda: r.number(("x",), math.nan))
    assert nan.endswith("expected a finite number (got nan)")
    big = _message(lambda: r.number(("x",), 10**400))
    assert big.endswith("expected a finite number (got an integer of about 401 digits)")
    assert _message(lambda: r.number(("x",), -2, minimum=-1)).endswith("must be >= -1 (got -2)")
    assert _message(lambda: r.number(("x",), 0, above=0)).endswith("must be > 0 (got 0)")
    text = _message(lambda: r.number(("x",), 7.5, maximum=5, unit=" px"))
    assert text.endswith("x: must be <= 5 px (got 7.5)")


def test_whole_numbers():
    r = _reader()
    assert r.whole(("n",), 3.0) == 3 and type(r.whole(("n",), 3.0)) is int
    assert r.whole(("n",), 7, minimum=1, maximum=7) == 7
    assert _message(lambda: r.whole(("n",), 2.5)).endswith("n: expected a whole number (got 2.5)")
    assert _message(lambda: r.whole(("n",), False)).endswith("expected a whole number (got False)")
    assert _message(lambda: r.whole(("n",), 0, minimum=1)).endswith("must be >= 1 (got 0)")
    assert _message(lambda: r.whole(("n",), 101, maximum=100)).endswith("must be <= 100 (got 101)")


def test_strings_booleans_choices():
    r = _reader()
    assert r.string(("s",), "a") == "a" and r.string(("s",), "", empty=True) == ""
    assert _message(lambda: r.string(("s",), " ")).endswith("expected a non-empty string (got ' ')")
    assert _message(lambda: r.string(("s",), 5, empty=True)).endswith("expected a string (got 5)")
    too_long = _message(lambda: r.string(("s",), "abcd", max_length=3))
    assert too_long.endswith("must be at most 3 characters (got 4)")
    assert r.boolean(("b",), False) is False
    assert _message(lambda: r.boolean(("b",), 0)).endswith("expected true or false (got 0)")
    assert r.choice(("c",), "ga", ("ga", "cmaes")) == "ga"
    text = _message(lambda: r.choice(("c",), "cmaez", ("ga", "cmaes")))
    assert text == "f.csv:3:1: c: must be one of ga, cmaes (got 'cmaez'); did you mean cmaes?"
    assert _message(lambda: r.choice(("c",), 1, ("ga",))).endswith("must be one of ga (got 1)")


def test_sequences():
    r = _reader()
    assert r.sequence(("l",), (1, 2), length=2) == [1, 2]
    assert _message(lambda: r.sequence(("l",), "ab", "points")).endswith(
        "l: expected a list of points (got 'ab')"
    )
    assert _message(lambda: r.sequence(("l",), [1], "numbers", length=2)).endswith(
        "expected a list of 2 numbers (got [1])"
    )
    assert _message(lambda: r.sequence(("l",), [], non_empty=True)).endswith(
        "expected a non-empty list of values (got [])"
    )
    assert _message(lambda: r.sequence(("l",), [1, 2, 3], max_items=2)).endswith(
        "at most 2 entries (got 3)"
    )
    assert r.strings(("l",), ["a", "b"]) == ("a", "b")
    assert _message(lambda: r.strings(("l",), ["a", ""])).endswith(
        "l[1]: expected a non-empty string (got '')"
    )


def test_mappings_locate_an_unknown_key_at_the_key():
    doc = located_yaml.parse("top:\n  a: 1\n  bb: 2\n", "t.yaml")
    r = TypedReader.of(doc, _Error)
    value = doc.value["top"]
    assert r.mapping(("top",), value, ("a",), ("bb",)) == {"a": 1, "bb": 2}
    assert r.mapping(("top",), value, ("a",), closed=False) == {"a": 1, "bb": 2}
    text = _message(lambda: r.mapping(("top",), value, ("a",), ("b",)))
    assert text == "t.yaml:3:3: top.bb: unknown key (allowed: a, b); did you mean b?"
    text = _message(lambda: r.mapping(("top",), value, ("a", "bb", "c")))
    assert text == "t.yaml:2:3: top.c: missing (required: a, bb, c)"  # at the mapping
    assert _message(lambda: r.mapping(("top", "a"), 1)) == (
        "t.yaml:2:6: top.a: expected a mapping (got 1)"
    )


def test_cells():
    r = _reader()
    assert r.number_cell(("x",), "0.25", minimum=0) == 0.25
    assert r.whole_cell(("g",), "12", minimum=1) == 12
    assert r.flag_cell(("s",), "1") is True and r.flag_cell(("s",), "0") is False
    assert _message(lambda: r.number_cell(("x",), "abc")).endswith("expected a number (got 'abc')")
    assert _message(lambda: r.number_cell(("x",), "inf")).endswith(
        "expected a finite number (got 'inf')"
    )
    assert _message(lambda: r.number_cell(("x",), "-1", minimum=0)).endswith(
        "must be >= 0 (got '-1')"
    )
    assert _message(lambda: r.whole_cell(("g",), "1.5")).endswith(
        "expected a whole number (got '1.5')"
    )
    assert _message(lambda: r.whole_cell(("g",), "0", minimum=1)).endswith("must be >= 1 (got '0')")
    assert r.whole_cell(("g",), "-" + "9" * 18) == -(10**18 - 1)
    assert _message(lambda: r.whole_cell(("g",), "1" * 19)).endswith(
        f"expected a whole number (got '{'1' * 19}')"
    )
    assert r.whole_cell(("e",), "7" * 40, minimum=0, max_digits=4000) == int("7" * 40)
    assert _message(lambda: r.whole_cell(("e",), "7" * 41, max_digits=40)).endswith(
        f"expected a whole number (got '{'7' * 41}')"
    )
    assert _message(lambda: r.flag_cell(("s",), "yes")).endswith("expected 0 or 1 (got 'yes')")
