"""Time writing and reading best.yaml for a large network (docs/limits.md quotes it).

    python examples/best_yaml_cost.py --hidden 1024 1024

Writes best.yaml of random genes for map6's set-up with these hidden layers into a temporary
folder, reads it back, and prints the genes, the file's size and both times.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from symnav.app import api
from symnav.app.runs.best_file import read_best, write_best
from symnav.app.setup.build import build_setup


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hidden", type=int, nargs="+", default=[1024, 1024])
    args = parser.parse_args()
    hidden = ",".join(str(n) for n in args.hidden)
    config = api.load_config(overrides=[f"network.hidden=[{hidden}]", "ga.population=50"])
    setup = build_setup(config, api.load_track("map6"))
    genes = np.random.default_rng(0).uniform(-1.0, 1.0, setup.network.n_genes)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "best.yaml"
        started = time.perf_counter()
        write_best(path, setup, genes, {"generation": 1, "individual": 0, "fitness": 1.0})
        written = time.perf_counter()
        read = read_best(path)
        done = time.perf_counter()
        assert np.array_equal(read.genes, genes)
        size = path.stat().st_size / 2**20
    print(
        f"{genes.size} genes, {size:.1f} MiB: written in {written - started:.2f} s, "
        f"read in {done - written:.2f} s"
    )


if __name__ == "__main__":
    main()
