"""A run folder says what made it: versions, the track's hash, and a copy of the track."""

from __future__ import annotations

import dataclasses
import hashlib
import platform
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.app import api
from symnav.app.cli.main import main
from symnav.app.runs.provenance import track_sha256
from symnav.tracks import builtin, track_file

KEYS = {"symnav", "python", "numpy", "pymunk", "numba", "track_sha256", "created"}
SMALL = ["--set", "ga.population=8", "--set", "ga.tournament_size=2", "--set", "sensor.beams=5"]
SMALL += ["--set", "episode.max_ticks=100", "--no-record", "-q", "--workers", "1"]


def _train(folder: Path, track: str, generations: int = 2) -> int:
    argv = ["train", "--track", track, "--seed", "2", "--generations", str(generations)]
    return main([*argv, "--keep-going", "--out", str(folder), *SMALL])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("prov") / "run"
    assert _train(folder, "map1") == 0
    return folder


def test_best_and_checkpoint_carry_provenance(run_dir):
    best = yaml.safe_load((run_dir / "best.yaml").read_text())["provenance"]
    checkpoint = yaml.safe_load((run_dir / "checkpoint.yaml").read_text())["provenance"]
    assert set(best) == set(checkpoint) == KEYS
    assert best["symnav"] == metadata.version("symnav")
    assert best["python"] == platform.python_version()
    assert best["numpy"] == np.__version__ and best["pymunk"] == metadata.version("pymunk")
    assert best["track_sha256"] == checkpoint["track_sha256"]


def test_the_run_keeps_the_track_it_trained_on(run_dir):
    copy = run_dir / "track.yaml"
    digest = hashlib.sha256(copy.read_bytes()).hexdigest()
    best = yaml.safe_load((run_dir / "best.yaml").read_text())
    assert digest == best["provenance"]["track_sha256"]
    assert track_file.load(copy) == track_file.load(builtin.resolve("map1"))
    assert track_sha256(track_file.load(copy)) == digest


def _edited_copy_of(name: str, tmp_path: Path) -> Path:
    """A copy of a built-in under a name of its own (so no built-in can stand in for it)."""
    path = tmp_path / f"my-{name}.yaml"
    track = track_file.load(builtin.resolve(name))
    track_file.save(dataclasses.replace(track, name=f"my-{name}"), path)
    return path


def test_replays_of_a_changed_track_file_say_so_and_use_the_runs_copy(tmp_path, capsys):
    track = _edited_copy_of("map1", tmp_path)
    folder = tmp_path / "run"
    assert _train(folder, str(track), generations=1) == 0
    before = api.evaluate(folder)
    track.write_text(track_file.dumps(track_file.load(builtin.resolve("map2"))))
    capsys.readouterr()
    assert main(["evaluate", str(folder), "--json"]) == 0
    captured = capsys.readouterr()
    assert "has changed since training" in captured.err and "track.yaml" in captured.err
    assert api.evaluate(folder) == before
    track.unlink()  # gone altogether: the copy still drives
    capsys.readouterr()
    assert api.evaluate(folder) == before
    assert "cannot be read" in capsys.readouterr().err


def test_a_relative_track_path_is_recorded_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mine = track_file.load(builtin.resolve("map1"))
    track_file.save(dataclasses.replace(mine, name="mine"), tmp_path / "mine.yaml")
    assert _train(tmp_path / "run", "mine.yaml", generations=1) == 0
    best = yaml.safe_load((tmp_path / "run" / "best.yaml").read_text())
    assert best["track"]["source"] == str(tmp_path / "mine.yaml")


def test_resume_trains_on_the_runs_copy_when_the_source_changed(tmp_path, capsys):
    track = _edited_copy_of("map1", tmp_path)
    changed, straight = tmp_path / "changed", tmp_path / "straight"
    assert _train(changed, str(track), generations=1) == 0
    assert _train(straight, str(track), generations=2) == 0
    track.write_text(track_file.dumps(track_file.load(builtin.resolve("map2"))))
    capsys.readouterr()
    assert main(["train", "--resume", str(changed), "--generations", "2", "-q"]) == 0
    assert _rows(changed) == _rows(straight)


def _rows(folder: Path) -> list[str]:
    """history.csv without the seconds column."""
    return [r.rsplit(",", 1)[0] for r in (folder / "history.csv").read_text().splitlines()]
