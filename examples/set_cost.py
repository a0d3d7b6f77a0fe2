"""What evaluating a population on a set of tracks costs per car-tick, against the same tracks
evaluated one at a time (docs/performance.md).

The seeded initial population of map6's default run (200 chromosomes) on the 20 generated
tracks of `--tracks generated:20` (seed 0's first draw), in this process, batched sensor; each
way five times, the best reported. Both ways drive the same episodes (the same car-ticks).

    python examples/set_cost.py
"""

from __future__ import annotations

import time
from pathlib import Path

from symnav.agents.evaluate import SerialEvaluator
from symnav.agents.seeding import ga_rng, individual_seeds, on_track
from symnav.app.setup.config import load_config
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import Trainer

REPEATS = 5


def main() -> None:
    config = load_config(None, ['track.names=["generated:20"]', "sensor.backend=batched"])
    trainer = Trainer(config, None, Path("."), Reporter(quiet=True))
    setups = trainer.setups
    optimizer = trainer.optimizer
    population = optimizer.ask(optimizer.initialize(ga_rng(0, 0), setups[0].network.n_genes))
    seeds = individual_seeds(0, 1, len(population))
    together = SerialEvaluator(setups, len(population))
    alone = [SerialEvaluator([setup], len(population)) for setup in setups]

    def as_a_set() -> int:
        return sum(int(o.ticks.sum()) for o in together.evaluate_tracks(population, seeds))

    def one_at_a_time() -> int:  # (track t's noise is the set's: on_track(seed, t))
        return sum(
            int(a.evaluate_tracks(population, [on_track(s, t) for s in seeds])[0].ticks.sum())
            for t, a in enumerate(alone)
        )

    ways = {"as a set": as_a_set, "one at a time": one_at_a_time}
    ticks = {name: way() for name, way in ways.items()}  # (a first round warms up)
    best = {name: float("inf") for name in ways}
    for _ in range(REPEATS):
        for name, way in ways.items():
            started = time.perf_counter()
            way()
            best[name] = min(best[name], time.perf_counter() - started)
    for name, seconds in best.items():
        print(
            f"{len(setups)} tracks {name}: {ticks[name]} car-ticks, best of {REPEATS} "
            f"{seconds:.3f} s, {ticks[name] / seconds / 1e3:.0f} k car-ticks/s"
        )


if __name__ == "__main__":
    main()
