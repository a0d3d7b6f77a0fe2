"""The JSON files a report reads, checked: results.json (`symnav report --tables`) and a
suite folder's reproduce.json. Each is bounded in size and nesting before it is parsed, and
every field the report uses has the type it needs, or ReportError names the file and field in
one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from symnav.tracks.infra.located_yaml import FieldPath, SourceError, format_path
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

    def items(self, path: FieldPath, value: Any) -> list[dict]:
        """A list of mappings (JSON objects), each checked at its index."""
        items = self.sequence(path, value, "mappings")
        return [self.mapping((*path, i), item, closed=False) for i, item in enumerate(items)]

    def text(self, path: FieldPath, value: Any) -> str:
        """A string, empty or not."""
        return self.string(path, value, empty=True)


def read_results(folder: Path) -> dict:
    """DIR/results.json (or the file given), as `report.write` writes it: every field the
    tables use checked (ReportError naming the file and field otherwise)."""
    path = folder / "results.json" if folder.is_dir() else folder
    model = read_json(path, "a report's results.json")
    f = ReportReader(path)
    if not isinstance(model, dict) or "experiments" not in model or "results" not in model:
        raise ReportError(f"{path} is not a report's results.json (no experiments and results)")
    for i, experiment in enumerate(f.items(("experiments",), model["experiments"])):
        where = ("experiments", i)
        f.mapping(where, experiment, ("id",), closed=False)
        f.text((*where, "id"), experiment["id"])
        for k, claim in enumerate(f.items((*where, "claims"), experiment.get("claims", []))):
            if "verdict" in claim:
                f.text((*where, "claims", k, "verdict"), claim["verdict"])
            for j, by in enumerate(f.items((*where, "claims", k, "readings"),
                                           claim.get("readings", []))):  # fmt: skip
                f.text((*where, "claims", k, "readings", j, "verdict"), by.get("verdict", ""))
        f.items((*where, "figures"), experiment.get("figures", []))
        if experiment.get("curve") is not None:
            curve = f.mapping((*where, "curve"), experiment["curve"], closed=False)
            for k, line in enumerate(f.items((*where, "curve", "lines"), curve.get("lines", []))):
                f.items((*where, "curve", "lines", k, "points"), line.get("points", []))
    for i, row in enumerate(f.items(("results",), model["results"])):
        if "verdict" in row:
            f.text(("results", i, "verdict"), row["verdict"])
    for key in ("evaluations", "failures", "readings"):
        f.items((key,), model.get(key, []))
    for key in ("noise_check", "findings", "machine"):
        if key in model:
            f.mapping((key,), model[key], closed=False)
    if "noise_check" in model:
        f.items(("noise_check", "runs"), model["noise_check"].get("runs", []))
    return model


def read_timings(path: Path) -> dict:
    """A suite folder's reproduce.json: its `runs` ({"folder", "seconds"} each), `readings`
    (a string) and the rest as written, checked; ReportError naming the file otherwise."""
    timings = read_json(path, "a suite's reproduce.json")
    f = ReportReader(path)
    f.mapping((), timings, closed=False)
    for i, run in enumerate(f.items(("runs",), timings.get("runs", []))):
        f.text(("runs", i, "folder"), run.get("folder"))
        f.number(("runs", i, "seconds"), run.get("seconds"))
    if timings.get("readings") is not None:
        f.text(("readings",), timings["readings"])
    return timings
