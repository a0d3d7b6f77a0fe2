"""What every command shares: exit statuses, UserError, bounds, the argument types, the
parser and its help format.

The types are argparse's: each turns one command-line word into a value, or raises
argparse.ArgumentTypeError with the rule it broke. Nothing here imports numpy, so that
`symnav --help` stays fast."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path

from symnav.tracks.infra.located_yaml import SourceError, shown

EXIT_USAGE = 2  # bad input
EXIT_FAILURE = 1  # the machine failed
EXIT_BUG = 70  # EX_SOFTWARE: an internal error


class UserError(Exception):
    """A problem the user can fix (missing file, bad argument); printed without a traceback."""


MAX_SIDE_PX = 8192  # [px] bound of an image, video or window side
MAX_PIXELS = 3840 * 2160  # [px] bound of its area (4K UHD): one RGBX frame is then ~33 MB
MAX_FPS = 240  # [frames/s]
MAX_COUNT = 1_000_000  # bound of cars, repeats and the like that have no bound of their own


CONFIG_HELP = "YAML config file, or a shipped config: all-terrain (default: the built-in defaults)"


def error_line(exc: Exception) -> str:
    """The one line a bad input shows: a located error as it reads (`FILE:LINE:COLUMN: ...`),
    anything else after `symnav: `."""
    located = isinstance(exc, SourceError) and exc.located
    return str(exc) if located else f"symnav: {exc}"


def size_wxh(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or int(width) < 2 or int(height) < 2:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in pixels, e.g. 800x600 (got {shown(text)})"
        )
    w, h = int(width), int(height)
    if w > MAX_SIDE_PX or h > MAX_SIDE_PX or w * h > MAX_PIXELS:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_SIDE_PX} px a side and {MAX_PIXELS} pixels, e.g. 3840x2160 "
            f"(got {shown(text)})"
        )
    return w, h


def int_between(minimum: int, maximum: int) -> Callable[[str], int]:
    """An argparse type: a whole number in [minimum, maximum]."""

    def parse(text: str) -> int:
        try:
            value = int(text) if len(text) <= 40 else None
        except ValueError:
            value = None
        if value is None:
            raise argparse.ArgumentTypeError(f"expected a whole number (got {shown(text)})")
        if not minimum <= value <= maximum:
            raise argparse.ArgumentTypeError(
                f"must be between {minimum} and {maximum} (got {value})"
            )
        return value

    parse.bounds = (minimum, maximum)  # (what tests/app/test_cli_choices.py holds to the domain)
    return parse


def finite(text: str) -> float:
    """An argparse type: a finite real number."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number (got {shown(text)})")
    return value


def width_range(text: str) -> tuple[float, float]:
    """An argparse type: LOW,HIGH [px], finite, 0 < LOW <= HIGH."""
    low, sep, high = text.partition(",")
    try:
        pair = (float(low), float(high)) if sep else None
    except ValueError:
        pair = None
    if pair is None or not all(math.isfinite(v) for v in pair) or not 0 < pair[0] <= pair[1]:
        raise argparse.ArgumentTypeError(
            f"expected LOW,HIGH in px, e.g. 70,120 (got {shown(text)})"
        )
    return pair


positive_int = int_between(1, MAX_COUNT)
non_negative_int = int_between(0, MAX_COUNT)


def seed_arg(text: str) -> int:
    """An argparse type: a seed, 0 to agents.seeding.MAX_SEED (imported only when one is
    given, so that `symnav --help` loads no numpy)."""
    from symnav.agents.seeding import MAX_SEED

    return int_between(0, MAX_SEED)(text)


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds (got {text!r})") from None
    if not 0 <= value <= 60:
        raise argparse.ArgumentTypeError(f"must be between 0 and 60 s (got {value})")
    return value


def seed_list(text: str) -> list[int]:
    from symnav.app.training.compare import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def path_arg(text: str) -> Path:
    """A file or folder; never empty (`Path("")` would be the working folder)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a path (got '')")
    return Path(text)


def name_arg(text: str) -> str:
    """A built-in's or a shipped file's name, or a path; never empty."""
    if not text:
        raise argparse.ArgumentTypeError("expected a name or a path (got '')")
    return text


def check_suffix(output: Path, suffixes: tuple[str, ...], what: str) -> None:
    """Refuse an output whose name does not end as its kind's does (so that a run's
    history.csv or checkpoint.npz is never replaced by a video or a picture)."""
    if output.suffix.lower() not in suffixes:
        raise UserError(f"{what} file name must end in {' or '.join(suffixes)} (got {output})")


def not_an_input(output: Path, *inputs: object) -> None:
    """Refuse an output that is one of the command's own input files."""
    for item in inputs:
        if item is None or not output.exists() or not Path(str(item)).is_file():
            continue
        if os.path.samefile(output, str(item)):
            raise UserError(f"{output} is the input {item}; write the output elsewhere")


class Parser(argparse.ArgumentParser):
    """argparse, whose usage errors are one line (the usage is one --help away)."""

    def error(self, message: str):
        from symnav.tracks.infra.located_yaml import one_line

        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


class HelpFormatter(argparse.HelpFormatter):
    """Every option's help ends with its default, when it has one worth showing."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        shown = default not in (None, False, [], argparse.SUPPRESS) and "default" not in text
        if shown and action.option_strings and not isinstance(action, argparse._VersionAction):
            if isinstance(default, tuple) and len(default) == 2:  # a WxH size
                default = f"{default[0]}x{default[1]}"
            text += f" (default: {default})"
        return text


def add_command(sub, name: str, handler: Callable[[argparse.Namespace], int], help_: str):
    parser = sub.add_parser(name, help=help_, description=help_, formatter_class=HelpFormatter)
    parser.set_defaults(handler=handler)
    return parser


def add_replay_set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a sensor or episode setting of the replay, e.g. episode.max_ticks=6000 "
        "or sensor.model=lidar (sensor.model, fov_deg, max_range, noise_std, backend; "
        "episode.max_ticks, stall_ticks, progress; track.progress_cell)",
    )
