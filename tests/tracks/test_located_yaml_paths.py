"""libyaml's composer (the fast path of located_yaml.parse) gives the same values, locations
and errors as the Python composer it stands in for."""

from __future__ import annotations

import pytest
import yaml

from symnav.tracks.infra import located_yaml
from symnav.tracks.infra.located_yaml import SourceError

DOCUMENTS = [
    "a: 1\nb: [1, 2.5, 1e3, -1E-5, .inf, -.inf, .nan, 0x10, 0o7, 1_000]\n",
    "when: 1:30\nday: 2001-12-14\nflags: [yes, no, on, off, true, False, ~, null, '']\n",
    "text: |\n  two\n  lines\nfolded: >\n  one\n  line\nq: 'it''s'\ndq: \"tab\\there\"\n",
    "nested:\n  - - 1\n    - [2, {x: 3, y: [4]}]\n  - {}\n  - []\nunicode: é ü 日本\n",
    "- 0.1\n- -0.25\n- 3\n- 1.0e-300\n- 12345678901234567890\n",
    "top:\n  deep: {a: {b: {c: {d: [1, [2, [3]]]}}}}\n  'quoted key': 1\n  \"2\": two\n",
    "",
    "# only a comment\n",
    "empty:\nnone: ~\n",
    "k: !!str 1\nn: !!int '7'\nf: !!float '2'\n",
    "k: !!int abc\n",
    "k: !!python/name:os.system x\n",
    "a: 1\na: 2\n",
    "<<: {a: 1}\n",
    "[1, 2]: x\n",
    "a: &x [1, 2]\nb: *x\n",
    "a: [1, 2\n",
    "a: b: c\n",
    'key: "unterminated\n',
    "- a\nb: c\n",
    "big: 1" + "0" * 200 + "\n",
]


def _parsed(text: str, *, fast: bool, monkeypatch) -> tuple:
    if not fast:
        monkeypatch.setattr(located_yaml, "_CLoader", None)
    try:
        doc = located_yaml.parse(text, "t.yaml")
    except SourceError as exc:
        return ("error", str(exc))
    finally:
        monkeypatch.undo()
    return (repr(doc.value), doc.locations, doc.key_locations)


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml has one path")
@pytest.mark.parametrize("text", DOCUMENTS)
def test_both_composers_agree(text, monkeypatch):
    assert _parsed(text, fast=True, monkeypatch=monkeypatch) == _parsed(
        text, fast=False, monkeypatch=monkeypatch
    )


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml has one path")
def test_a_large_list_takes_the_fast_path(monkeypatch):
    calls = []
    real = located_yaml._fast_node
    monkeypatch.setattr(located_yaml, "_fast_node", lambda text: calls.append(1) or real(text))
    doc = located_yaml.parse("genes:\n" + "".join(f"- {i / 7!r}\n" for i in range(1000)), "b")
    assert calls == [1] and doc.value["genes"][999] == 999 / 7
    assert doc.locations[("genes", 999)] == (1001, 3)
