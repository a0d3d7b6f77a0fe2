"""The JSON files a report reads, checked: results.json (`symnav report --tables`) and a
suite folder's reproduce.json. Each is bounded in size and nesting before it is parsed, and
every field the report uses has the type it needs, or ReportError names the file and field in
one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from symnav.tracks.infra.located_yaml import SourceError, shown
from symnav.tracks.infra.source_file import read_text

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


class _Fields:
    """Type checks of one document, each failure naming the file and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, message: str) -> ReportError:
        return ReportError(f"{self.path}: {field}: {message}")

    def mapping(self, field: str, value: Any) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field, f"expected an object (got {shown(value)})")
        return value

    def items(self, field: str, value: Any) -> list[dict]:
        """A list of objects."""
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list (got {shown(value)})")
        return [self.mapping(f"{field}[{i}]", v) for i, v in enumerate(value)]

    def text(self, field: str, value: Any) -> str:
        if not isinstance(value, str):
            raise self.fail(field, f"expected a string (got {shown(value)})")
        return value


def read_results(folder: Path) -> dict:
    """DIR/results.json (or the file given), as `report.write` writes it: every field the
    tables use checked (ReportError naming the file and field otherwise)."""
    path = folder / "results.json" if folder.is_dir() else folder
    model = read_json(path, "a report's results.json")
    f = _Fields(path)
    if not isinstance(model, dict) or "experiments" not in model or "results" not in model:
        raise ReportError(f"{path} is not a report's results.json (no experiments and results)")
    for i, experiment in enumerate(f.items("experiments", model["experiments"])):
        where = f"experiments[{i}]"
        if "id" not in experiment:
            raise f.fail(where, "missing id")
        f.text(f"{where}.id", experiment["id"])
        for k, claim in enumerate(f.items(f"{where}.claims", experiment.get("claims", []))):
            if "verdict" in claim:
                f.text(f"{where}.claims[{k}].verdict", claim["verdict"])
            for j, by in enumerate(f.items(f"{where}.claims[{k}].readings",
                                           claim.get("readings", []))):  # fmt: skip
                f.text(f"{where}.claims[{k}].readings[{j}].verdict", by.get("verdict", ""))
        f.items(f"{where}.figures", experiment.get("figures", []))
        if experiment.get("curve") is not None:
            curve = f.mapping(f"{where}.curve", experiment["curve"])
            for k, line in enumerate(f.items(f"{where}.curve.lines", curve.get("lines", []))):
                f.items(f"{where}.curve.lines[{k}].points", line.get("points", []))
    for i, row in enumerate(f.items("results", model["results"])):
        if "verdict" in row:
            f.text(f"results[{i}].verdict", row["verdict"])
    for key in ("evaluations", "failures", "readings"):
        f.items(key, model.get(key, []))
    for key in ("noise_check", "findings", "machine"):
        if key in model:
            f.mapping(key, model[key])
    if "noise_check" in model:
        f.items("noise_check.runs", model["noise_check"].get("runs", []))
    return model


def read_timings(path: Path) -> dict:
    """A suite folder's reproduce.json: its `runs` ({"folder", "seconds"} each), `readings`
    (a string) and the rest as written, checked; ReportError naming the file otherwise."""
    timings = read_json(path, "a suite's reproduce.json")
    f = _Fields(path)
    f.mapping("(the document)", timings)
    for i, run in enumerate(f.items("runs", timings.get("runs", []))):
        f.text(f"runs[{i}].folder", run.get("folder"))
        seconds = run.get("seconds")
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
            raise f.fail(f"runs[{i}].seconds", f"expected a number (got {shown(seconds)})")
    if timings.get("readings") is not None:
        f.text("readings", timings["readings"])
    return timings
