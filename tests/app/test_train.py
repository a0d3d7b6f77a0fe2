"""Training runs end to end through the CLI: files, determinism, resume, errors."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import yaml

from symnav.app.cli.main import main
from symnav.app.runs.best_file import read_best
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import HISTORY_HEADER


@pytest.fixture
def tiny_options(tiny_options):
    """The tiny run of the GA holds tournaments of 3 (of its 12 cars)."""
    return [*tiny_options, "--set", "ga.tournament_size=3"]


def _history(folder):
    with open(folder / "history.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [r[:-1] for r in rows[1:]]  # drop the wall-clock seconds column


def test_tiny_run_writes_the_run_folder(train_map6):
    status, out = train_map6("run", "--generations", "3", "--keep-going")
    assert status == 0
    header, rows = _history(out)
    assert tuple(header) == HISTORY_HEADER
    assert [int(r[0]) for r in rows] == [1, 2, 3]
    assert all(r[5] in ("0", "1") for r in rows)
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["ga"]["population"] == 12 and config["sensor"]["beams"] == 7
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert best["network"]["layers"] == [7, 8, 2]
    assert best["network"]["kind"] == "symmetric"
    assert len(best["genes"]) == 8 * 3 + 2 * 4
    w1 = np.array(best["weights"][0])
    assert w1.shape == (8, 7)
    np.testing.assert_array_equal(w1[:, ::-1], -w1)  # odd symmetry, visible without symnav
    cp = read_checkpoint(out)
    assert cp.generation == 3 and cp.population.shape == (12, 32)
    assert float(max(float(r[1]) for r in rows)) == pytest.approx(best["fitness"])


@pytest.mark.slow
def test_same_seed_same_history_whatever_the_workers(train_map6):
    _, one = train_map6("w1", "--generations", "3", "--keep-going", "--workers", "1")
    _, two = train_map6("w2", "--generations", "3", "--keep-going", "--workers", "2")
    assert _history(one) == _history(two)
    np.testing.assert_array_equal(read_checkpoint(one).population, read_checkpoint(two).population)
    np.testing.assert_array_equal(
        read_best(one / "best.yaml").genes, read_best(two / "best.yaml").genes
    )


def test_resume_equals_uninterrupted(train_map6):
    _, whole = train_map6("whole", "--generations", "4", "--keep-going", "--workers", "1")
    _, part = train_map6("part", "--generations", "2", "--keep-going", "--workers", "1")
    assert len(_history(part)[1]) == 2
    status = main(["train", "--resume", str(part), "--generations", "4", "--workers", "1", "-q"])
    assert status == 0
    assert _history(part) == _history(whole)
    np.testing.assert_array_equal(
        read_checkpoint(part).population, read_checkpoint(whole).population
    )


def test_evaluate_reproduces_the_best(capsys, train_map6):
    """With a noisy sensor: evaluate replays the best's own training noise by default."""
    _, out = train_map6(
        "run",
        "--generations",
        "2",
        "--keep-going",
        "--workers",
        "1",
        "--set",
        "sensor.model=lidar",
    )
    capsys.readouterr()
    assert main(["evaluate", str(out / "best.yaml"), "--track", "map6", "--json"]) == 0
    import json

    result = json.loads(capsys.readouterr().out)
    assert set(result) == {
        "success",
        "collided",
        "ticks",
        "progress",
        "progress_fraction",
        "fitness",
    }
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert result["fitness"] == best["fitness"]
    assert result["ticks"] == best["ticks"]
    assert best["noise_seed"] == {
        "entropy": 3,
        "spawn_key": [1, best["generation"], best["individual"]],
    }


def test_out_folder_not_empty_is_refused(tmp_path, capsys, tiny_options):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    assert main(["train", "--out", str(tmp_path / "full"), *tiny_options]) == 2
    assert "exists and is not empty" in capsys.readouterr().err


def test_bad_config_exits_2_without_traceback(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "r"), "--set", "ga.population=1", "-q"]) == 2
    err = capsys.readouterr().err
    assert "ga.population: must be >= 2 (got 1)" in err
    assert "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_resume_refuses_changing_the_experiment(capsys, train_map6):
    _, out = train_map6("run", "--generations", "1", "--keep-going", "--workers", "1")
    assert main(["train", "--resume", str(out), "--set", "ga.population=50", "-q"]) == 2
    assert "ga.population cannot change on --resume" in capsys.readouterr().err


class _FailingEvaluator:
    """Wraps a real evaluator; raises `error` when asked for generation `at` (1-based call)."""

    def __init__(self, inner, at, error):
        self.inner, self.at, self.error, self.calls = inner, at, error, 0

    def evaluate_tracks(self, genes, seeds):
        self.calls += 1
        if self.calls == self.at:
            raise self.error(genes)
        return self.inner.evaluate_tracks(genes, seeds)

    def close(self):
        self.inner.close()


def _patch_evaluator(monkeypatch, at, error):
    import symnav.app.training.train

    real = symnav.app.training.train.make_evaluator
    monkeypatch.setattr(
        symnav.app.training.train,
        "make_evaluator",
        lambda *a, **k: _FailingEvaluator(real(*a, **k), at, error),
    )


def test_ctrl_c_keeps_the_checkpoint_and_resume_completes(monkeypatch, train_map6):
    _, whole = train_map6("whole", "--generations", "4", "--keep-going", "--workers", "1")

    def interrupt(genes):
        return KeyboardInterrupt()

    _patch_evaluator(monkeypatch, 3, interrupt)
    status, part = train_map6("part", "--generations", "4", "--keep-going", "--workers", "1")
    assert status == 130
    assert read_checkpoint(part).generation == 2
    assert len(_history(part)[1]) == 2
    monkeypatch.undo()
    assert main(["train", "--resume", str(part), "--workers", "1", "-q"]) == 0
    assert _history(part) == _history(whole)


def test_worker_failure_stops_the_run_with_the_chromosomes(monkeypatch, capsys, train_map6):
    from symnav.agents.evaluate import EvaluationError

    def failure(genes):
        return EvaluationError(
            "a worker process died while evaluating individuals 0..5",
            np.arange(6),
            np.asarray(genes[:6]),
        )

    _patch_evaluator(monkeypatch, 2, failure)
    status, out = train_map6("run", "--generations", "4", "--keep-going", "--workers", "1")
    assert status == 2
    err = capsys.readouterr().err
    assert "worker process died" in err and "failed_chromosomes.npz" in err
    assert read_checkpoint(out).generation == 1
    with np.load(out / "failed_chromosomes.npz") as dump:
        np.testing.assert_array_equal(dump["indices"], np.arange(6))
        assert dump["genes"].shape == (6, 32)


def test_batched_sensor_backend_gives_the_same_run(train_map6):
    _, pymunk_run = train_map6("p", "--generations", "2", "--keep-going", "--workers", "1")
    _, batched = train_map6(
        "b",
        "--generations",
        "2",
        "--keep-going",
        "--workers",
        "1",
        "--set",
        "sensor.backend=batched",
    )
    assert _history(pymunk_run) == _history(batched)


def test_replays_use_the_trained_file_even_with_a_builtin_name(tmp_path, tiny_options):
    """A track file of one's own named like a built-in is replayed from the file."""
    from symnav.tracks import track_file

    own = tmp_path / "mine.yaml"
    own.write_text(track_file.dumps(track_file.load("map6")).replace("name: map6", "name: map1"))
    out = tmp_path / "run"
    args = ["train", "--track", str(own), "--out", str(out), "--generations", "1", *tiny_options]
    assert main(args) == 0
    saved = read_best(out / "best.yaml")
    assert saved.track_name == "map1"
    assert saved.track_reference() == str(own.resolve())


@pytest.mark.slow
def test_training_ends_with_videos_and_plots(tmp_path, tiny_options):
    """Default recording: best.mp4, the three plots, and progress.mp4 with run.record_every."""
    import av

    out = tmp_path / "run"
    tiny = [a for a in tiny_options if a != "--no-record"]
    args = [
        "train",
        "--track",
        "map6",
        "--seed",
        "3",
        "--out",
        str(out),
        "--generations",
        "3",
        "--keep-going",
        "--workers",
        "1",
        "--set",
        "run.record_every=2",
        *tiny,
    ]
    assert main(args) == 0
    for name in ("best.mp4", "progress.mp4", "fitness.png", "trajectory.png", "steering.png"):
        assert (out / name).stat().st_size > 0, name
    best = yaml.safe_load((out / "best.yaml").read_text())
    with av.open(str(out / "best.mp4")) as video:
        stream = video.streams.video[0]
        assert stream.codec_context.name == "h264"
        frames = sum(1 for _ in video.decode(stream))
    assert frames == best["ticks"] + 1 + 30  # a frame a tick, the start pose, 1 s held at 30 fps
    with av.open(str(out / "progress.mp4")) as video:
        progress_frames = sum(1 for _ in video.decode(video.streams.video[0]))
    assert progress_frames > frames  # generations 1, 2 and 3 one after another


def test_evaluate_refuses_a_malformed_best_yaml(tmp_path, capsys):
    bad = tmp_path / "best.yaml"
    bad.write_text("network: [unclosed\n")
    assert main(["evaluate", str(bad), "--json"]) == 2
    err = capsys.readouterr().err
    assert err == f"{bad}:2:1: YAML syntax error: expected ',' or ']', but got '<stream end>'\n"


def test_resume_of_a_run_stopped_before_its_first_checkpoint(monkeypatch, train_map6):
    def interrupt(genes):
        return KeyboardInterrupt()

    _patch_evaluator(monkeypatch, 1, interrupt)
    status, out = train_map6("run", "--generations", "2", "--keep-going", "--workers", "1")
    assert status == 130 and (out / "config.yaml").is_file()
    assert not (out / "checkpoint.npz").exists()
    monkeypatch.undo()
    assert main(["train", "--resume", str(out), "--workers", "1", "-q"]) == 0
    _, whole = train_map6("whole", "--generations", "2", "--keep-going", "--workers", "1")
    assert _history(out) == _history(whole)


def test_car_tick_budget_stops_the_generation_that_spends_it(train_map6):
    _, free = train_map6("free", "--generations", "6", "--keep-going", "--workers", "1")
    ticks = [int(r[7]) for r in _history(free)[1]]
    budget = sum(ticks[:3]) - 1  # spent during generation 3
    _, capped = train_map6(
        "capped", "--generations", "6", "--keep-going", "--workers", "1",
        "--set", f"run.car_tick_budget={budget}",
    )  # fmt: skip
    assert _history(capped)[1] == _history(free)[1][:3]
    # A resumed run with a larger budget continues where the budget stopped it.
    status = main([
        "train", "--resume", str(capped), "--workers", "1", "-q",
        "--set", f"run.car_tick_budget={sum(ticks[:5])}",
    ])  # fmt: skip
    assert status == 0
    assert _history(capped)[1] == _history(free)[1][:5]


def test_a_hard_stop_would_name_the_last_checkpoint_written(monkeypatch, train_map6):
    """While a run trains, `signals.keeping` names its last checkpoint (nothing before the
    first; a resumed run's from the start), and still does once it ended: from the command
    line nothing was said before it (installing the handlers forgets what was said)."""
    from symnav.tracks.infra import signals

    said = []
    keeping = signals.keeping
    monkeypatch.setattr(signals, "keeping", lambda what: said.append(what) or keeping(what))
    try:
        status, out = train_map6("run", "--generations", "2", "--keep-going", "--workers", "1")
        assert status == 0
        kept = [f"the checkpoint of generation {g} is kept" for g in (1, 2, 3)]
        assert said == [None, kept[0], kept[1]]
        said.clear()
        resumed = ["train", "--resume", str(out), "--generations", "3", "--workers", "1", "-q"]
        assert main(resumed) == 0
        assert said == [kept[1], kept[2]]
    finally:
        keeping(None)
