"""The Ray backend gives the same history as the local one (a local Ray instance), on a set
of tracks drawn afresh every generation (so the actors change worlds too)."""

from __future__ import annotations

import csv

import pytest

from symnav.app.cli.main import main

pytestmark = pytest.mark.slow  # (pyproject.toml: what slow holds)


def _rows(folder, name="history.csv"):
    with open(folder / name, newline="") as fh:
        rows = list(csv.reader(fh))
    return [row[:-1] for row in rows] if name == "history.csv" else rows  # without seconds


def test_ray_backend_matches_local(tmp_path):
    common = ["--track", "map6", "--tracks", "generated:1", "--seed", "5", "--generations", "2",
              "--keep-going", "--workers", "2", "--set", "ga.population=16", "--set",
              "sensor.beams=9", "--set", "episode.max_ticks=150", "--set",
              "track.resample_every=1", "--no-record", "-q"]  # fmt: skip
    assert main(["train", "--out", str(tmp_path / "local"), *common]) == 0
    assert main(["train", "--backend", "ray", "--out", str(tmp_path / "ray"), *common]) == 0
    assert _rows(tmp_path / "ray") == _rows(tmp_path / "local")
    assert len(_rows(tmp_path / "ray")) == 3
    per_track = _rows(tmp_path / "ray", "per_track.csv")
    assert per_track == _rows(tmp_path / "local", "per_track.csv")
    assert per_track[1][1] == per_track[3][1] == "map6" and per_track[2][1] != per_track[4][1]
