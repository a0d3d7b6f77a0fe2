"""The JSON files a report reads, checked: results.json (`symnav report --tables`) and a
suite folder's reproduce.json. Each is bounded in size and nesting before it is parsed, and
every field the report uses has the type it needs, or ReportError names the file and field in
one line."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from symnav.tracks.infra.located_yaml import FieldPath, SourceError, format_path, shown
from symnav.tracks.infra.source_file import read_text
from symnav.tracks.infra.typed_reader import TypedReader

MAX_RESULTS_BYTES = 50 * 2**20
MAX_DEPTH = 64  # [levels] of nested arrays and objects, as YAML files are bounded


class ReportError(ValueError):
    """A folder or file that holds no usable report input; one line."""


def _depth(text: str) -> int:
    """The deepest nesting of `[` and `{` in JSON `text` (outside strings), in one pass."""
    depth = deepest = 0
    inside = escaped = False
    for ch in text:
        if inside:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                inside = False
        elif ch == '"':
            inside = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def read_json(path: Path, what: str) -> Any:
    """The JSON document at `path`, bounded; ReportError `PATH: not WHAT (...)` otherwise."""
    try:
        text = read_text(path, MAX_RESULTS_BYTES, SourceError)
    except SourceError as exc:
        raise ReportError(str(exc)) from None
    if _depth(text) > MAX_DEPTH:
        raise ReportError(f"{path}: not {what} (nested deeper than {MAX_DEPTH} levels)")
    try:
        return json.loads(text)
    except ValueError as exc:  # a JSONDecodeError is a ValueError
        raise ReportError(f"{path}: not {what} ({exc})") from None


class ReportReader(TypedReader):
    """The typed checks of one JSON document, each failure a ReportError `PATH: field:
    message` (`PATH: message` for the document itself)."""

    def __init__(self, path: Path):
        def fail(field: FieldPath, message: str) -> ReportError:
            where = f"{path}: {format_path(field)}" if field else str(path)
            return ReportError(f"{where}: {message}")

        super().__init__(fail)

    def text(self, path: FieldPath, value: Any) -> str:
        """A string, empty or not."""
        return self.string(path, value, empty=True)

    def shaped(self, path: FieldPath, value: Any, shape: Any) -> None:
        """`value` checked against `shape`: a kind ("text", "number", "whole", "bool",
        "scalars": a mapping of texts, numbers, booleans or nulls),
        Maybe(shape) (or null), [shape] (a list of such) or Fields (a mapping whose fields,
        where present, have their shapes; others are kept, for a newer report's)."""
        if isinstance(shape, Maybe):
            if value is None:
                return
            shape = shape.shape
        if isinstance(shape, list):
            items = self.sequence(path, value, _plural(shape[0]))
            for i, item in enumerate(items):
                self.shaped((*path, i), item, shape[0])
        elif isinstance(shape, Fields):
            body = self.mapping(path, value, shape.required, closed=False)
            for key, field_shape in shape.fields.items():
                if key in body:
                    self.shaped((*path, key), body[key], field_shape)
        elif shape == "scalars":
            for key, item in self.mapping(path, value, closed=False).items():
                if isinstance(item, (list, dict)):
                    message = f"expected a text, number or boolean (got {shown(item)})"
                    raise self.fail((*path, key), message)
        else:
            {"text": self.text, "number": self.number, "whole": self.whole,
             "bool": self.boolean}[shape](path, value)  # fmt: skip


@dataclass(frozen=True)
class Maybe:
    """A field that may be null."""

    shape: Any


@dataclass(frozen=True)
class Fields:
    """A mapping's fields and their shapes; `required` must be there."""

    fields: dict[str, Any]
    required: tuple[str, ...] = ()


def _plural(shape: Any) -> str:
    """What a list of `shape` holds, for a message."""
    shape = shape.shape if isinstance(shape, Maybe) else shape
    if isinstance(shape, Fields) or shape == "scalars":
        return "mappings"
    if isinstance(shape, list):
        return "lists"
    return {"text": "strings", "number": "numbers", "whole": "whole numbers"}.get(shape, "booleans")


def _texts(*names: str) -> dict[str, str]:
    return dict.fromkeys(names, "text")


_CLAIM = Fields(
    _texts("section", "quote", "paper", "measured", "verdict", "rule")
    | {"readings": [Fields(_texts("reading", "verdict", "measured"))]}
)
_POINT = Fields({"setting": "text", **dict.fromkeys(("x", "mean", "low", "high"), "number"),
                 "rates": ["number"]})  # fmt: skip
_CURVE = Fields(
    {"label": "text", "lines": [Fields(_texts("kind", "track") | {"points": [_POINT]})]}
)
_EXPERIMENT = Fields(
    _texts("id", "title", "section")
    | {
        "readings": ["text"],
        "seconds": "number",
        "share": "number",
        "claims": [_CLAIM],
        "figures": [Fields(_texts("path", "caption"))],
        "curve": Maybe(_CURVE),
        "video": Maybe("text"),
    },
    required=("id",),
)
_RESULT = Fields(
    _texts("experiment", "reading", "setting", "kind", "verdict")
    | {
        "seeds": ["whole"],
        "generations_to_success": [Maybe("whole")],
        "limit": "whole",
        "car_tick_budget": "whole",  # [car-ticks] only in rows a budget stopped
        "median": Maybe("number"),
        "iqr": [Maybe("number")],
        "ci95": [Maybe("number")],
        "runs": ["text"],
        "provenance": [Fields(_texts("symnav", "track_sha256", "created"))],
    }
)
RESULTS_SHAPE = Fields(
    _texts("suite", "title", "created", "command")
    | {
        "wall_seconds": "number",
        "machine": "scalars",
        "readings": [Fields(_texts("id", "title", "quote") | {"literal": "bool"})],
        "findings": Fields(
            {"claims": "whole"}
            | dict.fromkeys(
                ("literal_holds", "literal_fails", "holds_under_none", "holds_under_some"),
                ["text"],
            )
        ),
        "experiments": [_EXPERIMENT],
        "results": [_RESULT],
        "evaluations": [
            Fields(
                _texts("experiment", "reading", "run", "track")
                | {
                    "tracks": "whole",
                    "success": "bool",
                    "success_rate": "number",
                    "progress_fraction": "number",
                }  # fmt: skip
            )
        ],
        "noise_check": Fields(
            {
                "draws": "whole",
                "needed": "number",
                "passed": "whole",
                "total": "whole",
                "runs": [
                    Fields(
                        _texts("experiment", "kind", "reading", "run", "setting")
                        | {"holds": "bool", "rate": "number"}
                    )
                ],
            }  # fmt: skip
        ),
        "failures": [Fields(_texts("run", "message"))],
    },
    required=("experiments", "results"),
)
"""results.json as report.write writes it (an older one may lack fields; none has another type)."""

TIMINGS_SHAPE = Fields(
    _texts("suite", "command", "backend")
    | {
        "readings": Maybe("text"),
        "wall_seconds": "number",
        "jobs": "whole",
        "machine": "scalars",
        "runs": [
            Fields(
                {"folder": "text", "status": "whole", "seconds": "number", "message": "text"},
                required=("folder", "seconds"),
            )
        ],  # fmt: skip
    }
)
"""A suite folder's reproduce.json as symnav reproduce writes it."""


def read_results(folder: Path) -> dict:
    """DIR/results.json (or the file given), as `report.write` writes it: every field of
    RESULTS_SHAPE checked (ReportError naming the file and field otherwise)."""
    path = folder / "results.json" if folder.is_dir() else folder
    model = read_json(path, "a report's results.json")
    if not isinstance(model, dict) or "experiments" not in model or "results" not in model:
        raise ReportError(f"{path} is not a report's results.json (no experiments and results)")
    ReportReader(path).shaped((), model, RESULTS_SHAPE)
    return model


def read_timings(path: Path) -> dict:
    """A suite folder's reproduce.json: every field of TIMINGS_SHAPE checked; ReportError
    naming the file otherwise."""
    timings = read_json(path, "a suite's reproduce.json")
    ReportReader(path).shaped((), timings, TIMINGS_SHAPE)
    return timings
