"""`symnav config show`, `symnav train`, `symnav compare` and `symnav bench`: runs and their
cost."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from symnav.app.cli.arguments import (
    CONFIG_HELP,
    HelpFormatter,
    UserError,
    add_command,
    name_arg,
    non_negative_int,
    path_arg,
    positive_int,
    seed_arg,
    seed_list,
)
from symnav.tracks.infra.located_yaml import shown


def cmd_config_show(args: argparse.Namespace) -> int:
    from symnav.app.setup.config import dumps_config, load_config

    sys.stdout.write(dumps_config(load_config(args.config, args.set)))
    return 0


def _train_overrides(args: argparse.Namespace) -> list:
    """`--set` items (text), then the typed overrides of the flags that stand for config keys,
    each naming its flag (later ones win)."""
    from symnav.app.setup.config import Override

    items: list = list(args.set)
    tracks = list(args.track or ())
    if len(tracks) == 1 and args.tracks is None:
        items.append(Override("track", "name", tracks[0], "--track"))
    elif tracks or args.tracks is not None:
        names = tracks + ([args.tracks] if args.tracks is not None else [])
        given = (("--track", bool(tracks)), ("--tracks", args.tracks is not None))
        flags = "/".join(flag for flag, used in given if used)
        items.append(Override("track", "names", names, flags))
    for flag_value, key, flag in (
        (args.seed, "seed", "--seed"),
        (args.generations, "generations", "--generations"),
        (args.workers, "workers", "--workers"),
    ):
        if flag_value is not None:
            items.append(Override("run", key, flag_value, flag))
    if args.keep_going:
        items.append(Override("run", "stop_on_success", False, "--keep-going"))
    if args.no_record:
        items.append(Override("run", "record", False, "--no-record"))
    return items


def cmd_train(args: argparse.Namespace) -> int:
    from symnav.app.setup.config import ConfigError, Override, load_config
    from symnav.app.training import folders, train
    from symnav.app.training.reporter import Reporter

    overrides = _train_overrides(args)
    flags = {item.source for item in overrides if isinstance(item, Override)}
    reporter = Reporter(args.quiet)
    try:
        if args.address is not None and args.backend != "ray":
            raise UserError("--address names a Ray cluster: give it with --backend ray")
        if args.resume is not None:
            if args.config is not None:
                raise UserError("--resume takes the run's own config.yaml; drop --config")
            if args.out is not None:
                raise UserError("--resume continues the run in its own folder; drop --out")
            return folders.resume(args.resume, overrides, reporter, args.backend, args.address)
        config = load_config(args.config, overrides)
        status, _ = folders.train_new(config, None, args.out, reporter, args.backend, args.address)
        return status
    except ConfigError as exc:
        if exc.source not in flags:
            raise
        raise UserError(f"train: {exc.source}: {exc.message}") from None
    except train.TrainingError as exc:
        raise UserError(f"train: {exc}") from None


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


def add_config(commands) -> None:
    """`symnav config show`."""
    config = commands.add_parser(
        "config", help="show the resolved configuration", formatter_class=HelpFormatter
    )
    csub = config.add_subparsers(dest="config_command", required=True)
    p = add_command(csub, "show", cmd_config_show, "print the resolved config with units")
    p.add_argument("--config", type=name_arg, help=CONFIG_HELP)
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a value"
    )


def add_train(commands) -> None:
    """`symnav train`."""
    p = add_command(commands, "train", cmd_train, "evolve a controller headless")
    p.add_argument("--config", type=name_arg, help=CONFIG_HELP)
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
    p.add_argument("--seed", type=seed_arg, help="root seed (default: config run.seed)")
    p.add_argument(
        "--generations",
        type=positive_int,
        help="stop after generation N (default: config run.generations)",
    )
    p.add_argument(
        "--workers",
        type=non_negative_int,
        help="processes; 0 = all cores (default: config run.workers)",
    )
    p.add_argument("--out", type=path_arg, help="run folder (default: a new folder under runs/)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. ga.population=50",
    )
    p.add_argument("--resume", type=path_arg, metavar="DIR", help="continue the run in DIR")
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


def add_compare(commands) -> None:
    """`symnav compare`."""
    p = add_command(
        commands,
        "compare",
        cmd_compare,
        "generations to success over seeds, network kinds and optimizers",
    )
    p.add_argument("--config", type=name_arg, help=CONFIG_HELP)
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
        "--seeds", type=seed_list, default="5", help="N (seeds 0..N-1), A-B, or a comma list"
    )
    p.add_argument("--generations", type=positive_int, default=100, help="stop each run after N")
    p.add_argument(
        "--workers",
        type=non_negative_int,
        help="processes a run; 0 = all (default: config run.workers)",
    )
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a value"
    )
    p.add_argument("--out", type=path_arg, default=Path("runs/compare"), help="folder of the runs")
    p.add_argument("-q", "--quiet", action="store_true", help="no line per finished run")


def add_bench(commands) -> None:
    """`symnav bench`."""
    p = add_command(commands, "bench", cmd_bench, "measure sensor, tick and generation speed")
    p.add_argument("--track", default="map6", help="track of every measurement")
    p.add_argument("--cars", type=positive_int, default=200, help="cars sensing at once")
    p.add_argument("--beams", type=positive_int, default=25, help="beams a car")
    p.add_argument("--workers", type=non_negative_int, default=0, help="0 = all cores")
    p.add_argument(
        "--backend",
        choices=("pymunk", "batched"),
        default="pymunk",
        help="sensor path of the generation timing",
    )
    p.add_argument(
        "--repeats", type=positive_int, default=20, help="timed repeats; the best is reported"
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the random poses")
    p.add_argument("--json", action="store_true", help="print one JSON object")
