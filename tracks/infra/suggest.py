"""The closest of the valid choices to a misspelt one: `; did you mean X?`, for one-line errors."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(given: object, choices: Iterable[str]) -> str:
    """`; did you mean X?` for the choice closest to `given` (difflib's ratio >= 0.6), or ""
    when none is close or `given` is not text."""
    if not isinstance(given, str):
        return ""
    close = difflib.get_close_matches(given, list(choices), n=1)
    return f"; did you mean {close[0]}?" if close else ""
