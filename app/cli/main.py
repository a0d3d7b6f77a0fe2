"""The `symnav` command line: argument parsing only; each command's work lives in its module.

Every user-facing error (a bad track, config or file) is printed as one line without a
traceback and exits with status 2. Heavy modules are imported inside the commands, so that
`symnav --help` and `symnav tracks list` start fast and never initialise pygame.
"""

from __future__ import annotations

import argparse
import errno
import io
import json
import math
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from symnav.app.media import h264
from symnav.app.media.display import DEFAULT_WINDOW
from symnav.tracks.infra import atomic_file
from symnav.tracks.infra.atomic_file import OutputPathError, WriteError
from symnav.tracks.infra.located_yaml import SourceError, shown
from symnav.tracks.infra.param_error import ParamError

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


def _size(text: str) -> tuple[int, int]:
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


def _int_between(minimum: int, maximum: int) -> Callable[[str], int]:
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

    return parse


def _finite(text: str) -> float:
    """An argparse type: a finite real number."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number (got {shown(text)})")
    return value


def _width_range(text: str) -> tuple[float, float]:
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


_positive_int = _int_between(1, MAX_COUNT)
_non_negative_int = _int_between(0, MAX_COUNT)


def _seed(text: str) -> int:
    """An argparse type: a seed, 0 to agents.seeding.MAX_SEED (imported only when one is
    given, so that `symnav --help` loads no numpy)."""
    from symnav.agents.seeding import MAX_SEED

    return _int_between(0, MAX_SEED)(text)


# ---------------------------------------------------------------- tracks


def cmd_tracks_list(args: argparse.Namespace) -> int:
    from symnav.tracks import builtin

    for name in builtin.names():
        print(name)
    return 0


def cmd_tracks_validate(args: argparse.Namespace) -> int:
    from symnav.tracks import track_file

    status = 0
    for item in args.tracks:
        try:
            track = track_file.load(item)
        except SourceError as exc:
            print(exc, file=sys.stderr)
            status = EXIT_USAGE
        else:
            segments = len(track.segments())
            print(
                f"{item}: ok ({track.name}, {segments} segments, {len(track.obstacles)} obstacles)"
            )
    return status


def cmd_tracks_generate(args: argparse.Namespace) -> int:
    from symnav.tracks import generate, track_file

    try:
        track = generate.generate(
            args.seed,
            cols=args.cols,
            rows=args.rows,
            min_segments=args.min_segments,
            lane_widths=args.lane_widths,
            branches=args.branches,
            steps=args.steps,
            obstacles_both_sides=args.obstacles_both_sides,
        )
    except ValueError as exc:
        raise UserError(f"cannot generate that track: {exc}") from None
    if args.output is not None:
        _suffix(args.output, (".yaml", ".yml"), "tracks generate: the track")
    if args.output is None:
        sys.stdout.write(track_file.dumps(track))
    else:
        track_file.save(track, args.output)  # checked as every output is (atomic_file)
        print(f"wrote {args.output} ({len(track.segments())} segments)", file=sys.stderr)
    return 0


def _suffix(output: Path, suffixes: tuple[str, ...], what: str) -> None:
    """Refuse an output whose name does not end as its kind's does (so that a run's
    history.csv or checkpoint.npz is never replaced by a video or a picture)."""
    if output.suffix.lower() not in suffixes:
        raise UserError(f"{what} file name must end in {' or '.join(suffixes)} (got {output})")


def _not_an_input(output: Path, *inputs: object) -> None:
    """Refuse an output that is one of the command's own input files."""
    for item in inputs:
        if item is None or not output.exists() or not Path(str(item)).is_file():
            continue
        if os.path.samefile(output, str(item)):
            raise UserError(f"{output} is the input {item}; write the output elsewhere")


def cmd_tracks_show(args: argparse.Namespace) -> int:
    from symnav.app.media import display
    from symnav.tracks import builtin, track_file

    _suffix(args.output, (".png",), "tracks show: the PNG")
    track = track_file.load(args.track)
    _not_an_input(args.output, builtin.resolve(args.track))
    atomic_file.check_target(args.output)  # before drawing: refused at once
    display.ensure_video_driver()
    from symnav.app.media import render

    render.save_track_png(track, args.output, size=args.size)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------- sense


def cmd_sense(args: argparse.Namespace) -> int:
    from symnav.app.replay import sense
    from symnav.physics.sensors import DEFAULT_BEARING

    bearing = args.bearing or DEFAULT_BEARING
    reading = sense.read_pose(
        args.track, args.x, args.y, args.heading, args.sensor, args.beams, args.seed,
        goal_bearing=args.goal_bearing, bearing=bearing,
    )  # fmt: skip
    if args.json:
        print(json.dumps(reading))
    else:
        print(
            f"sensor {reading['sensor']}, origin {reading['origin']}, max range "
            f"{reading['max_range']:g} px"
        )
        for angle, value in zip(reading["angles_deg"], reading["ranges"]):
            print(f"{angle:9.3f} deg  {value:9.3f} px")
        if "goal_bearing_deg" in reading:
            print(f"goal bearing ({bearing}) {reading['goal_bearing_deg']:.3f} deg")
    return 0


# ---------------------------------------------------------------- config and training


def cmd_config_show(args: argparse.Namespace) -> int:
    from symnav.app.setup.config import dumps_config, load_config

    sys.stdout.write(dumps_config(load_config(args.config, args.set)))
    return 0


_FLAG_ITEMS: dict[str, str] = {}
"""The `--set` items `_train_overrides` made from flags, each with the flags it stands for (so
that an error names what the user typed)."""


def _train_overrides(args: argparse.Namespace) -> list[str]:
    """`--set` items, then the flags that stand for config keys (later ones win)."""
    items = list(args.set)
    tracks = list(args.track or ())
    if len(tracks) == 1 and args.tracks is None:
        items.append(f"track.name={json.dumps(tracks[0])}")
        _FLAG_ITEMS[items[-1]] = "--track"
    elif tracks or args.tracks is not None:
        names = tracks + ([args.tracks] if args.tracks is not None else [])
        items.append(f"track.names={json.dumps(names)}")
        _FLAG_ITEMS[items[-1]] = "/".join(
            f for f, given in (("--track", tracks), ("--tracks", args.tracks)) if given
        )
    for flag_value, key in (
        (args.seed, "run.seed"),
        (args.generations, "run.generations"),
        (args.workers, "run.workers"),
    ):
        if flag_value is not None:
            items.append(f"{key}={json.dumps(flag_value)}")
    if args.keep_going:
        items.append("run.stop_on_success=false")
    if args.no_record:
        items.append("run.record=false")
    return items


def cmd_train(args: argparse.Namespace) -> int:
    from symnav.app import api
    from symnav.app.training import train

    overrides = _train_overrides(args)
    reporter = train.Reporter(args.quiet)
    try:
        if args.address is not None and args.backend != "ray":
            raise UserError("--address names a Ray cluster: give it with --backend ray")
        if args.resume is not None:
            if args.config is not None:
                raise UserError("--resume takes the run's own config.yaml; drop --config")
            if args.out is not None:
                raise UserError("--resume continues the run in its own folder; drop --out")
            return train.resume(args.resume, overrides, reporter, args.backend, args.address)
        from symnav.app.setup.config import set_source

        try:
            config = api.load_config(args.config, overrides)
        except api.ConfigError as exc:
            flag = next(
                (f for item, f in _FLAG_ITEMS.items() if exc.source == set_source(item)), None
            )
            if flag is None:
                raise
            raise UserError(f"train: {flag}: {exc.message}") from None
        status, _ = train.train_new(config, None, args.out, reporter, args.backend, args.address)
        return status
    except train.TrainingError as exc:
        raise UserError(f"train: {exc}") from None


def cmd_evaluate(args: argparse.Namespace) -> int:
    from symnav.app import api

    if args.tracks is not None:
        return _evaluate_set(args)
    if args.noise_seeds is not None:
        raise UserError("evaluate: --noise-seeds draws on a set: give --tracks (one track's "
                        "noise draw: --seed)")  # fmt: skip
    result = api.evaluate(args.best, args.track, seed=args.seed, overrides=args.set)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0


def _evaluate_set(args: argparse.Namespace) -> int:
    from symnav.app.replay import evaluation

    if args.track is not None:
        raise UserError("evaluate: give --track or --tracks, not both")
    result = evaluation.evaluate_on(
        args.best,
        args.tracks,
        noise_seeds=args.noise_seeds or 1,
        seed=args.seed,
        overrides=args.set,
        progress=None if args.json else evaluation.say_progress,
    )
    if args.json:
        print(json.dumps(result, allow_nan=False))
        return 0
    for row in result["per_track"]:
        draw = "" if row["noise_seed"] is None else f" noise {row['noise_seed']}"
        ok = "goal" if row["success"] else "    "
        print(f"{row['track']}{draw}: {ok} {100 * row['progress_fraction']:5.1f} % in "
              f"{row['ticks']} ticks")  # fmt: skip
    rule = result.get("success_rule")
    driven = (
        f" (a track counts when the goal holds on >= {100 * rule['rate']:g} % of its "
        f"{rule['noise_seeds']} draws; {100 * result['drive_success_rate']:.1f} % of all drives)"
        if rule
        else ""
    )
    print(
        f"{result['tracks']} tracks: success rate {100 * result['success_rate']:.1f} %{driven}, "
        f"mean progress {100 * result['mean_progress_fraction']:.1f} %"
    )
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from symnav.app.experiments import report, reproduce, suite

    if args.address is not None and args.backend != "ray":
        raise UserError("reproduce: --address names a Ray cluster: give it with --backend ray")
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"reproduce: --out {args.out} is a file, not a folder")
    chosen = suite.load_suite(args.suite)
    if args.only:
        chosen = chosen.only(args.only)
    if args.seeds is not None:
        chosen = chosen.with_seeds(args.seeds)
    chosen.with_readings(args.readings)  # an unknown reading is refused before anything runs
    copy = args.out / "suite.yaml"
    if copy.is_file():
        before = suite.load_suite(copy)
        if before.name != chosen.name:
            raise UserError(
                f"reproduce: {args.out} holds the suite {before.name!r}; give another --out"
            )
        if before.seeds != chosen.seeds:
            raise UserError(
                f"reproduce: {args.out} holds the suite with {len(before.seeds)} seeds, not "
                f"{len(chosen.seeds)}; give --seeds {len(before.seeds)} or another --out"
            )
    try:
        status, _ = reproduce.reproduce(
            chosen,
            args.out,
            jobs=args.jobs,
            backend=args.backend,
            address=args.address,
            quiet=args.quiet,
            source_text=_suite_text(chosen, args),
            command=_reproduce_command(args),
            readings=args.readings,
        )
    except RuntimeError as exc:  # the ray backend could not start
        raise UserError(f"reproduce: {exc}") from None
    if status not in (0, 1):
        return status
    from symnav.app.experiments.report_files import ReportError

    try:
        paths = report.write(args.out, videos=not args.no_videos)
    except ReportError as exc:
        raise UserError(f"reproduce: {exc}") from None
    for path in paths:
        print(f"wrote {path}", file=sys.stderr)
    return status


def _suite_text(chosen, args: argparse.Namespace) -> str:
    """The suite as run into --out: its file, with --seeds written into it and, with --only,
    its experiments those of an earlier run into the same folder plus these (so that the report
    covers every experiment the folder holds)."""
    import yaml

    from symnav.app.experiments.suite import load_suite
    from symnav.tracks.infra.source_file import read_text

    document = yaml.safe_load(read_text(chosen.source, 1_000_000, UserError))
    document["seeds"] = len(chosen.seeds)
    kept = {e.id for e in chosen.experiments}
    copy = args.out / "suite.yaml"
    if args.only and copy.is_file():
        kept |= {e.id for e in load_suite(copy).experiments}
    document["experiments"] = [e for e in document["experiments"] if e["id"] in kept]
    return yaml.safe_dump(document, sort_keys=False, allow_unicode=True, width=100)


def _reproduce_command(args: argparse.Namespace) -> str:
    """The command line that runs (or continues) this suite into its folder."""
    words = ["symnav", "reproduce", "--suite", str(args.suite)]
    if args.only:
        words += ["--only", *args.only]
    if args.seeds is not None:
        words += ["--seeds", str(args.seeds)]
    if args.readings != "all":
        words += ["--readings", args.readings]
    words += ["--jobs", str(args.jobs), "--backend", args.backend]
    if args.address:
        words += ["--address", args.address]
    words += ["--out", str(args.out)]
    return " ".join(shlex.quote(w) for w in words)


def cmd_report(args: argparse.Namespace) -> int:
    from symnav.app.experiments import report, report_files

    try:
        if args.tables:
            from symnav.app.experiments.report_render import render_tables

            sys.stdout.write(render_tables(report_files.read_results(args.dir)))
            return 0
        paths = report.write(args.dir, videos=not args.no_videos)
    except report_files.ReportError as exc:
        raise UserError(f"report: {exc}") from None
    for path in paths:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from symnav.agents.network import KINDS
    from symnav.app.training import compare, train

    kinds = [k.strip() for k in args.kinds.split(",")]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or len(set(kinds)) != len(kinds):
        raise UserError(
            f"compare: --kinds takes a comma list of distinct network kinds from "
            f"{', '.join(KINDS)} (got {shown(args.kinds)})"
        )
    from symnav.agents.optimizer import OPTIMIZERS

    optimizers = [o.strip() for o in args.optimizers.split(",")]
    if any(o not in OPTIMIZERS for o in optimizers) or len(set(optimizers)) != len(optimizers):
        raise UserError(
            f"compare: --optimizers takes a comma list of distinct optimizers from "
            f"{', '.join(OPTIMIZERS)} (got {shown(args.optimizers)})"
        )
    for key, what in (
        ("run.seed", "the seeds are --seeds"),
        ("optimizer.kind", "the optimizers are --optimizers"),
        ("network.kind", "the network kinds are --kinds"),
    ):
        if any(item.partition("=")[0].strip() == key for item in args.set):
            raise UserError(f"compare: {what}, not --set {key}")
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"compare: --out {args.out} is a file, not a folder")
    try:
        return compare.compare(
            kinds,
            args.seeds,
            optimizers=optimizers,
            generations=args.generations,
            config_path=args.config,
            overrides=args.set,
            track=args.track,
            workers=args.workers,
            out=args.out,
            quiet=args.quiet,
        )
    except train.TrainingError as exc:
        raise UserError(f"compare: {exc}") from None


# ---------------------------------------------------------------- seeing a controller or track


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds (got {text!r})") from None
    if not 0 <= value <= 60:
        raise argparse.ArgumentTypeError(f"must be between 0 and 60 s (got {value})")
    return value


def cmd_record(args: argparse.Namespace) -> int:
    from symnav.app.media import record
    from symnav.app.replay import controller as replay

    if args.output.is_dir():
        raise UserError(f"record: {args.output} is a folder; give a file name such as out.mp4")
    _suffix(args.output, (".mp4",), "record: the video")
    _not_an_input(args.output, replay.best_yaml_path(args.source), args.track)
    atomic_file.check_target(args.output)  # before replaying: refused at once
    try:
        summary = record.record_best(
            args.source,
            args.output,
            track=args.track,
            fps=args.fps,
            size=args.size,
            seed=args.seed,
            hold=args.hold,
            overrides=args.set,
            preset=args.preset,
            tune=args.tune,
        )
    except record.EncoderError as exc:
        raise UserError(str(exc)) from None
    (episode,) = summary.episodes
    width, height = summary.size
    print(
        f"wrote {summary.path}: {summary.frames} frames, {width}x{height} px at {summary.fps} "
        f"fps ({episode.ticks} ticks, {episode.result}) in {summary.seconds:.1f} s",
        file=sys.stderr,
    )
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from symnav.app.media import plots

    if not args.run_dir.is_dir():
        raise UserError(f"{args.run_dir} is not a run folder")
    if args.tracks is not None:
        path = plots.plot_held_out(args.run_dir, args.tracks, seed=args.seed, overrides=args.set)
        print(f"wrote {path}", file=sys.stderr)
        return 0
    for path in plots.plot_run(args.run_dir, seed=args.seed, overrides=args.set):
        print(f"wrote {path}", file=sys.stderr)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from symnav.app.gui import viewer

    try:
        return viewer.run_viewer(
            args.best, track=args.track, size=args.size, seed=args.seed, overrides=args.set
        )
    except viewer.NoDisplayError as exc:
        raise UserError(str(exc)) from None


def cmd_edit(args: argparse.Namespace) -> int:
    from symnav.app.media import display
    from symnav.tracks import builtin

    path: Path = args.file
    if not path.exists():
        if builtin.is_builtin(str(path)):
            raise UserError(
                f"{path} is a built-in track, not a file; edit a copy: "
                f"cp {builtin.resolve(str(path))} {path}.yaml && symnav edit {path}.yaml"
            )
        if path.suffix.lower() not in (".yaml", ".yml"):
            raise UserError(f"a new track file needs a .yaml name (got {path})")
        if not path.parent.is_dir():
            raise UserError(f"folder {path.parent} does not exist")
    if display.ensure_video_driver() == "dummy":
        raise UserError(f"edit needs a display ({display.headless_reason()})")
    from symnav.app.gui import editor

    try:
        return editor.run_editor(path, size=args.size)
    except display.NoDisplayError as exc:
        raise UserError(str(exc)) from None


def cmd_bench(args: argparse.Namespace) -> int:
    from symnav.app import bench

    result = bench.measure(
        args.track,
        cars=args.cars,
        beams=args.beams,
        workers=args.workers,
        backend=args.backend,
        repeats=args.repeats,
        seed=args.seed,
    )
    if args.json:
        print(json.dumps(result))
    else:
        bench.print_report(result)
    return 0


# ---------------------------------------------------------------- parser


class _Parser(argparse.ArgumentParser):
    """argparse, whose usage errors are one line (the usage is one --help away)."""

    def error(self, message: str):
        from symnav.tracks.infra.located_yaml import one_line

        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


class _HelpFormatter(argparse.HelpFormatter):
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


def _seed_list(text: str) -> list[int]:
    from symnav.app.training.compare import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add(sub, name: str, handler: Callable[[argparse.Namespace], int], help_: str):
    parser = sub.add_parser(name, help=help_, description=help_, formatter_class=_HelpFormatter)
    parser.set_defaults(handler=handler)
    return parser


def _add_replay_set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a sensor or episode setting of the replay, e.g. episode.max_ticks=6000 "
        "or sensor.model=lidar (sensor.model, fov_deg, max_range, noise_std, backend; "
        "episode.max_ticks, stall_ticks, progress; track.progress_cell)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="symnav",
        description="Evolve symmetric neural-network drivers for a 2D car simulator.",
        formatter_class=_HelpFormatter,
    )
    from symnav.app import __version__

    parser.add_argument("--version", action="version", version=f"symnav {__version__}")
    commands = parser.add_subparsers(title="commands", dest="command", required=True)

    tracks = commands.add_parser(
        "tracks", help="list, validate, generate and draw tracks", formatter_class=_HelpFormatter
    )
    tsub = tracks.add_subparsers(dest="tracks_command", required=True)
    _add(tsub, "list", cmd_tracks_list, "print the built-in track names, one a line")
    p = _add(tsub, "validate", cmd_tracks_validate, "check track files; exit 2 on any problem")
    p.add_argument("tracks", nargs="+", metavar="PATH_OR_NAME", help="track files or built-ins")
    p = _add(tsub, "generate", cmd_tracks_generate, "write a new random solvable track")
    p.add_argument("--seed", type=_seed, required=True, help="generator seed")
    p.add_argument("-o", "--output", type=Path, help="file to write (default: stdout)")
    p.add_argument("--cols", type=_positive_int, default=14, help="lattice columns [lanes]")
    p.add_argument("--rows", type=_positive_int, default=9, help="lattice rows [lanes]")
    p.add_argument(
        "--min-segments",
        type=_non_negative_int,
        default=0,
        help="cut walls into pieces until there are this many segments (benchmarks)",
    )
    p.add_argument(
        "--lane-widths",
        type=_width_range,
        metavar="LOW,HIGH",
        help="draw the lane width [px] from this range (default: 80)",
    )
    p.add_argument(
        "--branches", type=_int_between(0, 50), default=0, help="dead-end side corridors"
    )
    p.add_argument("--steps", type=_int_between(0, 50), default=0, help="one-lane steps")
    p.add_argument(
        "--obstacles-both-sides",
        action="store_true",
        help="pairs of obstacles against both walls in some cells",
    )
    p = _add(tsub, "show", cmd_tracks_show, "draw a track to a PNG")
    p.add_argument("track", metavar="TRACK", help="built-in name or track file")
    p.add_argument("-o", "--output", type=Path, required=True, help="PNG file to write")
    p.add_argument("--size", type=_size, help="image size WxH [px] (default: the world's)")

    p = _add(commands, "sense", cmd_sense, "rangefinder readings of a car at one pose")
    p.add_argument("track", metavar="TRACK", help="built-in name or track file")
    p.add_argument("--x", type=_finite, required=True, help="car centre x [px]")
    p.add_argument("--y", type=_finite, required=True, help="car centre y [px]")
    p.add_argument("--heading", type=_finite, required=True, help="heading [deg], 0 = +x, 90 = +y")
    p.add_argument(
        "--sensor",
        default="basic",
        choices=("basic", "camera", "lidar", "radar_long", "radar_medium"),
        help="sensor model",
    )
    p.add_argument("--beams", type=_positive_int, default=25, help="number of beams")
    p.add_argument("--seed", type=_seed, default=0, help="noise seed (noisy models)")
    p.add_argument(
        "--goal-bearing", action="store_true", help="also show the goal bearing input [deg]"
    )
    p.add_argument(
        "--bearing",
        choices=("gradient", "route"),
        help="how --goal-bearing is computed (sensor.bearing; default: route)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")

    config = commands.add_parser(
        "config", help="show the resolved configuration", formatter_class=_HelpFormatter
    )
    csub = config.add_subparsers(dest="config_command", required=True)
    p = _add(csub, "show", cmd_config_show, "print the resolved config with units")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a value"
    )

    p = _add(commands, "train", cmd_train, "evolve a controller headless")
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument(
        "--track",
        action="append",
        help="built-in name or track file (default: config track.name, see symnav config show); "
        "give it again to train on several tracks at once",
    )
    p.add_argument(
        "--tracks",
        metavar="SET",
        help="train on a set of tracks: generated:N[:SEED][,OPTION...], a folder of track files "
        "or a file listing one a line (config track.names; docs/generalisation.md)",
    )
    p.add_argument("--seed", type=_seed, help="root seed (default: config run.seed)")
    p.add_argument(
        "--generations",
        type=_positive_int,
        help="stop after generation N (default: config run.generations)",
    )
    p.add_argument(
        "--workers",
        type=_non_negative_int,
        help="processes; 0 = all cores (default: config run.workers)",
    )
    p.add_argument("--out", type=Path, help="run folder (default: a new folder under runs/)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. ga.population=50",
    )
    p.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where generations are evaluated (ray: pip install 'symnav[ray]')",
    )
    p.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    p.add_argument("--keep-going", action="store_true", help="do not stop at the first success")
    p.add_argument("--no-record", action="store_true", help="skip best.mp4 and plots at the end")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")

    p = _add(commands, "reproduce", cmd_reproduce, "run the paper's experiments and write a report")
    p.add_argument(
        "--suite", default="paper", help="paper, quick, or a suite YAML file (default: paper)"
    )
    p.add_argument("--only", nargs="+", metavar="EXP", help="only these experiments (exp1 ...)")
    p.add_argument("--seeds", type=_int_between(1, 100), help="seeds 0..N-1 (default: the suite's)")
    p.add_argument(
        "--readings",
        default="all",
        metavar="WHICH",
        help="the readings of the paper to run besides its own settings: all, default (the "
        "suite's own settings alone) or ID[,ID...] (docs/method.md, Readings); default: all",
    )
    p.add_argument(
        "--jobs", type=_non_negative_int, default=0, help="runs at once; 0 = all cores (default)"
    )
    p.add_argument(
        "--backend", choices=("local", "ray"), default="local", help="processes here or Ray tasks"
    )
    p.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    p.add_argument(
        "--out", type=Path, required=True, help="the suite's folder (reused when run again)"
    )
    p.add_argument("--no-videos", action="store_true", help="no best.mp4 in the report")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")

    p = _add(commands, "report", cmd_report, "the report of a reproduced suite, from its runs")
    p.add_argument("dir", type=Path, metavar="DIR", help="the folder symnav reproduce wrote")
    p.add_argument("--no-videos", action="store_true", help="no best.mp4 in the report")
    p.add_argument(
        "--tables",
        action="store_true",
        help="print the tables of DIR/results.json as markdown (what docs/results.md copies)",
    )

    p = _add(
        commands,
        "compare",
        cmd_compare,
        "generations to success over seeds, network kinds and optimizers",
    )
    p.add_argument("--config", help=CONFIG_HELP)
    p.add_argument("--track", help="built-in name or track file")
    p.add_argument(
        "--kinds", default="symmetric,unconstrained", help="network kinds, comma-separated"
    )
    p.add_argument(
        "--optimizers",
        default="ga",
        help="optimizers, comma-separated: ga (the paper's), cmaes (symnav[cmaes])",
    )
    p.add_argument(
        "--seeds", type=_seed_list, default="5", help="N (seeds 0..N-1), A-B, or a comma list"
    )
    p.add_argument("--generations", type=_positive_int, default=100, help="stop each run after N")
    p.add_argument(
        "--workers",
        type=_non_negative_int,
        help="processes a run; 0 = all (default: config run.workers)",
    )
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a value"
    )
    p.add_argument("--out", type=Path, default=Path("runs/compare"), help="folder of the runs")
    p.add_argument("-q", "--quiet", action="store_true", help="no line per finished run")

    p = _add(commands, "bench", cmd_bench, "measure sensor, tick and generation speed")
    p.add_argument("--track", default="map6", help="track of every measurement")
    p.add_argument("--cars", type=_positive_int, default=200, help="cars sensing at once")
    p.add_argument("--beams", type=_positive_int, default=25, help="beams a car")
    p.add_argument("--workers", type=_non_negative_int, default=0, help="0 = all cores")
    p.add_argument(
        "--backend",
        choices=("pymunk", "batched"),
        default="pymunk",
        help="sensor path of the generation timing",
    )
    p.add_argument(
        "--repeats", type=_positive_int, default=20, help="timed repeats; the best is reported"
    )
    p.add_argument("--seed", type=_seed, default=0, help="seed of the random poses")
    p.add_argument("--json", action="store_true", help="print one JSON object")

    p = _add(commands, "evaluate", cmd_evaluate, "drive one episode with a saved chromosome")
    p.epilog = (
        "--tracks takes generated:N[:SEED] (N generated tracks, generator seeds SEED.. or, "
        "without SEED, from 2**32, above the 32-bit seeds training sets draw), a folder of track "
        "files, or a file listing one track a line."
    )
    p.add_argument("best", type=Path, metavar="BEST_YAML", help="best.yaml or a run folder")
    p.add_argument("--track", help="built-in name or track file (default: the one trained on)")
    p.add_argument("--tracks", metavar="SET", help="drive on every track of a set (see below)")
    p.add_argument(
        "--noise-seeds",
        type=_int_between(1, 1000),
        metavar="K",
        help="with --tracks: K sensor-noise draws a track (default 1); a track counts as "
        "driven when the goal holds on at least 80 %% of them, as a noisy success in training",
    )
    p.add_argument("--seed", type=_seed, help="sensor noise seed (default: the training episode's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_replay_set(p)

    p = _add(commands, "record", cmd_record, "film a saved chromosome's episode to an MP4")
    p.epilog = (
        "One frame a tick: an episode of T ticks gives T + 1 frames (the start pose, then each "
        "tick), then round(hold * fps) copies of the last one. H.264, yuv420p, even sides."
    )
    p.add_argument("source", type=Path, metavar="BEST_YAML_OR_RUN_DIR", help="what to film")
    p.add_argument("--track", help="built-in name or track file (default: the one trained on)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.mp4", help="MP4 file")
    p.add_argument(
        "--fps", type=_int_between(1, MAX_FPS), default=30, help="frames [ticks] a second"
    )
    p.add_argument("--size", type=_size, help="frame size WxH [px] (default: the world's)")
    p.add_argument("--seed", type=_seed, help="sensor noise seed (default: the training episode's)")
    p.add_argument("--hold", type=_seconds, default=1.0, help="show the last frame this long [s]")
    p.add_argument(
        "--preset",
        choices=h264.PRESETS,
        default=h264.PRESET,
        help="libx264 preset: slower ones make smaller files (docs/performance.md)",
    )
    p.add_argument(
        "--tune", choices=h264.TUNES, default=h264.TUNE, help="libx264 tune (none: none)"
    )
    _add_replay_set(p)

    p = _add(commands, "plot", cmd_plot, "write fitness, trajectory and steering PNGs of a run")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder")
    p.add_argument(
        "--tracks",
        metavar="SET",
        help="instead: drive its best on a track set (as evaluate --tracks, at most 100) and "
        "draw them all into RUN_DIR/held_out.png",
    )
    p.add_argument("--seed", type=_seed, help="sensor noise seed (default: the training episode's)")
    _add_replay_set(p)

    p = _add(commands, "view", cmd_view, "watch a saved chromosome drive, in a window")
    p.add_argument("best", type=Path, metavar="BEST_YAML", help="best.yaml or a run folder")
    p.add_argument("--track", help="built-in name or track file (default: the one trained on)")
    p.add_argument("--size", type=_size, default=DEFAULT_WINDOW, help="window size WxH [px]")
    p.add_argument("--seed", type=_seed, help="sensor noise seed (default: the training episode's)")
    _add_replay_set(p)

    p = _add(commands, "edit", cmd_edit, "edit a track file in a window (a new one if missing)")
    p.epilog = (
        "A missing FILE.yaml starts a new track, written on the first save. A built-in track "
        "name such as map1 is not a file and is refused: copy its file (the error prints the "
        "cp command) and edit the copy."
    )
    p.add_argument("file", type=Path, metavar="FILE.yaml", help="track file to edit or create")
    p.add_argument("--size", type=_size, default=DEFAULT_WINDOW, help="window size WxH [px]")
    return parser


def _say(line: str) -> None:
    """One line on stderr, even when stderr has gone away."""
    try:
        print(line, file=sys.stderr)
    except (OSError, ValueError):
        pass


class _ClosedOutput(io.TextIOBase):
    """Standard output when the process started without one: a command that prints fails
    with one line (the OSError branch of `main`), a command that prints nothing runs."""

    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "cannot write standard output: it is closed")


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every error becomes one line on stderr and an exit status.

    2: bad input (a file, an option, a value; the line names it); 1: the machine failed (a
    full disk, a permission); 128 + N: stopped by signal N (Ctrl-C 130, SIGTERM 143, SIGHUP
    129); 70: a bug in symnav, whose traceback goes to a log file, not the screen.
    """
    from symnav.tracks.infra import signals

    argv = list(sys.argv[1:] if argv is None else argv)
    signals.install()
    if sys.stdout is None:  # started with its standard output closed (`symnav ... >&-`)
        sys.stdout = _ClosedOutput()
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except (SourceError, UserError, ParamError, OutputPathError) as exc:
        shown = str(exc) if isinstance(exc, SourceError) else f"symnav: {exc}"
        _say(shown)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a command's own care
        _say(f"symnav: stopped by {getattr(exc, 'name', 'Ctrl-C')}")
        return signals.exit_status(exc)
    except BrokenPipeError:
        # The reader left (`symnav tracks list | head`): end quietly, and keep Python's own
        # flush at exit from failing on the closed pipe.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except MemoryError:
        _say("symnav: out of memory; see docs/limits.md for what each setting costs")
        return EXIT_FAILURE
    except OSError as exc:  # the machine: a full disk, a permission, a vanished folder
        where = f"{exc.filename}: " if exc.filename and str(exc.filename) not in str(exc) else ""
        _say(
            f"symnav: {where}{exc.strerror or exc}"
            if not isinstance(exc, WriteError)
            else f"symnav: {exc}"
        )
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001  the one place a bug becomes a report, not a traceback
        from symnav.app.runs import crash_report

        missing = crash_report.missing_package(exc)
        if missing is not None:
            _say(missing)
            return EXIT_FAILURE
        _say(crash_report.report(exc, argv))
        return EXIT_BUG
    finally:
        # A write that a stop or an error cut short between making its temporary file and
        # the block that deletes it on failure: the command is over, nothing writes now.
        atomic_file.remove_pending()
        if signals.stopping() is None:
            signals.reset()
        else:  # the run is kept and the process ends: Python's finalisation would restore the
            signals.ignore()  # default handlers, and a further signal would kill it mid-exit


if __name__ == "__main__":
    sys.exit(main())
