"""`symnav tracks`, `symnav sense` and `symnav edit`: tracks, and what a car sees on one."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from symnav.app.cli.arguments import (
    EXIT_USAGE,
    HelpFormatter,
    UserError,
    add_command,
    check_suffix,
    error_line,
    finite,
    int_between,
    name_arg,
    non_negative_int,
    not_an_input,
    path_arg,
    positive_int,
    seed_arg,
    size_wxh,
    width_range,
)
from symnav.app.media.display import DEFAULT_WINDOW
from symnav.tracks.infra import atomic_file
from symnav.tracks.infra.located_yaml import SourceError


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
            print(error_line(exc), file=sys.stderr)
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
        check_suffix(args.output, (".yaml", ".yml"), "tracks generate: the track")
    if args.output is None:
        sys.stdout.write(track_file.dumps(track))
    else:
        track_file.save(track, args.output)  # checked as every output is (atomic_file)
        print(f"wrote {args.output} ({len(track.segments())} segments)", file=sys.stderr)
    return 0


def cmd_tracks_show(args: argparse.Namespace) -> int:
    from symnav.app.media import display
    from symnav.tracks import builtin, track_file

    check_suffix(args.output, (".png",), "tracks show: the PNG")
    track = track_file.load(args.track)
    not_an_input(args.output, builtin.resolve(args.track))
    atomic_file.check_target(args.output)  # before drawing: refused at once
    display.ensure_video_driver()
    from symnav.app.media import render

    render.save_track_png(track, args.output, size=args.size)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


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


def add_tracks(commands) -> None:
    """`symnav tracks list|validate|generate|show`."""
    tracks = commands.add_parser(
        "tracks", help="list, validate, generate and draw tracks", formatter_class=HelpFormatter
    )
    tsub = tracks.add_subparsers(dest="tracks_command", required=True)
    add_command(tsub, "list", cmd_tracks_list, "print the built-in track names, one a line")
    p = add_command(
        tsub, "validate", cmd_tracks_validate, "check track files; exit 2 on any problem"
    )
    p.add_argument(
        "tracks", nargs="+", type=name_arg, metavar="PATH_OR_NAME", help="track files or built-ins"
    )
    p = add_command(tsub, "generate", cmd_tracks_generate, "write a new random solvable track")
    p.add_argument("--seed", type=seed_arg, required=True, help="generator seed")
    p.add_argument("-o", "--output", type=path_arg, help="file to write (default: stdout)")
    p.add_argument("--cols", type=positive_int, default=14, help="lattice columns [lanes]")
    p.add_argument("--rows", type=positive_int, default=9, help="lattice rows [lanes]")
    p.add_argument(
        "--min-segments",
        type=non_negative_int,
        default=0,
        help="cut walls into pieces until there are this many segments (benchmarks)",
    )
    p.add_argument(
        "--lane-widths",
        type=width_range,
        metavar="LOW,HIGH",
        help="draw the lane width [px] from this range (default: 80)",
    )
    p.add_argument("--branches", type=int_between(0, 50), default=0, help="dead-end side corridors")
    p.add_argument("--steps", type=int_between(0, 50), default=0, help="one-lane steps")
    p.add_argument(
        "--obstacles-both-sides",
        action="store_true",
        help="pairs of obstacles against both walls in some cells",
    )
    p = add_command(tsub, "show", cmd_tracks_show, "draw a track to a PNG")
    p.add_argument("track", type=name_arg, metavar="TRACK", help="built-in name or track file")
    p.add_argument("-o", "--output", type=path_arg, required=True, help="PNG file to write")
    p.add_argument("--size", type=size_wxh, help="image size WxH [px] (default: the world's)")


def add_sense(commands) -> None:
    """`symnav sense TRACK --x --y --heading`."""
    p = add_command(commands, "sense", cmd_sense, "rangefinder readings of a car at one pose")
    p.add_argument("track", type=name_arg, metavar="TRACK", help="built-in name or track file")
    p.add_argument("--x", type=finite, required=True, help="car centre x [px]")
    p.add_argument("--y", type=finite, required=True, help="car centre y [px]")
    p.add_argument("--heading", type=finite, required=True, help="heading [deg], 0 = +x, 90 = +y")
    p.add_argument(
        "--sensor",
        default="basic",
        choices=("basic", "camera", "lidar", "radar_long", "radar_medium"),
        help="sensor model",
    )
    p.add_argument("--beams", type=positive_int, default=25, help="number of beams")
    p.add_argument("--seed", type=seed_arg, default=0, help="noise seed (noisy models)")
    p.add_argument(
        "--goal-bearing", action="store_true", help="also show the goal bearing input [deg]"
    )
    p.add_argument(
        "--bearing",
        choices=("gradient", "route"),
        help="how --goal-bearing is computed (sensor.bearing; default: route)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def add_edit(commands) -> None:
    """`symnav edit FILE.yaml`."""
    p = add_command(
        commands, "edit", cmd_edit, "edit a track file in a window (a new one if missing)"
    )
    p.epilog = (
        "A missing FILE.yaml starts a new track, written on the first save. A built-in track "
        "name such as map1 is not a file and is refused: copy its file (the error prints the "
        "cp command) and edit the copy."
    )
    p.add_argument("file", type=path_arg, metavar="FILE.yaml", help="track file to edit or create")
    p.add_argument("--size", type=size_wxh, default=DEFAULT_WINDOW, help="window size WxH [px]")
