"""The Ray backend gives the same history as the local one (a local Ray instance)."""

from __future__ import annotations

import csv

from symnav.app.cli import main


def _rows(folder):
    with open(folder / "history.csv", newline="") as fh:
        return [row[:-1] for row in csv.reader(fh)]  # without the wall-clock seconds


def test_ray_backend_matches_local(tmp_path):
    common = ["--track", "map6", "--seed", "5", "--generations", "2", "--keep-going",
              "--workers", "2", "--set", "ga.population=16", "--set", "sensor.beams=9",
              "--set", "episode.max_ticks=150", "--no-record", "-q"]  # fmt: skip
    assert main(["train", "--out", str(tmp_path / "local"), *common]) == 0
    assert main(["train", "--backend", "ray", "--out", str(tmp_path / "ray"), *common]) == 0
    assert _rows(tmp_path / "ray") == _rows(tmp_path / "local")
    assert len(_rows(tmp_path / "ray")) == 3
