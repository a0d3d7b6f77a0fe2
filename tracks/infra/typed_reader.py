"""One typed reader for every file symnav reads: numbers, whole numbers, strings, booleans,
choices, sequences and mappings, each check raising a located error with one wording.

A reader is built on a `fail(path, message)` that makes the error (a `SourceError` subclass
located at the value, for a parsed YAML or JSON document; a row and column, for a CSV line;
a flag, for a command-line value). Every method takes `(path, value, ...)` in that order and
returns the value in its type, or raises `fail(path, message)`. The wordings, each once:

- `expected a number (got X)`, `expected a finite number (got X)`, `expected a whole number
  (got X)`, `expected a string (got X)`, `expected a non-empty string (got X)`, `expected true
  or false (got X)`, `expected 0 or 1 (got X)`, `expected a list of WHAT (got X)`, `expected a
  mapping (got X)`;
- `must be one of A, B (got X)`, `must be >= N (got X)`, `must be > N (got X)`, `must be <= N
  (got X)`, `must be at most N characters (got M)`, `at most N entries (got M)`;
- `unknown key (allowed: A, B)` (at the key), `missing (required: A, B)`.

Text cells (CSV) are read by the `*_cell` methods: the text becomes a value, then the same
checks apply.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from typing import Any

from symnav.tracks.infra.located_yaml import FieldPath, LocatedDocument, SourceError, shown
from symnav.tracks.infra.suggest import did_you_mean

Fail = Callable[[FieldPath, str], Exception]
MAX_TEXT = 4096  # [characters] the default bound of a string value (a path, a name)
_WHOLE_TEXT = re.compile(r"-?[0-9]+")  # a whole number as a cell holds it


class TypedReader:
    """Typed, located checks of the values of one document (or one row, or one flag)."""

    def __init__(self, fail: Fail, key_fail: Fail | None = None):
        self._fail = fail
        self._key_fail = key_fail or fail

    @classmethod
    def of(cls, doc: LocatedDocument, error: type[SourceError] = SourceError) -> TypedReader:
        """A reader of the parsed document `doc` whose errors are `error`s located in it."""
        return cls(
            lambda path, message: doc.error(path, message, error),
            lambda path, message: doc.key_error(path, message, error),
        )

    def fail(self, path: FieldPath, message: str) -> Exception:
        """The error `message` located at `path` (to raise)."""
        return self._fail(path, message)

    def key_fail(self, path: FieldPath, message: str) -> Exception:
        """The error `message` located at the key of the mapping entry `path` (to raise)."""
        return self._key_fail(path, message)

    # -- scalars --------------------------------------------------------------------------

    def number(
        self,
        path: FieldPath,
        value: Any,
        *,
        minimum: float | None = None,
        above: float | None = None,
        maximum: float | None = None,
        unit: str = "",
    ) -> float:
        """A finite int or float (never a bool), as a float, within the bounds given
        (`above`: strictly greater); `unit` (' px') follows a bound in its message."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number (got {shown(value)})")
        try:
            number = float(value)
        except OverflowError:  # an int beyond any float
            raise self.fail(path, f"expected a finite number (got {shown(value)})") from None
        if not math.isfinite(number):
            raise self.fail(path, f"expected a finite number (got {shown(value)})")
        self._bounds(path, number, value, minimum, above, maximum, unit)
        return number

    def whole(
        self,
        path: FieldPath,
        value: Any,
        *,
        minimum: int | None = None,
        maximum: int | None = None,
        unit: str = "",
    ) -> int:
        """A whole number (an int, or a float such as 3.0; never a bool) within the bounds."""
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(path, f"expected a whole number (got {shown(value)})")
        self._bounds(path, value, value, minimum, None, maximum, unit)
        return value

    def _bounds(self, path, number, given, minimum, above, maximum, unit) -> None:
        if minimum is not None and number < minimum:
            raise self.fail(path, f"must be >= {_bound(minimum)}{unit} (got {shown(given)})")
        if above is not None and number <= above:
            raise self.fail(path, f"must be > {_bound(above)}{unit} (got {shown(given)})")
        if maximum is not None and number > maximum:
            raise self.fail(path, f"must be <= {_bound(maximum)}{unit} (got {shown(given)})")

    def string(
        self, path: FieldPath, value: Any, *, empty: bool = False, max_length: int = MAX_TEXT
    ) -> str:
        """A string of at most `max_length` characters; non-blank unless `empty`."""
        if not isinstance(value, str) or (not empty and not value.strip()):
            kind = "a string" if empty else "a non-empty string"
            raise self.fail(path, f"expected {kind} (got {shown(value)})")
        if len(value) > max_length:
            raise self.fail(path, f"must be at most {max_length} characters (got {len(value)})")
        return value

    def boolean(self, path: FieldPath, value: Any) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false (got {shown(value)})")
        return value

    def choice(self, path: FieldPath, value: Any, choices: Sequence[str]) -> str:
        """One of `choices`; the error names them and the closest one."""
        if not isinstance(value, str) or value not in choices:
            hint = did_you_mean(value, choices) if isinstance(value, str) else ""
            listed = ", ".join(choices)
            raise self.fail(path, f"must be one of {listed} (got {shown(value)}){hint}")
        return value

    # -- containers -----------------------------------------------------------------------

    def sequence(
        self,
        path: FieldPath,
        value: Any,
        of: str = "values",
        *,
        length: int | None = None,
        non_empty: bool = False,
        max_items: int | None = None,
    ) -> list:
        """A list (of `of`, for the message): of exactly `length` items, when given."""
        if not isinstance(value, list | tuple):
            raise self.fail(path, f"expected a list of {of} (got {shown(value)})")
        if length is not None and len(value) != length:
            raise self.fail(path, f"expected a list of {length} {of} (got {shown(value)})")
        if non_empty and not value:
            raise self.fail(path, f"expected a non-empty list of {of} (got [])")
        if max_items is not None and len(value) > max_items:
            raise self.fail(path, f"at most {max_items} entries (got {len(value)})")
        return list(value)

    def strings(
        self, path: FieldPath, value: Any, *, max_items: int | None = None
    ) -> tuple[str, ...]:
        """A list of non-empty strings, each checked at its index."""
        items = self.sequence(path, value, "strings", max_items=max_items)
        return tuple(self.string((*path, i), item) for i, item in enumerate(items))

    def mapping(
        self,
        path: FieldPath,
        value: Any,
        required: Sequence[str] = (),
        optional: Sequence[str] = (),
        *,
        closed: bool = True,
    ) -> dict:
        """A mapping with every key of `required`; unless not `closed`, no key outside
        `required` and `optional` (that error is located at the key)."""
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a mapping (got {shown(value)})")
        allowed = (*required, *optional)
        if closed:
            for key in value:
                if key not in allowed:
                    hint = did_you_mean(key, allowed) if isinstance(key, str) else ""
                    message = f"unknown key (allowed: {', '.join(allowed)}){hint}"
                    raise self.key_fail((*path, key), message)
        for key in required:
            if key not in value:
                raise self.fail((*path, key), f"missing (required: {', '.join(required)})")
        return value

    # -- text cells -----------------------------------------------------------------------

    def number_cell(
        self,
        path: FieldPath,
        text: str,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        unit: str = "",
    ) -> float:
        """A cell's text as a finite number (bounds as `number`)."""
        try:
            value = float(text)
        except ValueError:
            raise self.fail(path, f"expected a number (got {shown(text)})") from None
        if not math.isfinite(value):
            raise self.fail(path, f"expected a finite number (got {shown(text)})")
        self._bounds(path, value, text, minimum, None, maximum, unit)
        return value

    def whole_cell(
        self,
        path: FieldPath,
        text: str,
        *,
        minimum: int | None = None,
        maximum: int | None = None,
        unit: str = "",
        max_digits: int = 18,
    ) -> int:
        """A cell's text as a whole number of at most `max_digits` digits (bounds as `whole`)."""
        if len(text.removeprefix("-")) > max_digits or not _WHOLE_TEXT.fullmatch(text):
            raise self.fail(path, f"expected a whole number (got {shown(text)})")
        value = int(text)
        self._bounds(path, value, text, minimum, None, maximum, unit)
        return value

    def flag_cell(self, path: FieldPath, text: str) -> bool:
        """A cell's `0` or `1` as a bool."""
        if text not in ("0", "1"):
            raise self.fail(path, f"expected 0 or 1 (got {shown(text)})")
        return text == "1"


def _bound(value: float) -> str:
    """3 -> '3', 0.5 -> '0.5', 1e-06 -> '1e-06'."""
    return f"{value:g}" if isinstance(value, float) else str(value)
