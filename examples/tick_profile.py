"""Whole ticks of map6's seeded initial population, to time and to profile (docs/performance.md).

Drives the 200 chromosomes of map6's default run (`symnav bench`'s car-tick population) to
the end of their episodes `--runs` times in this process and prints car-ticks/s (after one
untimed run that loads the kernels):

    python examples/tick_profile.py --backend batched --runs 100

Under py-spy, then the shares of a tick by what it spends them on:

    py-spy record -r 1000 -f raw -o prof.txt -- python examples/tick_profile.py --runs 100
    python examples/tick_profile.py --shares prof.txt

A sample counts once, in the first of SHARES whose frame names it holds, outermost first.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter

# (what, frame names any of which puts a sample of a tick there), first match wins
SHARES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("rays: the compiled loop of Chipmunk's segment queries", ("CompiledQuery.measure",)),
    ("beam ends and front centres", ("beam_ends", "front_centres", "beam_angles")),
    ("rays: the cffi loop of Chipmunk's segment queries", ("PymunkRangefinder.measure",)),
    ("rays: the batched kernel", ("BatchedRaycaster.measure",)),
    ("pymunk's step and its collision callbacks", ("World._advance",)),
    ("taking ended cars out of the spaces", ("World.deactivate",)),
    ("the forward pass", ("forward (",)),
    ("the vehicle update", ("bicycle_step", "steering_from_outputs")),
    ("progress and episode bookkeeping", ("ProgressField",)),
    ("World.step, the rest", ("World.step",)),
)
OTHER = "the rest of Simulation.tick (the compiled bookkeeping call, array operations, Python)"


def drive(backend: str, runs: int) -> None:
    from symnav.agents.episode import Simulation
    from symnav.app.bench import _generation

    setup, population, seeds = _generation([f"sensor.backend={backend}"], "map6")
    simulation = Simulation(setup, len(population))
    car_ticks = int(simulation.run(population, seeds).ticks.sum())
    started = time.perf_counter()
    for _ in range(runs):
        simulation.run(population, seeds)
    seconds = time.perf_counter() - started
    print(f"{backend}: {runs * car_ticks / seconds / 1e3:.1f} k car-ticks/s "
          f"({runs} runs of {car_ticks} car-ticks in {seconds:.2f} s)")  # fmt: skip


def shares(path: str) -> None:
    counts: Counter[str] = Counter()
    try:
        with open(path, encoding="utf-8") as samples:
            for line in samples:
                stack, _, n = line.rstrip("\n").rpartition(" ")
                if "Simulation.tick" not in stack or not n.isdigit():
                    continue  # start-up, the first run's kernel loading, the loop itself
                name = next((what for what, keys in SHARES if any(k in stack for k in keys)), OTHER)
                counts[name] += int(n)
    except (OSError, UnicodeDecodeError) as exc:
        sys.exit(f"{path}: cannot read it ({exc})")
    total = sum(counts.values())
    if not total:
        sys.exit(f"{path}: no sample inside Simulation.tick (is it py-spy's raw format?)")
    for name, n in counts.most_common():
        print(f"{100 * n / total:5.1f} %  {name}")
    print(f"({total} samples inside Simulation.tick)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("pymunk", "batched"), default="pymunk")
    parser.add_argument("--runs", type=int, default=30, help="timed runs (default: 30)")
    parser.add_argument("--shares", metavar="PROF", help="read py-spy's raw output instead")
    args = parser.parse_args()
    if args.shares:
        shares(args.shares)
    elif args.runs < 1:
        parser.error("--runs must be >= 1")
    else:
        drive(args.backend, args.runs)


if __name__ == "__main__":
    main()
