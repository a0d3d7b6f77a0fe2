"""`symnav evaluate`, `record`, `plot` and `view`: what a saved driver does."""

from __future__ import annotations

import argparse
import json
import sys

from symnav.app.cli.arguments import (
    MAX_FPS,
    UserError,
    add_command,
    add_replay_set,
    check_suffix,
    int_between,
    name_arg,
    not_an_input,
    path_arg,
    seconds,
    seed_arg,
    size_wxh,
)
from symnav.app.media import h264
from symnav.app.media.display import DEFAULT_WINDOW
from symnav.tracks.infra import atomic_file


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


def cmd_record(args: argparse.Namespace) -> int:
    from symnav.app.media import record
    from symnav.app.replay import controller as replay

    if args.output.is_dir():
        raise UserError(f"record: {args.output} is a folder; give a file name such as out.mp4")
    check_suffix(args.output, (".mp4",), "record: the video")
    not_an_input(args.output, replay.best_yaml_path(args.source), args.track)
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


def add_evaluate(commands) -> None:
    """`symnav evaluate BEST_YAML`."""
    p = add_command(commands, "evaluate", cmd_evaluate, "drive one episode with a saved chromosome")
    p.epilog = (
        "--tracks takes generated:N[:SEED] (N generated tracks, generator seeds SEED.. or, "
        "without SEED, from 2**32, above the 32-bit seeds training sets draw), a folder of track "
        "files, or a file listing one track a line."
    )
    p.add_argument("best", type=path_arg, metavar="BEST_YAML", help="best.yaml or a run folder")
    p.add_argument(
        "--track", type=name_arg, help="built-in name or track file (default: the one trained on)"
    )
    p.add_argument(
        "--tracks", type=name_arg, metavar="SET", help="drive on every track of a set (see below)"
    )
    p.add_argument(
        "--noise-seeds",
        type=int_between(1, 1000),
        metavar="K",
        help="with --tracks: K sensor-noise draws a track (default 1); a track counts as "
        "driven when the goal holds on at least 80 %% of them, as a noisy success in training",
    )
    p.add_argument(
        "--seed", type=seed_arg, help="sensor noise seed (default: the training episode's)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_replay_set(p)


def add_record(commands) -> None:
    """`symnav record SOURCE -o OUT.mp4`."""
    p = add_command(commands, "record", cmd_record, "film a saved chromosome's episode to an MP4")
    p.epilog = (
        "One frame a tick: an episode of T ticks gives T + 1 frames (the start pose, then each "
        "tick), then round(hold * fps) copies of the last one. H.264, yuv420p, even sides."
    )
    p.add_argument("source", type=path_arg, metavar="BEST_YAML_OR_RUN_DIR", help="what to film")
    p.add_argument(
        "--track", type=name_arg, help="built-in name or track file (default: the one trained on)"
    )
    p.add_argument(
        "-o", "--output", type=path_arg, required=True, metavar="OUT.mp4", help="MP4 file"
    )
    p.add_argument(
        "--fps", type=int_between(1, MAX_FPS), default=30, help="frames [ticks] a second"
    )
    p.add_argument("--size", type=size_wxh, help="frame size WxH [px] (default: the world's)")
    p.add_argument(
        "--seed", type=seed_arg, help="sensor noise seed (default: the training episode's)"
    )
    p.add_argument("--hold", type=seconds, default=1.0, help="show the last frame this long [s]")
    p.add_argument(
        "--preset",
        choices=h264.PRESETS,
        default=h264.PRESET,
        help="libx264 preset: slower ones make smaller files (docs/performance.md)",
    )
    p.add_argument(
        "--tune", choices=h264.TUNES, default=h264.TUNE, help="libx264 tune (none: none)"
    )
    add_replay_set(p)


def add_plot(commands) -> None:
    """`symnav plot RUN_DIR`."""
    p = add_command(
        commands, "plot", cmd_plot, "write fitness, trajectory and steering PNGs of a run"
    )
    p.add_argument("run_dir", type=path_arg, metavar="RUN_DIR", help="a run folder")
    p.add_argument(
        "--tracks",
        type=name_arg,
        metavar="SET",
        help="instead: drive its best on a track set (as evaluate --tracks, at most 100) and "
        "draw them all into RUN_DIR/held_out.png",
    )
    p.add_argument(
        "--seed", type=seed_arg, help="sensor noise seed (default: the training episode's)"
    )
    add_replay_set(p)


def add_view(commands) -> None:
    """`symnav view BEST_YAML`."""
    p = add_command(commands, "view", cmd_view, "watch a saved chromosome drive, in a window")
    p.add_argument("best", type=path_arg, metavar="BEST_YAML", help="best.yaml or a run folder")
    p.add_argument(
        "--track", type=name_arg, help="built-in name or track file (default: the one trained on)"
    )
    p.add_argument("--size", type=size_wxh, default=DEFAULT_WINDOW, help="window size WxH [px]")
    p.add_argument(
        "--seed", type=seed_arg, help="sensor noise seed (default: the training episode's)"
    )
    add_replay_set(p)
