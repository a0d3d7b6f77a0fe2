"""What a run says while it trains: one line a generation, and the lines around it (quiet or
not; the stop messages always)."""

from __future__ import annotations

import sys
from dataclasses import dataclass

from symnav.app.runs.history import (
    HistoryRow,
)


@dataclass
class Reporter:
    """One line a generation on stderr (rich), or nothing when quiet."""

    quiet: bool

    def __post_init__(self):
        if not self.quiet:
            from rich.console import Console

            self.console = Console(stderr=True, highlight=False, soft_wrap=True)

    def line(self, text: str) -> None:
        if not self.quiet:
            self.console.print(text)

    def generation(self, row: HistoryRow, of: int) -> None:
        ok = "[bold green]yes[/]" if row.success else "no "
        self.line(
            f"gen {row.generation:>4}/{of}  best {_fitness(row.best_fitness):>10}  "
            f"mean {_fitness(row.mean_fitness):>9}  progress {100 * row.best_progress:5.1f} %  "
            f"success {ok}  {row.seconds:6.2f} s"
        )


def _fitness(value: float) -> str:
    """A fitness to read: px^2/tick on one track (hundreds to thousands), a fraction of the
    best possible on a set (0 to about 1)."""
    return f"{value:.1f}" if abs(value) >= 100 else f"{value:.3f}"


def say_always(reporter: Reporter, text: str) -> None:
    """A line even a quiet run prints (on stderr): how a stopped run is kept."""
    if not reporter.quiet:
        reporter.line(text)
        return
    try:
        print(text, file=sys.stderr)
    except (OSError, ValueError):  # stderr gone (a closed terminal): nothing to tell
        pass
