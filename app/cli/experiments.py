"""`symnav reproduce` and `symnav report`: suites of runs and their report."""

from __future__ import annotations

import argparse
import shlex
import sys

from symnav.app.cli.arguments import (
    UserError,
    add_command,
    int_between,
    name_arg,
    non_negative_int,
    path_arg,
)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from symnav.app.experiments import report, reproduce, suite_file

    if args.address is not None and args.backend != "ray":
        raise UserError("reproduce: --address names a Ray cluster: give it with --backend ray")
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"reproduce: --out {args.out} is a file, not a folder")
    chosen = suite_file.load_suite(args.suite)
    if args.only:
        chosen = chosen.only(args.only)
    if args.seeds is not None:
        chosen = chosen.with_seeds(args.seeds)
    try:  # an unknown reading is refused before anything runs
        chosen.with_readings(args.readings)
    except suite_file.SuiteError as exc:
        raise UserError(f"reproduce: --readings: {exc.message}") from None
    copy = args.out / "suite.yaml"
    if args.out.is_dir() and not copy.is_file():
        others = sorted(p.name for p in args.out.iterdir() if p.name != "runs")
        if others:  # (runs/ alone: runs trained for this suite beforehand, which it reuses)
            shown_ = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
            raise UserError(
                f"reproduce: --out {args.out} is not empty and not a suite's folder (it holds "
                f"{shown_}); give a new folder, or the folder a suite was reproduced into"
            )
    if copy.is_file():
        before = suite_file.load_suite(copy)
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

    from symnav.app.experiments.suite_file import load_suite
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


def add_reproduce(commands) -> None:
    """`symnav reproduce`."""
    p = add_command(
        commands, "reproduce", cmd_reproduce, "run the paper's experiments and write a report"
    )
    p.add_argument(
        "--suite",
        type=name_arg,
        default="paper",
        help="paper, quick, or a suite YAML file (default: paper)",
    )
    p.add_argument("--only", nargs="+", metavar="EXP", help="only these experiments (exp1 ...)")
    p.add_argument("--seeds", type=int_between(1, 100), help="seeds 0..N-1 (default: the suite's)")
    p.add_argument(
        "--readings",
        default="all",
        metavar="WHICH",
        help="the readings of the paper to run besides its own settings: all, default (the "
        "suite's own settings alone) or ID[,ID...] (docs/method.md, Readings); default: all",
    )
    p.add_argument(
        "--jobs", type=non_negative_int, default=0, help="runs at once; 0 = all cores (default)"
    )
    p.add_argument(
        "--backend", choices=("local", "ray"), default="local", help="processes here or Ray tasks"
    )
    p.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    p.add_argument(
        "--out", type=path_arg, required=True, help="the suite's folder (reused when run again)"
    )
    p.add_argument("--no-videos", action="store_true", help="no best.mp4 in the report")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")


def add_report(commands) -> None:
    """`symnav report DIR`."""
    p = add_command(
        commands, "report", cmd_report, "the report of a reproduced suite, from its runs"
    )
    p.add_argument("dir", type=path_arg, metavar="DIR", help="the folder symnav reproduce wrote")
    p.add_argument("--no-videos", action="store_true", help="no best.mp4 in the report")
    p.add_argument(
        "--tables",
        action="store_true",
        help="print the tables of DIR/results.json as markdown (what docs/results.md copies)",
    )
