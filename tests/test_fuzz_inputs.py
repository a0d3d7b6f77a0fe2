"""Fuzz tests: every reader of user input raises only the project's errors, on one line.

The readers (YAML parsing, track files, --set overrides and config files, a run folder's
best.yaml, history.csv and checkpoint.npz, and load_controller) get generated and mutated
input; each call must return normally or raise a `SourceError` (TrackFormatError,
ConfigError, RunFileError, ControllerError) or a `ParamError` whose message is one line.
Anything else (ValueError, TypeError, KeyError, RecursionError, OverflowError, a yaml or
numpy error) fails, as does a call that takes longer than HANG_SECONDS.

The twelve bugs these properties found (A-L) are fixed; each keeps its own property with its
minimal example (`test_fixed_bug_*`, at the end), so that it cannot come back unseen.

Reproducible: derandomized, no example database. `--hypothesis-show-statistics` lists, per
property, how often each reader returned or raised which error.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import math
import re
import shutil
import signal
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from symnav.agents.network import NetworkSpec
from symnav.app.replay.controller import load_controller
from symnav.app.runs.best_file import read_best
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import read_history
from symnav.app.setup.config import load_config
from symnav.app.setup.sections import SECTIONS
from symnav.tracks import builtin, track_file
from symnav.tracks.infra.located_yaml import SourceError, parse
from symnav.tracks.infra.param_error import ParamError
from symnav.tracks.infra.source_file import decode_text

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)

PROJECT_ERRORS = (SourceError, ParamError)
HANG_SECONDS = 10.0  # one call of a reader longer than this counts as a hang
LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"  # what str.splitlines splits at


def fuzz(examples: int, **options):
    """Reproducible settings: a fixed example count, no deadline, no example database."""
    return settings(
        max_examples=examples,
        **options,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.filter_too_much,
            HealthCheck.large_base_example,
        ],
    )


# ---------------------------------------------------------------- the rule


class ReaderHang(AssertionError):
    """A reader ran longer than HANG_SECONDS."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise ReaderHang in the block after `seconds` (POSIX main thread; elsewhere no limit)."""
    if not hasattr(signal, "setitimer"):
        yield
        return

    def alarm(signum, frame):
        raise ReaderHang(f"still reading after {seconds:g} s")

    try:
        previous = signal.signal(signal.SIGALRM, alarm)
    except ValueError:  # not the main thread
        yield
        return
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def breaks(text: str) -> bool:
    return any(c in text for c in LINE_BREAKS)


def one_line(text: str) -> bool:
    return bool(text) and "\n" not in text and "\r" not in text and len(text.splitlines()) == 1


def only_project_errors(read, *args, **kwargs):
    """`read(*args, **kwargs)`, or the project error it raised, checked to be one line; any
    other exception propagates (and fails the test), as does a hang."""
    try:
        with time_limit(HANG_SECONDS):
            value = read(*args, **kwargs)
    except PROJECT_ERRORS as exc:
        event(f"{read.__name__}: {type(exc).__name__}")
        text = str(exc)
        assert one_line(text), f"{type(exc).__name__} is not one line: {text!r}"
        return exc
    event(f"{read.__name__}: returned")
    return value


# ---------------------------------------------------------------- YAML value texts


def long_digits(alphabet: str, min_len: int, max_len: int) -> st.SearchStrategy[str]:
    """Digit strings of min_len..max_len characters (a repeated pattern: long but cheap to draw)."""
    return st.tuples(
        st.sampled_from(alphabet[1:]),
        st.text(alphabet, min_size=1, max_size=4),
        st.integers(min_len, max_len),
    ).map(lambda t: (t[0] + t[1] * t[2])[: t[2]])


SIGNS = st.sampled_from(["", "", "-", "+"])


def integer_texts() -> st.SearchStrategy[str]:
    """YAML 1.1 integers in every notation and of any size: decimals beyond any float (bug B)
    and beyond 4300 digits, hex, octal, binary and base-60 integers up to and beyond 4300
    decimal digits (bug C)."""
    return st.one_of(
        st.integers(-(10**20), 10**20).map(str),
        st.sampled_from(["0", "-0", "+0", "00", "1_000", "-1", "2", "3", "7", "25", "1000"]),
        st.tuples(SIGNS, long_digits("0123456789", 1, 330)).map("".join),
        st.tuples(SIGNS, long_digits("0123456789", 1, 6000)).map("".join),
        st.tuples(SIGNS, long_digits("0123456789abcdefABCDEF", 1, 6000)).map(
            lambda t: f"{t[0]}0x{t[1]}"
        ),
        st.tuples(SIGNS, long_digits("01234567", 1, 6000)).map(lambda t: f"{t[0]}0{t[1]}"),
        st.tuples(SIGNS, st.text("01_", min_size=1, max_size=70)).map(lambda t: f"{t[0]}0b{t[1]}"),
        st.tuples(
            SIGNS,
            st.integers(1, 10**6),
            st.lists(st.integers(0, 59), min_size=1, max_size=5)
            | st.integers(1, 3000).map(lambda n: [59] * n),
        ).map(lambda t: t[0] + ":".join(map(str, [t[1], *t[2]]))),
        st.sampled_from(["0o17", "0x", "0b", "0x_", "1__2", "09", "1:60", "1:2:3"]),
    )


FLOAT_TEXTS = st.one_of(
    st.floats().map(repr),
    st.floats(allow_nan=False, allow_infinity=False).map(lambda f: f"{f:e}"),
    st.tuples(SIGNS, st.integers(0, 99), st.integers(-1000, 1000)).map(
        lambda t: f"{t[0]}{t[1]}e{t[2]}"
    ),
    st.sampled_from(
        """.inf -.inf +.inf .Inf .INF .nan .NaN .NAN nan inf 1e308 1.7976931348623157e308 1.8e308
        1e309 -1e309 1e-400 5e-324 -0.0 0.0 1e3 1E3 -1e3 1e+3 1. .5 1_000.5 6.8523015e+5
        685.230_15e+03 190:20:30.15 1e e3 1e+ 0e0 -0. 1.0e-3""".split()
    ),
)
WORDS = st.text("abcdefghijklmnopqrstuvwxyz_-./0123456789", min_size=1, max_size=12).filter(
    lambda s: s[0] not in "-." and s != "_"
)
STRING_TEXTS = st.one_of(
    WORDS,
    st.text(max_size=20).map(json.dumps),  # double-quoted, JSON escapes are YAML escapes
    st.text(max_size=12).map(lambda s: "'" + s.replace("'", "''") + "'"),
    st.sampled_from(
        """"" '' basic lidar symmetric unconstrained geodesic straight map1 map6 none pymunk
        batched tournament roulette 2001-12-14 2001-12-14t21:59:43.10-05:00""".split()
    ),
)
OTHER_SCALARS = st.sampled_from(
    ["", *"true false True FALSE yes no on off y n ~ null Null NULL = <<".split()]
)
TAGS = st.sampled_from(
    """!!int !!float !!bool !!null !!str !!binary !!timestamp !!seq !!map !!set !!omap !!pairs
    !!merge !!value !!python/object:os.system !!python/name:os.system !!python/tuple
    !!python/object/apply:os.system !local ! !<tag:yaml.org,2002:int>
    !<tag:example.com,2000:app/x>""".split()
)
ANCHORS = st.sampled_from(["a", "b", "x1"])
BROKEN = st.one_of(
    st.sampled_from(
        """[ ] { } & * &a *a *zz | > --- ... @ ` ! !! ' " : , \\ "\\x" "\\ud800" "\\U0010ffff"
        \x00 \x1b \ufeff1 \x7f""".split()
    ),
    st.sampled_from(
        ["[1, ", "{a: ", "&a [*a]", "&a {k: *a}", "? ", "%YAML 1.1", "- ", "a: b: c", "[a: b]"]
    ),
    st.sampled_from(["{a, b}", "- - -", "!!int !!str 1", "\t1", "1 #c", "a #", "[1]x"]),
    st.integers(60, 3000).map(lambda n: "[" * n + "]" * n),
    st.integers(60, 3000).map(lambda n: "[" * n),
    st.integers(60, 500).map(lambda n: "{a: " * n + "1" + "}" * n),
)


def value_texts(keys=WORDS) -> st.SearchStrategy[str]:
    """One YAML value on one line, any kind: numbers of any size and notation, strings,
    booleans, nulls, tags, anchors and aliases, nested flow lists and mappings, broken syntax."""
    leaves = st.one_of(
        integer_texts(),
        FLOAT_TEXTS,
        STRING_TEXTS,
        OTHER_SCALARS,
        BROKEN,
    )
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            st.lists(inner, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
            st.lists(st.tuples(keys, inner), max_size=3).map(
                lambda kv: "{" + ", ".join(f"{k}: {v}" for k, v in kv) + "}"
            ),
            st.tuples(TAGS, inner).map(" ".join),
            st.tuples(ANCHORS, inner).map(lambda t: f"&{t[0]} {t[1]}"),
            st.tuples(inner, ANCHORS).map(lambda t: f"[{t[0]}, *{t[1]}]"),
        ),
        max_leaves=6,
    )


VALUES = value_texts()

# ---------------------------------------------------------------- mutations of a document

SENTINEL = "FUZZ_VALUE_{}"
KEY_TEXT = st.one_of(
    WORDS,
    st.text(
        st.characters(blacklist_categories=("Cs",), blacklist_characters=LINE_BREAKS),
        min_size=1,
        max_size=8,
    ).map(json.dumps),
)


def paths_of(value, prefix: tuple = ()) -> list[tuple]:
    """Every path into `value`, the root included (dict keys and list indices)."""
    found = [prefix]
    if isinstance(value, dict):
        for key, item in value.items():
            found += paths_of(item, (*prefix, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found += paths_of(item, (*prefix, i))
    return found


def _at(doc, path: tuple):
    for part in path:
        doc = doc[part]
    return doc


def mutate_document(data, doc, *, under: tuple[str, ...] = (), values=None, keys=KEY_TEXT):
    """`doc` as YAML text after 1-4 structural mutations drawn from `data`: a value replaced
    by a generated YAML value, a key or item deleted, a key or item added.

    `under` limits the mutated paths to those top-level keys (all when empty)."""
    values = values if values is not None else VALUES
    doc = copy.deepcopy(doc)
    snippets: list[str] = []
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        paths = [p for p in paths_of(doc) if not under or (p and p[0] in under)]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths), label="path")
        operation = data.draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if operation == "replace" or (operation == "delete" and not path):
            snippets.append(data.draw(values, label="value"))
            marker = SENTINEL.format(len(snippets) - 1)
            if path:
                _at(doc, path[:-1])[path[-1]] = marker
            else:
                doc = marker
        elif operation == "delete":
            del _at(doc, path[:-1])[path[-1]]
        else:
            target = _at(doc, path)
            snippets.append(data.draw(values, label="value"))
            marker = SENTINEL.format(len(snippets) - 1)
            if isinstance(target, dict):
                target[data.draw(keys, label="key")] = marker
            elif isinstance(target, list):
                target.insert(data.draw(st.integers(0, len(target))), marker)
            elif path:
                _at(doc, path[:-1])[path[-1]] = [target, marker]
    flow = data.draw(st.sampled_from([False, None]), label="flow style")
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=flow, width=10**6)
    for i, snippet in enumerate(snippets):
        marker = re.compile(rf"(?<!\w){re.escape(SENTINEL.format(i))}(?!\w)")
        text = marker.sub(lambda _, snippet=snippet: snippet, text)
    return text


def extra_lines(values: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(["x: 1", "- 1", "  ", "\t", "&a", "*a", "%TAG ! tag:x,2000:", "---"]),
        st.sampled_from(["...", "? a", ": b", "#", "<<: *a", "format: 1", "format: 2", "  - 1"]),
        st.tuples(KEY_TEXT, values).map(lambda kv: f"{kv[0]}: {kv[1]}"),
    )


def mutate_text(data, text: str, values: st.SearchStrategy[str] | None = None) -> bytes:
    """`text` after 0-3 line or byte mutations, as bytes: a line duplicated (a duplicate key
    or item), deleted or inserted, the bytes truncated, a byte replaced or inserted."""
    raw = text.encode("utf-8")
    for _ in range(data.draw(st.integers(0, 3), label="text mutations")):
        lines = raw.split(b"\n")
        operation = data.draw(
            st.sampled_from(["duplicate", "delete", "insert", "truncate", "byte", "crlf", "bom"])
        )
        i = data.draw(st.integers(0, len(lines) - 1), label="line")
        if operation == "duplicate":
            lines.insert(i, lines[i])
        elif operation == "delete":
            del lines[i]
        elif operation == "insert":
            line = data.draw(extra_lines(values if values is not None else VALUES))
            lines.insert(i, line.encode("utf-8", "surrogatepass"))
        if operation in ("duplicate", "delete", "insert"):
            raw = b"\n".join(lines)
        elif operation == "truncate":
            raw = raw[: data.draw(st.integers(0, max(0, len(raw) - 1)), label="cut")]
        elif operation == "byte":
            at = data.draw(st.integers(0, len(raw)), label="at")
            new = data.draw(st.binary(min_size=1, max_size=3), label="bytes")
            raw = raw[:at] + new + raw[at + data.draw(st.integers(0, 1)) :]
        elif operation == "crlf":
            raw = raw.replace(b"\n", b"\r\n")
        else:
            raw = b"\xef\xbb\xbf" + raw
    return raw


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def run_copy(tmp_path_factory, train_tiny_run) -> Path:
    """A private copy of a tiny finished run (the trained folder itself is never touched)."""
    trained = train_tiny_run(tmp_path_factory.mktemp("fuzz_trained"))
    copied = tmp_path_factory.mktemp("fuzz_run") / "run"
    shutil.copytree(trained, copied)
    return copied


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """A folder the properties overwrite their generated files in."""
    return tmp_path_factory.mktemp("fuzz_scratch")


MAP1 = builtin.resolve("map1").read_text(encoding="utf-8")


# ---------------------------------------------------------------- 1. located_yaml.parse


@fuzz(400)
@given(st.text())
@example("\x00")
@example("a: \x85b")
@example("\ufeff\ufeffa: 1")
def test_parse_arbitrary_text(text):
    only_project_errors(parse, text, "f.yaml")


PY_KEYS = st.one_of(
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=8),
    st.integers(),
    st.booleans(),
    st.none(),
    st.floats(),
)
PY_VALUES = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.integers(-(10**4000), 10**4000),
        st.floats(),
        st.text(st.characters(blacklist_categories=("Cs",)), max_size=20),
        st.binary(max_size=16),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(PY_KEYS, inner, max_size=4)
    ),
    max_leaves=20,
)
INSERTS = st.one_of(
    TAGS.map(lambda t: t + " "), ANCHORS.map(lambda a: f"&{a} "), ANCHORS.map(lambda a: f"*{a} ")
)


@fuzz(300)
@given(
    PY_VALUES,
    st.fixed_dictionaries(
        {
            "default_flow_style": st.sampled_from([False, True, None]),
            "allow_unicode": st.booleans(),
            "canonical": st.booleans(),
            "explicit_start": st.booleans(),
            "width": st.sampled_from([20, 80, 10**6]),
            "indent": st.integers(2, 9),
        }
    ),
    st.data(),
)
def test_parse_generated_documents(value, options, data):
    """safe_dump'ed documents, then tags, anchors and aliases put before some values."""
    text = yaml.safe_dump(value, sort_keys=False, **options)
    spots = [m.end() for m in re.finditer(r": |- |\[|, |\? ", text)]
    for _ in range(data.draw(st.integers(0, 3), label="inserts")):
        if not spots:
            break
        at = data.draw(st.sampled_from(spots), label="at")
        text = text[:at] + data.draw(INSERTS, label="insert") + text[at:]
        spots = [m.end() for m in re.finditer(r": |- |\[|, |\? ", text)]
    only_project_errors(parse, text, "f.yaml")


@fuzz(150)
@given(st.lists(st.tuples(KEY_TEXT, VALUES), min_size=0, max_size=5))
def test_parse_generated_values(entries):
    """Block mappings of generated one-line values (tags, anchors, aliases, flow nesting)."""
    text = "".join(f"{key}: {value}\n" for key, value in entries)
    only_project_errors(parse, text, "f.yaml")


@fuzz(40)
@given(
    st.sampled_from(["flow", "block", "mixed", "laughs", "self"]),
    st.integers(1, 400),
    st.integers(1, 10),
)
@example("flow", 64, 1)
@example("flow", 65, 1)
@example("block", 65, 1)
@example("laughs", 9, 10)
def test_parse_deep_and_wide(kind, depth, fan):
    """Nesting past MAX_DEPTH in every style, alias bombs and self-referencing anchors."""
    if kind == "flow":
        text = "[" * depth + "]" * depth
    elif kind == "block":
        text = "".join("  " * i + "a:\n" for i in range(depth)) + "  " * depth + "1\n"
    elif kind == "mixed":
        text = "".join("  " * i + "- a: [{b: \n" for i in range(min(depth, 40)))
    elif kind == "laughs":
        levels = min(depth, 10)
        lines = ["a0: &a0 [" + ", ".join(["1"] * fan) + "]"]
        for i in range(1, levels):
            lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * fan) + "]")
        text = "\n".join(lines)
    else:
        text = f"a: &a [{'*a, ' * fan}1]\nb: &b {{k: *b, j: *a}}\nc: " + "[*b, " * depth
    only_project_errors(parse, text, "f.yaml")


# ---------------------------------------------------------------- 2. track_file.loads


TRACK = yaml.safe_load(MAP1)


@fuzz(250)
@given(st.data())
def test_track_mutations(data):
    """map1 with values replaced (any number, string, list, null, bool), keys deleted or added,
    then lines duplicated, deleted or inserted, bytes truncated or replaced."""
    text = mutate_document(data, TRACK, keys=KEY_TEXT | st.sampled_from(sorted(TRACK)))
    raw = mutate_text(data, text)
    decoded = only_project_errors(decode_text, raw, "t.yaml")
    if isinstance(decoded, str):
        only_project_errors(track_file.loads, decoded, "t.yaml")


@fuzz(200)
@given(st.data())
def test_track_text_mutations(data):
    """The file's own text (flow points, its key order) mutated line by line and byte by byte."""
    raw = mutate_text(data, MAP1)
    decoded = only_project_errors(decode_text, raw, "t.yaml")
    if isinstance(decoded, str):
        only_project_errors(track_file.loads, decoded, "t.yaml")


@fuzz(200)
@given(st.binary(max_size=200) | st.binary(max_size=40).map(lambda b: MAP1.encode()[:150] + b))
@example(b"\xef\xbb\xbf\x00")
@example(b"\xff")
@example(b"a: \xed\xa0\x80")  # an encoded surrogate
def test_track_random_bytes(raw):
    decoded = only_project_errors(decode_text, raw, "t.yaml")
    if isinstance(decoded, str):
        only_project_errors(track_file.loads, decoded, "t.yaml")


# ---------------------------------------------------------------- 3. load_config

FIELDS = sorted(
    f"{section}.{f.name}" for section, cls in SECTIONS.items() for f in dataclasses.fields(cls)
)
NAME_TEXT = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters=LINE_BREAKS + "="),
    max_size=12,
)


@fuzz(400)
@given(st.lists(st.tuples(st.sampled_from(FIELDS), VALUES), min_size=1, max_size=3))
@example([("network.hidden", "[[1]]")])
@example([("sensor.beams", "[")])
@example([("track.name", "")])
@example([("run.seed", "1" + "0" * 300)])
@example([("network.hidden", "[1" + "0" * 300 + "]")])
def test_config_set_values(overrides):
    only_project_errors(load_config, None, [f"{name}={value}" for name, value in overrides])


@fuzz(300)
@given(
    st.one_of(
        NAME_TEXT,  # no `=` and no dot, mostly
        st.tuples(NAME_TEXT, VALUES).map("=".join),
        st.tuples(st.sampled_from(sorted(SECTIONS)) | NAME_TEXT, NAME_TEXT, VALUES).map(
            lambda t: f"{t[0]}.{t[1]}={t[2]}"
        ),
        st.tuples(st.sampled_from(FIELDS), NAME_TEXT, VALUES).map(
            lambda t: f"{t[0]}.{t[1]}={t[2]}"
        ),
        st.tuples(st.sampled_from(FIELDS), st.sampled_from([" =", "= ", "==", "=\n", "=\t"])).map(
            "".join
        ),
        st.sampled_from(["", "=", ".", ".=", "a.=", ".a=1", "ga=1", "ga.=1", " . = ", "ga..x=1"]),
    )
)
def test_config_malformed_items(item):
    only_project_errors(load_config, None, [item])


@pytest.fixture(scope="module")
def config_doc(run_copy) -> dict:
    return yaml.safe_load((run_copy / "config.yaml").read_text(encoding="utf-8"))


@fuzz(200)
@given(st.data())
def test_config_files(config_doc, scratch, data):
    """The run's resolved config.yaml mutated (values, keys, lines, bytes), or a generated
    document of sections and keys, read from a file, with or without an override."""
    if data.draw(st.booleans(), label="generated"):
        sections = st.sampled_from(sorted(SECTIONS)) | KEY_TEXT
        names = st.sampled_from(FIELDS).map(lambda n: n.split(".")[1]) | KEY_TEXT
        body = st.lists(st.tuples(names, VALUES), max_size=4)
        doc = data.draw(st.lists(st.tuples(sections, body | VALUES), max_size=4))
        text = "".join(
            f"{name}:\n" + "".join(f"  {k}: {v}\n" for k, v in entries)
            if isinstance(entries, list)
            else f"{name}: {entries}\n"
            for name, entries in doc
        )
    else:
        text = mutate_document(data, config_doc, values=VALUES)
    path = scratch / "config.yaml"
    path.write_bytes(mutate_text(data, text, VALUES))
    overrides = data.draw(st.lists(st.sampled_from(FIELDS), max_size=1), label="override")
    only_project_errors(load_config, path, [f"{name}=1" for name in overrides])


# ---------------------------------------------------------------- 4. run files


@pytest.fixture(scope="module")
def best_doc(run_copy) -> dict:
    return yaml.safe_load((run_copy / "best.yaml").read_text(encoding="utf-8"))


BEST_SECTIONS = ("sensor", "vehicle", "episode", "network", "genes", "noise_seed")


@fuzz(200)
@given(st.data())
def test_best_mutations(best_doc, scratch, data):
    """best.yaml with values replaced in sensor/vehicle/episode/network/genes/noise_seed
    (or anywhere), keys deleted or added, lines duplicated, bytes truncated."""
    under = data.draw(st.sampled_from([BEST_SECTIONS, BEST_SECTIONS, ()]), label="under")
    keys = KEY_TEXT | st.sampled_from(
        "format generation fitness noise_seed provenance entropy spawn_key beams noise".split()
    )
    text = mutate_document(data, best_doc, under=under, values=VALUES, keys=keys)
    path = scratch / "best.yaml"
    path.write_bytes(mutate_text(data, text, VALUES))
    only_project_errors(read_best, path)


CSV_CELLS = st.one_of(
    st.integers(-5, 5).map(str),
    st.floats().map(repr),
    long_digits("0123456789", 1, 5000),
    st.sampled_from(["", " ", " 1", "1 ", "1,", "\x00"]),
    st.sampled_from('1e999 -1e999 nan inf -0.0 1_0 0x1f \u0661 １ +1 0 1 2 1.0 True "1"'.split()),
    st.text(max_size=6),
)
CSV_ROWS = st.lists(CSV_CELLS, min_size=0, max_size=9).map(",".join)


@pytest.fixture(scope="module")
def history_text(run_copy) -> str:
    return (run_copy / "history.csv").read_text(encoding="utf-8")


@fuzz(300)
@given(st.data())
def test_history_mutations(history_text, scratch, data):
    lines = history_text.split("\n")
    for _ in range(data.draw(st.integers(1, 4), label="row mutations")):
        i = data.draw(st.integers(0, len(lines)), label="row")
        operation = data.draw(st.sampled_from(["insert", "replace", "duplicate", "cell", "nul"]))
        if operation == "insert" or not lines or i == len(lines):
            lines.insert(i, data.draw(CSV_ROWS, label="new row"))
        elif operation == "replace":
            lines[i] = data.draw(CSV_ROWS, label="row")
        elif operation == "duplicate":
            lines.insert(i, lines[i])
        elif operation == "cell":
            cells = lines[i].split(",")
            j = data.draw(st.integers(0, len(cells) - 1), label="cell")
            cells[j] = data.draw(CSV_CELLS, label="value")
            lines[i] = ",".join(cells)
        else:
            at = data.draw(st.integers(0, len(lines[i])), label="at")
            lines[i] = lines[i][:at] + "\0" + lines[i][at:]
    path = scratch / "history.csv"
    path.write_bytes(mutate_text(data, "\n".join(lines)))
    only_project_errors(read_history, path)


@pytest.fixture(scope="module")
def checkpoint_bytes(run_copy) -> bytes:
    return (run_copy / "checkpoint.npz").read_bytes()


def _members(raw: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        return {info.filename: zf.read(info) for info in zf.infolist()}


def _archive(members: dict[str, bytes], compression: int) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression) as zf:
        for name, content in members.items():
            zf.writestr(name, content)
    return buffer.getvalue()


def _npy_header(descr: str, fortran: str, shape: str) -> bytes:
    text = f"{{'descr': {descr}, 'fortran_order': {fortran}, 'shape': {shape}, }}"
    text += " " * (-(len(text) + 11) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text.encode("latin-1")


NPY_DESCR = st.sampled_from(
    [
        *"'<f8' '<f4' '<f2' '<i8' '<u8' '|b1' '|O' '<U4' '<U999999999999' '|S4' '|V8'".split(),
        *"'<M8[s]' '<c16' 'garbage' 1 None '>f8' '<f8 ()".split(),
        "[('a', '<i4')]",
        "[('a', '|O')]",
        "'" + "x" * 300 + "'",
    ]
)
NPY_SHAPE = st.one_of(
    st.lists(st.integers(-3, 40) | st.sampled_from([2**31, 2**62, 2**63, 2**64]), max_size=3).map(
        lambda s: "(" + "".join(f"{n}, " for n in s) + ")"
    ),
    st.sampled_from(["[12, 32]", "(1.5,)", "'x'", "None", "((1,),)", "(" * 300 + ")" * 300, ""]),
)
NPY_ARRAYS = hnp.arrays(
    st.sampled_from("<i8 <u8 |i1 <f8 <f4 <f2 <c16 |b1 <U4 |S4 <M8[s] <m8[s]".split()),
    hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
)


@fuzz(300)
@given(st.data())
def test_checkpoint_mutations(checkpoint_bytes, scratch, data):
    """checkpoint.npz with bytes flipped, cut or inserted (near the zip and .npy headers or
    anywhere), a member's .npy bytes or header changed inside a valid archive, or an array
    replaced, dropped or added."""
    raw = checkpoint_bytes
    operation = data.draw(st.sampled_from(["bytes", "member", "header", "arrays"]), label="kind")
    if operation == "bytes":
        headers = re.finditer(rb"PK\x03\x04|PK\x01\x02|PK\x05\x06|\x93NUMPY", raw)
        marks = [m.start() for m in headers]
        for _ in range(data.draw(st.integers(1, 4), label="flips")):
            near = data.draw(st.sampled_from(marks), label="mark") + data.draw(st.integers(0, 130))
            at = min(len(raw) - 1, data.draw(st.sampled_from([near, near, -1])))
            if at < 0:
                at = data.draw(st.integers(0, len(raw) - 1), label="anywhere")
            action = data.draw(st.sampled_from(["flip", "flip", "cut", "insert", "delete"]))
            if action == "flip":
                raw = raw[:at] + bytes([raw[at] ^ data.draw(st.integers(1, 255))]) + raw[at + 1 :]
            elif action == "cut":
                raw = raw[:at]
            elif action == "insert":
                raw = raw[:at] + data.draw(st.binary(min_size=1, max_size=8)) + raw[at:]
            else:
                raw = raw[:at] + raw[at + data.draw(st.integers(1, 64)) :]
            if not raw:
                break
    elif operation in ("member", "header"):
        members = _members(raw)
        name = data.draw(st.sampled_from(sorted(members)), label="member")
        content = members[name]
        if operation == "member":
            at = data.draw(st.integers(0, min(len(content), 140) - 1), label="at")
            change = data.draw(st.binary(min_size=0, max_size=4), label="bytes")
            content = content[:at] + change + content[at + data.draw(st.integers(0, 4)) :]
        else:
            header_end = content.index(b"\n") + 1
            fortran = data.draw(st.sampled_from(["False", "True", "0", "'x'"]))
            header = _npy_header(data.draw(NPY_DESCR), fortran, data.draw(NPY_SHAPE))
            content = header + content[header_end : header_end + data.draw(st.integers(0, 4000))]
        members[name] = content
        compression = data.draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]))
        raw = _archive(members, compression)
    else:
        with np.load(io.BytesIO(raw), allow_pickle=False) as loaded:
            arrays = {name: loaded[name] for name in loaded.files}
        for _ in range(data.draw(st.integers(1, 3), label="array changes")):
            names = sorted(arrays) + ["extra"]
            name = data.draw(st.sampled_from(names), label="array")
            action = data.draw(st.sampled_from(["replace", "replace", "drop", "text"]))
            if action == "drop":
                arrays.pop(name, None)
            elif action == "text":
                arrays[name] = np.str_(data.draw(st.text(max_size=20) | long_digits("09", 1, 4100)))
            else:
                arrays[name] = data.draw(NPY_ARRAYS, label="array value")
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        raw = buffer.getvalue()
    folder = scratch / "checkpoint"
    folder.mkdir(exist_ok=True)
    (folder / "checkpoint.npz").write_bytes(raw)
    only_project_errors(read_checkpoint, folder)


# ---------------------------------------------------------------- 5. load_controller

EDGES = st.sampled_from(
    [0.0, -0.0, 5e-324, 1e-300, -1.0, 0.01, 89.999, 90.0, 360.0, 10000.0, 10000.000001, 1e6 + 1]
)


def _between(low: float, high: float) -> st.SearchStrategy:
    """Mostly a value inside [low, high] (where the domain rules pass), sometimes an edge."""
    inside = st.floats(low, high) | st.integers(math.ceil(low), math.floor(high))
    return st.one_of(inside, inside, inside, EDGES)


PLAUSIBLE = {
    ("sensor", "model"): st.sampled_from(["basic", "camera", "lidar", "radar_long", "x"]),
    ("sensor", "noise"): st.sampled_from(["none", "factor", "additive", "multiplicative", ""]),
    ("sensor", "beams"): st.integers(1, 40) | st.sampled_from([0, -1, 1000, 1001, 7, 7, 7]),
    ("sensor", "fov_deg"): _between(1e-3, 360.0),
    ("sensor", "max_range"): _between(1.0, 1e6),
    ("sensor", "noise_std"): _between(0.0, 10.0),
    ("vehicle", "length"): _between(1.0, 200.0),
    ("vehicle", "width"): _between(1.0, 200.0),
    ("vehicle", "lf"): _between(0.0, 30.0),
    ("vehicle", "lr"): _between(0.0, 30.0),
    ("vehicle", "speed"): _between(0.0, 20.0),
    ("vehicle", "dt"): _between(0.01, 5.0),
    ("vehicle", "max_steer_deg"): _between(0.0, 89.0),
    ("episode", "max_ticks"): st.integers(1, 10**6) | st.sampled_from([0, 10**6 + 1]),
    ("episode", "stall_ticks"): st.integers(1, 10**6) | st.sampled_from([0, 10**6 + 1]),
    ("episode", "progress"): st.sampled_from(["geodesic", "straight", "x"]),
    ("episode", "progress_cell"): _between(0.5, 100.0),
}


def _consistent_best(data, best_doc: dict) -> dict:
    """best.yaml with plausible values that read_best mostly accepts: the network's layers
    follow sensor.beams and the genes follow the network."""
    doc = copy.deepcopy(best_doc)
    keys = sorted(PLAUSIBLE)
    for section, key in data.draw(st.lists(st.sampled_from(keys), max_size=3), label="fields"):
        doc[section][key] = data.draw(PLAUSIBLE[section, key], label=f"{section}.{key}")
    network = doc["network"]
    if data.draw(st.booleans(), label="new network"):
        network["kind"] = data.draw(st.sampled_from(["symmetric", "unconstrained"]))
        network["bias"] = data.draw(st.booleans()) and network["kind"] == "unconstrained"
        hidden = data.draw(st.lists(st.integers(1, 40), max_size=3), label="hidden")
        network["layers"] = [doc["sensor"]["beams"], *hidden, 2]
    elif network["layers"][0] != doc["sensor"]["beams"]:
        network["layers"] = [doc["sensor"]["beams"], *network["layers"][1:]]
    try:
        spec = NetworkSpec(tuple(network["layers"]), network["kind"], network["bias"])
    except (ParamError, TypeError):
        spec = None
    if spec is not None and len(doc["genes"]) != spec.n_genes:
        rng = np.random.default_rng(data.draw(st.integers(0, 2**32), label="genes seed"))
        doc["genes"] = rng.uniform(-1.0, 1.0, spec.n_genes).tolist()
    seed = doc["noise_seed"]
    if data.draw(st.booleans(), label="new noise seed"):
        seed["entropy"] = data.draw(st.integers(0, 2**128) | st.integers(0, 10**4000), label="e")
        seed["spawn_key"] = data.draw(st.lists(st.integers(0, 2**70), max_size=5), label="keys")
    track = doc["track"]
    if data.draw(st.booleans(), label="new track"):
        names = ["map1", "map2", "map6", "nope", "a/b.yaml", "a" * 300]
        track["name"] = data.draw(st.sampled_from(names))
        sources = [None, "", "/nonexistent/t.yaml", "/", "/dev/null", "a" * 300, track["source"]]
        track["source"] = data.draw(st.sampled_from(sources))
    if data.draw(st.booleans(), label="new provenance"):
        doc["provenance"]["track_sha256"] = data.draw(
            st.sampled_from(["0" * 64, "x", doc["provenance"]["track_sha256"]])
        )
    return doc


@fuzz(80)
@given(st.data())
def test_load_controller(best_doc, run_copy, scratch, data):
    """load_controller of best.yaml with plausible changes (most pass read_best), in a folder
    with the run's track copy, with or without a track or a seed given."""
    folder = scratch / "controller"
    folder.mkdir(exist_ok=True)
    shutil.copyfile(run_copy / "track.yaml", folder / "track.yaml")
    doc = _consistent_best(data, best_doc)
    path = folder / "best.yaml"
    text = yaml.safe_dump(doc, sort_keys=False)
    if data.draw(st.integers(0, 5), label="also mutated") == 0:
        text = mutate_document(data, doc, under=BEST_SECTIONS, values=VALUES)
    path.write_text(text, encoding="utf-8")
    passes = not isinstance(only_project_errors(read_best, path), Exception)
    track = data.draw(st.sampled_from([None, None, "map1", "map3", "nope", str(folder)]))
    seed = data.draw(st.none() | st.integers(0, 2**64 - 1), label="seed")
    target = data.draw(st.sampled_from([path, folder]), label="best or folder")
    event(f"read_best accepts it: {passes}")
    only_project_errors(load_controller, target, track, seed)


# ---------------------------------------------------------------- every reader: file names

PATH_NAMES = st.one_of(
    st.text(st.characters(blacklist_characters="/" + LINE_BREAKS), min_size=1, max_size=12),
    st.sampled_from([".", "..", "-", "~", " ", "x.yaml", "map1", "map1.yaml", "a" * 300]),
)
PATH_READERS = ("config", "track", "best", "history", "checkpoint", "controller", "as track")


def _path_reader(reader: str, path: Path, run_copy: Path):
    """The call of `reader` on `path`, and what a file or folder there should hold."""
    if reader == "config":
        return (load_config, path), run_copy / "config.yaml"
    if reader == "track":
        return (track_file.load, path), builtin.resolve("map1")
    if reader == "best":
        return (read_best, path), run_copy / "best.yaml"
    if reader == "history":
        return (read_history, path), run_copy / "history.csv"
    if reader == "checkpoint":
        return (read_checkpoint, path), run_copy / "checkpoint.npz"
    if reader == "controller":
        return (load_controller, path), run_copy / "best.yaml"
    return (load_controller, run_copy / "best.yaml", path), builtin.resolve("map1")


@fuzz(150)
@given(
    reader=st.sampled_from(PATH_READERS),
    name=PATH_NAMES,
    kind=st.sampled_from(["missing", "file", "folder", "run folder"]),
)
@example(reader="controller", name="run", kind="folder")  # a run folder without best.yaml
@example(reader="checkpoint", name="x", kind="file")  # a file where a folder is expected
def test_reader_paths(scratch, run_copy, reader, name, kind):
    """Every reader given a file or folder name of any characters, that names nothing, a
    file, an empty folder or a folder holding the file it wants."""
    base = Path(tempfile.mkdtemp(dir=scratch))
    path = base / name
    call, content = _path_reader(reader, path, run_copy)
    try:
        if kind == "file":
            shutil.copyfile(content, path)
        elif kind in ("folder", "run folder"):
            path.mkdir(exist_ok=True)
        if kind == "run folder":
            shutil.copyfile(content, path / content.name)
            shutil.copyfile(run_copy / "track.yaml", path / "track.yaml")
    except (OSError, ValueError):  # a name the file system refuses: it stays missing
        event("name refused by the file system")
    only_project_errors(*call)


# ---------------------------------------------------------------- known bugs (xfail)

KEY_WITH_BREAK = st.tuples(WORDS, st.sampled_from(list(LINE_BREAKS)), WORDS).map("".join)


def _key_reader(reader: str, key: str, scratch: Path, best_doc: dict):
    quoted = json.dumps(key)
    if reader == "parse":
        return parse, (f"{quoted}: 1\n{quoted}: 2\n", "f.yaml")
    if reader == "track":
        return track_file.loads, (MAP1 + f"{quoted}: 1\n", "t.yaml")
    if reader == "config file":
        path = scratch / "bug_a.yaml"
        path.write_text(f"{quoted}: {{}}\n", encoding="utf-8")
        return load_config, (path,)
    if reader == "config key":
        path = scratch / "bug_a.yaml"
        path.write_text(f"ga: {{{quoted}: 1}}\n", encoding="utf-8")
        return load_config, (path,)
    if reader == "--set":
        return load_config, (None, [f"{key}.population=1"])
    path = scratch / "bug_a_best.yaml"
    path.write_text(yaml.safe_dump({**best_doc, key: 1}, sort_keys=False), encoding="utf-8")
    return read_best, (path,)


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["parse", "track", "config file", "config key", "--set", "best"]),
    key=KEY_WITH_BREAK,
)
@example(reader="parse", key="a\nb")  # '"a\nb": 1\n"a\nb": 2' -> 'f.yaml:2:1: a<LF>b: dup...'
@example(reader="track", key="a\nb")
@example(reader="config file", key="a\nb")
@example(reader="config key", key="a\nb")
@example(reader="--set", key="a\nb")
@example(reader="best", key="a\nb")
def test_fixed_bug_line_break_in_field_path(scratch, best_doc, reader, key):
    read, args = _key_reader(reader, key, scratch, best_doc)
    only_project_errors(read, *args)


@fuzz(20, report_multiple_bugs=False)
@given(
    name=st.sampled_from(["vehicle.length", "ga.gene_low", "run.seed", "run.generations"]),
    sign=SIGNS,
    digits=long_digits("0123456789", 310, 4300),
    in_file=st.booleans(),
)
@example(name="vehicle.length", sign="", digits="2" + "0" * 308, in_file=False)
@example(name="run.seed", sign="-", digits="2" + "0" * 308, in_file=False)
@example(name="vehicle.length", sign="", digits="2" + "0" * 308, in_file=True)
def test_fixed_bug_whole_number_beyond_float_in_config(scratch, name, sign, digits, in_file):
    if in_file:
        section, key = name.split(".")
        path = scratch / "bug_b.yaml"
        path.write_text(f"{section}:\n  {key}: {sign}{digits}\n", encoding="utf-8")
        only_project_errors(load_config, path)
    else:
        only_project_errors(load_config, None, [f"{name}={sign}{digits}"])


def _big_int_reader(reader: str, number: str, scratch: Path, best_doc: dict, run_copy: Path):
    if reader == "parse key":
        return parse, (f"? {number}\n: 1\n", "f.yaml")
    if reader == "track":
        return track_file.loads, (MAP1.replace("format: 1", f"format: {number}"), "t.yaml")
    if reader == "--set":
        return load_config, (None, [f"sensor.beams={number}"])
    text = yaml.safe_dump(best_doc, sort_keys=False).replace("format: 1", f"format: {number}")
    path = scratch / "bug_c" / "best.yaml"
    path.parent.mkdir(exist_ok=True)
    shutil.copyfile(run_copy / "track.yaml", path.parent / "track.yaml")
    path.write_text(text, encoding="utf-8")
    return (read_best, (path,)) if reader == "best" else (load_controller, (path,))


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["parse key", "track", "--set", "best", "load_controller"]),
    pattern=st.sampled_from(["0x1{}", "0xf{}", "07{}", "-0x1{}"]),
    zeros=st.integers(3600, 4000),
)
@example(reader="parse key", pattern="0x1{}", zeros=3600)  # '? 0x1000...\n: 1'
@example(reader="track", pattern="0x1{}", zeros=3600)  # 'format: 0x1000...' in map1
@example(reader="--set", pattern="0x1{}", zeros=3600)  # '--set sensor.beams=0x1000...'
@example(reader="best", pattern="0x1{}", zeros=3600)  # 'format: 0x1000...' in best.yaml
@example(reader="load_controller", pattern="0x1{}", zeros=3600)
def test_fixed_bug_integer_too_long_for_text(scratch, best_doc, run_copy, reader, pattern, zeros):
    digits = "0" * zeros if "x" in pattern else "7" * (zeros * 4 // 3)
    number = pattern.format(digits)
    read, args = _big_int_reader(reader, number, scratch, best_doc, run_copy)
    only_project_errors(read, *args)


def _empty_number_reader(reader: str, text: str, scratch: Path, best_doc: dict):
    if reader == "parse":
        return parse, (text, "f.yaml")
    if reader == "track":
        return track_file.loads, (MAP1.replace("lane_width: 80", f"lane_width: {text}"), "t.yaml")
    if reader == "--set":
        return load_config, (None, [f"ga.population={text}"])
    if reader == "config file":
        path = scratch / "bug_d.yaml"
        path.write_text(f"ga:\n  population: {text}\n", encoding="utf-8")
        return load_config, (path,)
    path = scratch / "bug_d_best.yaml"
    best = yaml.safe_dump(best_doc, sort_keys=False).replace("format: 1", f"format: {text}")
    path.write_text(best, encoding="utf-8")
    return read_best, (path,)


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["parse", "track", "--set", "config file", "best"]),
    tag=st.sampled_from(["!!int", "!!float"]),
    value=st.sampled_from(["", "_", "__", '""', "''", "#", '"_"']),
)
@example(reader="parse", tag="!!int", value="")  # parse("!!int", ...) -> IndexError
@example(reader="parse", tag="!!float", value="")
@example(reader="track", tag="!!float", value="")  # 'lane_width: !!float' in map1
@example(reader="--set", tag="!!int", value="")  # '--set ga.population=!!int'
@example(reader="config file", tag="!!int", value="")
@example(reader="best", tag="!!int", value="")
def test_fixed_bug_empty_tagged_number(scratch, best_doc, reader, tag, value):
    read, args = _empty_number_reader(reader, f"{tag} {value}".strip(), scratch, best_doc)
    only_project_errors(read, *args)


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["--set", "config path", "track path", "best path"]),
    mark=st.sampled_from(["\x85", "\u2028", "\u2029"]),
)
@example(reader="--set", mark="\x85")  # load_config(None, ["ga.population=\x85"])
@example(reader="config path", mark="\x85")  # load_config("a\x85b.yaml"), no such file
@example(reader="track path", mark="\u2028")
@example(reader="best path", mark="\u2029")
def test_fixed_bug_unescaped_line_separator_in_source(scratch, reader, mark):
    missing = scratch / f"a{mark}b.yaml"
    if reader == "--set":
        only_project_errors(load_config, None, [f"ga.population={mark}"])
    elif reader == "config path":
        only_project_errors(load_config, missing)
    elif reader == "track path":
        only_project_errors(track_file.load, missing)
    else:
        only_project_errors(read_best, missing)


@fuzz(10, report_multiple_bugs=False)
@given(name=KEY_WITH_BREAK)
@example(name="run\nx")
def test_fixed_bug_controller_error_prints_path_raw(scratch, name):
    folder = Path(tempfile.mkdtemp(dir=scratch)) / name
    folder.mkdir(parents=True)
    only_project_errors(load_controller, folder)


@fuzz(10, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["config", "best", "history", "checkpoint", "controller"]),
    name=st.sampled_from(["a\x00", "\x00", "\ud800", "a\udfffb"]),
)
@example(reader="config", name="a\x00")  # load_config("a\x00") -> ValueError: embedded null byte
@example(reader="best", name="a\x00")
@example(reader="history", name="a\x00")
@example(reader="checkpoint", name="a\x00")
@example(reader="controller", name="\ud800")
def test_fixed_bug_unencodable_path(scratch, run_copy, reader, name):
    call, _ = _path_reader(reader, Path(name), run_copy)
    only_project_errors(*call)


def _long_name_reader(reader: str, name: str, scratch: Path, best_doc: dict, run_copy: Path):
    if reader == "track":
        return track_file.load, (name,)
    if reader == "controller":
        return load_controller, (name,)
    if reader == "as track":
        return load_controller, (run_copy / "best.yaml", name)
    folder = Path(tempfile.mkdtemp(dir=scratch))
    doc = copy.deepcopy(best_doc)
    doc["track"] = {"name": name, "source": None} if reader == "best name" else {
        "name": "map1", "source": name}  # fmt: skip
    (folder / "best.yaml").write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return load_controller, (folder / "best.yaml",)


@fuzz(10, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["track", "controller", "as track", "best name", "best source"]),
    length=st.integers(256, 2000),
)
@example(reader="track", length=300)  # track_file.load("a" * 300) -> OSError
@example(reader="controller", length=300)  # load_controller("a" * 300)
@example(reader="as track", length=300)
@example(reader="best name", length=300)  # best.yaml track: {name: aaa..., source: null}
@example(reader="best source", length=300)  # best.yaml track: {name: map1, source: aaa...}
def test_fixed_bug_over_long_name(scratch, best_doc, run_copy, reader, length):
    read, args = _long_name_reader(reader, "a" * length, scratch, best_doc, run_copy)
    only_project_errors(read, *args)


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["parse", "track", "--set", "best"]),
    key=st.sampled_from(["!!int x", "!!int 0.5", "!!float x", "!!bool x", "!!int 09"]),
)
@example(reader="parse", key="!!int x")  # parse("!!int x: 1") -> ValueError
@example(reader="parse", key="!!bool x")  # parse("!!bool x: 1") -> KeyError
@example(reader="track", key="!!float x")
@example(reader="--set", key="!!int x")  # --set "ga.population={!!int x: 1}"
@example(reader="best", key="!!int x")
def test_fixed_bug_tagged_key(scratch, best_doc, reader, key):
    if reader == "parse":
        read, args = parse, (f"{key}: 1\n", "f.yaml")
    elif reader == "track":
        read, args = track_file.loads, (MAP1 + f"{key}: 1\n", "t.yaml")
    elif reader == "--set":
        read, args = load_config, (None, [f"ga.population={{{key}: 1}}"])
    else:
        path = scratch / "bug_i_best.yaml"
        path.write_text(yaml.safe_dump(best_doc, sort_keys=False) + f"{key}: 1\n", "utf-8")
        read, args = read_best, (path,)
    only_project_errors(read, *args)


@fuzz(20, report_multiple_bugs=False)
@given(
    reader=st.sampled_from(["parse", "track", "--set", "config file", "best"]),
    parts=st.integers(174, 400),
    tagged=st.booleans(),
)
@example(reader="parse", parts=174, tagged=False)  # parse("1" + ":0" * 174 + ".0")
@example(reader="parse", parts=174, tagged=True)  # parse("!!float 1" + ":0" * 174)
@example(reader="track", parts=174, tagged=False)  # lane_width: 1:0:...:0.0
@example(reader="--set", parts=174, tagged=False)  # --set vehicle.length=1:0:...:0.0
@example(reader="config file", parts=174, tagged=False)
@example(reader="best", parts=174, tagged=False)
def test_fixed_bug_base60_float_overflow(scratch, best_doc, reader, parts, tagged):
    number = "!!float 1" + ":0" * parts if tagged else "1" + ":0" * parts + ".0"
    if reader == "parse":
        read, args = parse, (number, "f.yaml")
    elif reader == "track":
        read, args = track_file.loads, (MAP1.replace("lane_width: 80", f"lane_width: {number}"),)
    elif reader == "--set":
        read, args = load_config, (None, [f"vehicle.length={number}"])
    elif reader == "config file":
        path = scratch / "bug_l.yaml"
        path.write_text(f"vehicle:\n  length: {number}\n", encoding="utf-8")
        read, args = load_config, (path,)
    else:
        path = scratch / "bug_l_best.yaml"
        text = yaml.safe_dump(best_doc, sort_keys=False)
        path.write_text(text.replace("fitness: 2400.0", f"fitness: {number}"), "utf-8")
        read, args = read_best, (path,)
    only_project_errors(read, *args)


def _checkpoint_with(
    run_copy: Path, scratch: Path, member: str, header: tuple[str, str, str], data=None
) -> Path:
    """A copy of the run's checkpoint.npz whose `member` has the .npy header (descr,
    fortran_order, shape), and the bytes `data` when given; a valid zip archive."""
    members = _members((run_copy / "checkpoint.npz").read_bytes())
    content = members[member]
    rest = content[content.index(b"\n") + 1 :] if data is None else data
    members[member] = _npy_header(*header) + rest
    folder = Path(tempfile.mkdtemp(dir=scratch))
    (folder / "checkpoint.npz").write_bytes(_archive(members, zipfile.ZIP_STORED))
    return folder


@fuzz(10, report_multiple_bugs=False)
@given(
    member=st.sampled_from(["generation.npy", "population.npy", "leader_genes.npy"]),
    header=st.sampled_from(
        [("()", "False", "()"), ("'<f8'", "False", "(18446744073709551616, 0)")]
    ),
)
@example(member="generation.npy", header=("()", "False", "()"))  # IndexError
@example(member="leader_genes.npy", header=("'<f8'", "False", "(18446744073709551616, 0)"))
def test_fixed_bug_checkpoint_npy_header(run_copy, scratch, member, header):
    folder = _checkpoint_with(run_copy, scratch, member, header)
    only_project_errors(read_checkpoint, folder)


@fuzz(10, report_multiple_bugs=False)
@given(
    member=st.sampled_from(["seed_entropy.npy", "config_text.npy", "track_sha256.npy"]),
    code=st.integers(0x110000, 2**32 - 1),
)
@example(member="seed_entropy.npy", code=0x110000)  # data b"\x00\x00\x11\x00"
def test_fixed_bug_checkpoint_text_beyond_unicode(run_copy, scratch, member, code):
    data = code.to_bytes(4, "little")
    folder = _checkpoint_with(run_copy, scratch, member, ("'<U1'", "False", "()"), data)
    only_project_errors(read_checkpoint, folder)
