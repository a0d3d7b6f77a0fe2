"""Training on a set of tracks: the set's fitness, its seeds, its specs, and runs through the CLI
(files, determinism across workers and resumes, resampling, refusals, single-track parity)."""

from __future__ import annotations

import csv
import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from symnav.agents.episode import Outcome
from symnav.agents.seeding import (
    TRAINING_TRACK_SEEDS,
    noise_seed,
    on_track,
    training_track_seeds,
)
from symnav.agents.set_fitness import AGGREGATES, combine
from symnav.app.cli.main import main
from symnav.app.replay.evaluation import evaluate_on
from symnav.app.runs.best_file import read_best
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import (
    PER_TRACK_HEADER,
    PerTrackRow,
    read_history,
    read_per_track,
    write_per_track,
)
from symnav.app.runs.provenance import set_sha256, track_sha256
from symnav.app.runs.run_folder import RunFileError
from symnav.app.setup.config import load_config, vehicle_params
from symnav.app.setup.track_sets import (
    HELD_OUT_SEED,
    GeneratedSet,
    TrackSetError,
    TrainingSet,
    parse_generated,
    track_loaders,
)
from symnav.tracks import builtin, track_file
from symnav.tracks.model import ParamError

POPULATION = ["--set", "ga.population=12"]
QUIET = ["--keep-going", "--no-record", "-q"]
SET = ["--track", "map1", "--tracks", "generated:2"]


def _train(out: Path, *args: str) -> int:
    return main(["train", *args, *QUIET, *POPULATION, "--out", str(out)])


def _resume(folder: Path, *args: str) -> int:
    return main(["train", "--resume", str(folder), "-q", *args])


def _csv(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def _history(folder: Path) -> list[list[str]]:
    """history.csv as text, without the wall-clock seconds column (bit-for-bit otherwise)."""
    return [row[:-1] for row in _csv(folder / "history.csv")]


def _per_track(folder: Path) -> list[list[str]]:
    return _csv(folder / "per_track.csv")


def _outcome(fitness, progress, success) -> Outcome:
    n = len(fitness)
    return Outcome(
        fitness=np.array(fitness, dtype=float),
        progress=np.array(progress, dtype=float),
        ticks=np.full(n, 10, dtype=np.int64),
        collided=~np.array(success, dtype=bool),
        success=np.array(success, dtype=bool),
    )


# ---------------------------------------------------------------- combine()


def test_one_track_keeps_the_raw_fitness_bit_for_bit():
    raw = _outcome([1234.5678901234567, 0.1, np.nextafter(3.0, 4.0)], [10, 20, 30], [1, 0, 0])
    out = combine([raw], [40.0], 4.0, "min")
    assert out.fitness.tobytes() == raw.fitness.tobytes()
    np.testing.assert_array_equal(out.fractions, [[0.25], [0.5], [0.75]])
    np.testing.assert_array_equal(out.success, [True, False, False])
    assert out.tracks == [raw]


def test_two_tracks_mean_and_min_of_the_scaled_fitness():
    # totals 256 and 128 px, 2 px a tick: the best possible fitness is 512 and 256 px^2/tick
    a = _outcome([128.0, 64.0, 0.0], [64.0, 128.0, 256.0], [True, True, False])
    b = _outcome([192.0, 32.0, 256.0], [32.0, 0.0, 128.0], [True, False, True])
    mean = combine([a, b], [256.0, 128.0], 2.0, "mean")
    np.testing.assert_array_equal(mean.fitness, [(0.25 + 0.75) / 2, (0.125 + 0.125) / 2, 0.5])
    low = combine([a, b], [256.0, 128.0], 2.0, "min")
    np.testing.assert_array_equal(low.fitness, [0.25, 0.125, 0.0])
    for out in (mean, low):  # the same apart from the fitness
        np.testing.assert_array_equal(out.success, [True, False, False])  # every goal reached
        np.testing.assert_array_equal(out.fractions, [[0.25, 0.25], [0.5, 0.0], [1.0, 1.0]])
        np.testing.assert_array_equal(out.mean_fraction, [0.25, 0.25, 1.0])
        assert out.tracks == [a, b]


def test_a_track_of_no_length_counts_as_reached():
    a = _outcome([0.0, 0.0], [0.0, 0.0], [True, True])  # (no progress, so no fitness there)
    b = _outcome([1.0, 2.0], [1.0, 2.0], [True, True])
    out = combine([a, b], [0.0, 4.0], 1.0, "mean")
    np.testing.assert_array_equal(out.fractions, [[1.0, 0.25], [1.0, 0.5]])
    np.testing.assert_array_equal(out.fitness, [0.125, 0.25])


def test_combine_refuses_what_it_cannot_combine():
    a = _outcome([1.0], [1.0], [True])
    assert AGGREGATES == ("mean", "min")
    with pytest.raises(ParamError) as info:
        combine([a], [1.0], 1.0, "max")
    assert str(info.value) == "aggregate: must be one of mean, min (got 'max')"
    with pytest.raises(ValueError, match="2 outcomes need as many totals"):
        combine([a, a], [1.0], 1.0)
    with pytest.raises(ValueError, match="0 outcomes"):
        combine([], [], 1.0)


# ---------------------------------------------------------------- seeds


def test_track_zero_keeps_the_individuals_noise_and_other_tracks_differ():
    seed = noise_seed(5, 3, 7)
    assert on_track(seed, 0) is seed
    one, two = on_track(seed, 1), on_track(seed, 2)
    assert one.entropy == seed.entropy == 5
    assert one.spawn_key == (1, 3, 7, 1) and two.spawn_key == (1, 3, 7, 2)
    states = [s.generate_state(8).tobytes() for s in (seed, one, two)]
    assert len(set(states)) == 3
    draws = [np.random.default_rng(s).random(4).tobytes() for s in (seed, one, two)]
    assert len(set(draws)) == 3
    # rebuilt from its numbers alone (a worker or a resumed run draws the same)
    assert on_track(noise_seed(5, 3, 7), 2).generate_state(8).tobytes() == states[2]


def test_training_track_seeds_are_deterministic_distinct_and_32_bit():
    seeds = training_track_seeds(0, 0, 0, 200)
    assert seeds == training_track_seeds(0, 0, 0, 200)
    assert len(set(seeds)) == 200
    assert all(isinstance(s, int) and 0 <= s < 2**32 for s in seeds)
    assert TRAINING_TRACK_SEEDS == 2**32 == HELD_OUT_SEED
    assert training_track_seeds(0, 0, 0, 3) == seeds[:3]  # a prefix: the same stream
    others = [
        training_track_seeds(0, 1, 0, 200),  # another epoch
        training_track_seeds(0, 0, 1, 200),  # another entry
        training_track_seeds(1, 0, 0, 200),  # another run
    ]
    for other in others:
        assert other != seeds and not set(other) & set(seeds)


def test_held_out_sets_never_hold_a_training_track():
    names = [name for name, _ in track_loaders("generated:3")]
    assert names == [f"generated-{2**32 + k}" for k in range(3)]
    training = TrainingSet(("generated:50",), run_seed=0)
    trained = {name for name, _ in training.loaders(0)}
    assert len(trained) == 50
    assert all(int(n.removeprefix("generated-")) < 2**32 for n in trained)
    assert not trained & set(names)


def test_a_training_set_names_its_tracks_in_the_order_of_its_entries():
    training = TrainingSet(("map1", "generated:2", "generated:1:7"), run_seed=0)
    drawn = training_track_seeds(0, 0, 1, 2)  # entry 1 draws; entry 2 has its own SEED
    expected = ["map1", *(f"generated-{s}" for s in drawn), "generated-7"]
    assert [name for name, _ in training.loaders(0)] == expected
    assert training.epoch(1) == training.epoch(1000) == 0  # never resampled
    resampled = TrainingSet(("map1", "generated:2"), run_seed=0, resample_every=2)
    assert [resampled.epoch(g) for g in range(1, 7)] == [0, 0, 1, 1, 2, 2]
    again = [f"generated-{s}" for s in training_track_seeds(0, 1, 1, 2)]
    assert [name for name, _ in resampled.loaders(1)] == ["map1", *again]
    footprint = vehicle_params(load_config()).footprint
    assert [t.name for t in training.tracks(0, footprint)] == expected


def test_set_sha256():
    footprint = vehicle_params(load_config()).footprint
    one, two = (track_file.load(n, footprint) for n in ("map1", "map2"))
    assert set_sha256([one]) == track_sha256(one)
    both = f"{track_sha256(one)}\n{track_sha256(two)}".encode("ascii")
    assert set_sha256([one, two]) == hashlib.sha256(both).hexdigest()
    assert set_sha256([two, one]) != set_sha256([one, two])  # the order counts


# ---------------------------------------------------------------- parse_generated


def test_generator_options_are_parsed_and_named():
    parsed = parse_generated("generated:3:7,steps=2,lane_widths=60-90.5,both_sides,branches=1")
    assert parsed == GeneratedSet(
        3,
        7,
        (("both_sides", True), ("branches", 1), ("lane_widths", (60.0, 90.5)), ("steps", 2)),
    )
    assert parsed.seeds(HELD_OUT_SEED) == [7, 8, 9]
    assert parsed.name(7) == "generated-7+both_sides+branches=1+lane_widths=60-90.5+steps=2"
    bare = parse_generated("generated:2")
    assert bare == GeneratedSet(2, None, ())
    assert bare.seeds(100) == [100, 101]
    assert [n for n, _ in track_loaders("generated:2:7,branches=1")] == [
        "generated-7+branches=1",
        "generated-8+branches=1",
    ]


def test_a_generated_track_with_options_is_made_with_them():
    footprint = vehicle_params(load_config()).footprint
    ((name, load),) = track_loaders("generated:1:7,lane_widths=70-90")
    track = load(footprint)
    assert track.name == name == "generated-7+lane_widths=70-90"
    assert 70 <= track.lane_width <= 90
    ((_, plain),) = track_loaders("generated:1:7")
    assert track_sha256(plain(footprint)) != track_sha256(track)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "generated:2,bogus=1",
            "tracks: unknown generator option 'bogus' (valid: branches, steps, lane_widths, "
            "both_sides; got 'generated:2,bogus=1')",
        ),
        (
            "generated:2,both_sides=1",
            "tracks: both_sides takes no value (got 'generated:2,both_sides=1')",
        ),
        (
            "generated:2,lane_widths=90-60",
            "tracks: lane_widths must be LOW-HIGH px, 0 < LOW <= HIGH "
            "(got 'generated:2,lane_widths=90-60')",
        ),
        (
            "generated:2,lane_widths=60",
            "tracks: lane_widths must be LOW-HIGH px, 0 < LOW <= HIGH "
            "(got 'generated:2,lane_widths=60')",
        ),
        (
            "generated:2,branches=51",
            "tracks: branches must be a whole number from 0 to 50 (got 'generated:2,branches=51')",
        ),
        (
            "generated:2,steps=-1",
            "tracks: steps must be a whole number from 0 to 50 (got 'generated:2,steps=-1')",
        ),
        ("generated:0", "tracks: N must be between 1 and 10000 (got 'generated:0')"),
        (
            "generated:1:x",
            "tracks: expected generated:N or generated:N:SEED, then ,OPTION... "
            "(got 'generated:1:x')",
        ),
    ],
)
def test_bad_generated_specs_are_one_line_errors(spec, message):
    with pytest.raises(TrackSetError) as info:
        parse_generated(spec)
    assert str(info.value) == message
    assert "\n" not in str(info.value)


# str.isdigit() is True for digits int() cannot read ('²') or reads as others ('٣' = 3): only
# ASCII digits are numbers in a set's spec.
@pytest.mark.parametrize(
    "spec", ["generated:\u00b2", "generated:2,branches=\u00b2", "generated:\u0663"]
)
def test_digits_int_cannot_read_are_a_track_set_error(spec):
    with pytest.raises(TrackSetError):
        parse_generated(spec)


def test_an_entry_needs_a_generated_spec_to_resample():
    with pytest.raises(TrackSetError) as info:
        TrainingSet(("map1", "generated:2:5"), run_seed=0, resample_every=2)
    assert str(info.value) == (
        "tracks: resample_every needs an entry generated:N without SEED, whose tracks it draws "
        "afresh (got map1, generated:2:5)"
    )
    with pytest.raises(TrackSetError, match="at least one entry"):
        TrainingSet((), run_seed=0)
    with pytest.raises(TrackSetError, match="at most 256 training tracks"):
        TrainingSet(("generated:200", "generated:57"), run_seed=0)


def _refused(capsys, tmp_path, *args: str) -> str:
    """Run `symnav train ARGS` expecting exit 2: its one line on stderr; nothing written."""
    out = tmp_path / "run"
    assert _train(out, *args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert not out.exists() and not (tmp_path / "runs").exists()
    return err.strip()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ["--tracks", "generated:2,bogus=1"],
            "train: --tracks: unknown generator option 'bogus'",
        ),
        (
            ["--set", "track.resample_every=3"],
            "track.resample_every: needs track.names with a generated:N entry (got none)",
        ),
        (
            ["--tracks", "generated:2:5", "--set", "track.resample_every=2"],
            "train: --tracks: resample_every needs an entry generated:N without SEED",
        ),
        (
            ["--track", "map1", "--tracks", "generated:0"],
            "train: --track/--tracks: N must be between 1",
        ),
        (
            ["--set", 'track.names=["generated:0"]'],
            '--set track.names=["generated:0"]: track.names: N must be between 1',
        ),
    ],
)
def test_bad_sets_on_the_command_line_exit_2(capsys, tmp_path, monkeypatch, args, expected):
    monkeypatch.chdir(tmp_path)
    assert expected in _refused(capsys, tmp_path, *args)


def test_a_folder_without_track_files_exits_2(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("not a track\n")
    err = _refused(capsys, tmp_path, "--tracks", str(empty))
    assert err.endswith(f"--tracks: the folder {empty} holds no .yaml track files")


# ---------------------------------------------------------------- per_track.csv


def test_per_track_csv_round_trips(tmp_path):
    rows = [
        PerTrackRow(1, "map1", 1.0, 0.1 + 0.2, True),
        PerTrackRow(1, "generated-7+lane_widths=60-90", 0.5, 1 / 3, False),
        PerTrackRow(2, "a, track", 0.25, 0.0, False),  # a comma in a name is quoted
    ]
    path = tmp_path / "per_track.csv"
    write_per_track(path, rows)
    assert read_per_track(path) == rows
    assert path.read_text().splitlines()[0] == ",".join(PER_TRACK_HEADER)
    path.write_text(path.read_text() + "1,map1,1.0,1.0,1\n")
    with pytest.raises(RunFileError, match=r"per_track.csv:5:1: generation: goes back to 1"):
        read_per_track(path)
    write_per_track(path, rows)
    path.write_text(path.read_text() + '2,"a, track",0.5,0.5,0\n')  # a forged repeat
    with pytest.raises(RunFileError, match=r"per_track.csv:5:1: track: a second row of "
                       r"generation 2 for 'a, track'"):  # fmt: skip
        read_per_track(path)


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("0,map1,1.0,1.0,1", "generation: must be >= 1 (got '0')"),
        ("1.5,map1,1.0,1.0,1", "generation: expected a whole number (got '1.5')"),
        ("1,map1,-0.5,1.0,1", "best_progress: must be >= 0 (got '-0.5')"),
        ("1,map1,1.0,inf,1", "leader_progress: expected a finite number (got 'inf')"),
        ("1,map1,1.0,x,1", "leader_progress: expected a number (got 'x')"),
        ("1,map1,1.0,1.0,yes", "leader_success: expected 0 or 1 (got 'yes')"),
    ],
)
def test_a_bad_per_track_value(tmp_path, row, message):
    path = tmp_path / "per_track.csv"
    path.write_text(",".join(PER_TRACK_HEADER) + "\n" + row + "\n")
    with pytest.raises(RunFileError) as info:
        read_per_track(path)
    assert str(info.value) == f"{path}:2:1: {message}"


# ---------------------------------------------------------------- runs on a set


@pytest.fixture(scope="module")
def set_run(tmp_path_factory) -> Path:
    """map1 and two drawn tracks, 3 generations, serial."""
    out = tmp_path_factory.mktemp("set") / "run"
    assert _train(out, *SET, "--generations", "3", "--workers", "1") == 0
    return out


def test_a_set_run_writes_every_tracks_rows(set_run):
    history = read_history(set_run / "history.csv")
    assert [r.generation for r in history] == [1, 2, 3]
    rows = read_per_track(set_run / "per_track.csv")
    drawn = [f"generated-{s}" for s in training_track_seeds(0, 0, 1, 2)]  # run.seed 0, entry 1
    assert [(r.generation, r.track) for r in rows] == [
        (g, name) for g in (1, 2, 3) for name in ["map1", *drawn]
    ]
    for row in history:
        mine = [r for r in rows if r.generation == row.generation]
        leader = [r.leader_progress for r in mine]
        assert row.best_progress == pytest.approx(sum(leader) / 3, rel=1e-12, abs=1e-15)
        assert row.success == all(r.leader_success for r in mine)
        assert all(r.leader_progress <= r.best_progress <= 1.0 for r in mine)
        assert 0.0 <= row.best_fitness <= 1.1  # a fraction of the best possible, not px^2/tick
        assert row.mean_fitness <= row.best_fitness
    config = yaml.safe_load((set_run / "config.yaml").read_text())
    assert config["track"]["names"] == ["map1", "generated:2"]


def test_a_set_runs_best_yaml_lists_its_tracks(set_run):
    best = yaml.safe_load((set_run / "best.yaml").read_text())
    assert best["track"]["name"] == "map1"
    assert [t["track"] for t in best["tracks"]] == [
        "map1",
        *(f"generated-{s}" for s in training_track_seeds(0, 0, 1, 2)),
    ]
    history = read_history(set_run / "history.csv")
    row = history[best["generation"] - 1]
    assert best["fitness"] == row.best_fitness == max(r.best_fitness for r in history)
    assert best["progress_fraction"] == row.best_progress
    fractions = [t["progress_fraction"] for t in best["tracks"]]
    assert best["progress_fraction"] == pytest.approx(np.mean(fractions), rel=1e-12)
    assert best["success"] == all(t["success"] for t in best["tracks"]) == row.success
    per_track = read_per_track(set_run / "per_track.csv")
    mine = [r for r in per_track if r.generation == best["generation"]]
    assert [r.leader_progress for r in mine] == fractions
    assert [r.leader_success for r in mine] == [t["success"] for t in best["tracks"]]
    assert read_best(set_run / "best.yaml").track_name == "map1"


def test_a_set_runs_checkpoint_names_its_set(set_run):
    footprint = vehicle_params(load_config()).footprint
    tracks = TrainingSet(("map1", "generated:2"), run_seed=0).tracks(0, footprint)
    assert read_checkpoint(set_run).track_sha256 == set_sha256(tracks)


def test_evaluating_the_best_on_its_training_tracks_gives_what_best_yaml_says(set_run):
    """With the noiseless default sensor: each training track, driven again on its own."""
    best = yaml.safe_load((set_run / "best.yaml").read_text())
    seeds = training_track_seeds(0, 0, 1, 2)
    for spec, saved in zip(["map1", *(f"generated:1:{s}" for s in seeds)], best["tracks"]):
        ((row,),) = [evaluate_on(set_run, spec)["per_track"]]
        assert row["track"] == saved["track"]
        assert row["progress_fraction"] == saved["progress_fraction"]
        assert (row["ticks"], row["success"]) == (saved["ticks"], saved["success"])


# ---------------------------------------------------------------- determinism


RESAMPLED = [*SET, "--set", "track.resample_every=2"]


@pytest.fixture(scope="module")
def resampled_run(tmp_path_factory) -> Path:
    """map1 and two tracks drawn afresh every 2 generations, 4 generations, serial."""
    out = tmp_path_factory.mktemp("resampled") / "run"
    assert _train(out, *RESAMPLED, "--generations", "4", "--workers", "1") == 0
    return out


def test_the_set_is_drawn_afresh_every_k_generations(resampled_run):
    rows = read_per_track(resampled_run / "per_track.csv")
    names = {g: [r.track for r in rows if r.generation == g] for g in (1, 2, 3, 4)}
    first = ["map1", *(f"generated-{s}" for s in training_track_seeds(0, 0, 1, 2))]
    second = ["map1", *(f"generated-{s}" for s in training_track_seeds(0, 1, 1, 2))]
    assert names == {1: first, 2: first, 3: second, 4: second}
    assert not set(first[1:]) & set(second[1:])
    # best.yaml is the best since the draw began (fitness on another draw is another scale)
    best = yaml.safe_load((resampled_run / "best.yaml").read_text())
    history = read_history(resampled_run / "history.csv")
    draw = history[2:4]  # generations 3 and 4: a success wins, then the fitter, then the first
    kept = [r for r in draw if r.success] or draw
    expected = max(kept, key=lambda r: (r.best_fitness, -r.generation))
    assert best["generation"] == expected.generation
    assert best["fitness"] == expected.best_fitness
    assert [t["track"] for t in best["tracks"]] == second


@pytest.mark.slow
def test_a_set_run_does_not_depend_on_the_workers(resampled_run, tmp_path):
    two = tmp_path / "two"
    assert _train(two, *RESAMPLED, "--generations", "4", "--workers", "2") == 0
    assert _history(two) == _history(resampled_run)
    assert _per_track(two) == _per_track(resampled_run)
    np.testing.assert_array_equal(
        read_checkpoint(two).population, read_checkpoint(resampled_run).population
    )
    np.testing.assert_array_equal(
        read_best(two / "best.yaml").genes, read_best(resampled_run / "best.yaml").genes
    )


@pytest.mark.parametrize("stop", [2, 3])
def test_a_resumed_set_run_equals_an_uninterrupted_one(resampled_run, tmp_path, stop):
    """Stopped at generation 2 (the next one draws a new set) or 3 (mid-draw), then resumed."""
    part = tmp_path / "part"
    assert _train(part, *RESAMPLED, "--generations", str(stop), "--workers", "1") == 0
    assert len(_history(part)) == stop + 1
    assert _resume(part, "--set", "run.generations=4", "--workers", "1") == 0
    assert _history(part) == _history(resampled_run)
    assert _per_track(part) == _per_track(resampled_run)
    whole, resumed = read_checkpoint(resampled_run), read_checkpoint(part)
    np.testing.assert_array_equal(resumed.population, whole.population)
    np.testing.assert_array_equal(resumed.leaders.fitness, whole.leaders.fitness)
    a, b = (yaml.safe_load((f / "best.yaml").read_text()) for f in (part, resampled_run))
    for doc in (a, b):
        doc["provenance"].pop("created")
    assert a == b


def test_rows_written_after_the_last_checkpoint_are_dropped_on_resume(resampled_run, tmp_path):
    """A run killed between writing history.csv and per_track.csv and its checkpoint: the
    later generation's rows are dropped and evaluated again."""
    part = tmp_path / "part"
    assert _train(part, *RESAMPLED, "--generations", "2", "--workers", "1") == 0
    with open(part / "history.csv", "a") as fh:
        fh.write("3,0.5,0.25,0.25,0.5,1,1.0,1234,1.000\n")
    with open(part / "per_track.csv", "a") as fh:
        fh.write("3,map1,0.5,0.5,1\n3,elsewhere,0.5,0.5,1\n")
    assert _resume(part, "--set", "run.generations=4", "--workers", "1") == 0
    assert _history(part) == _history(resampled_run)
    assert _per_track(part) == _per_track(resampled_run)


@pytest.mark.parametrize("damage", ["delete", "truncate"])
def test_a_lost_per_track_csv_is_refused_on_resume(resampled_run, tmp_path, capsys, damage):
    """It is never rewritten with only the resumed generations."""
    part = tmp_path / "part"
    assert _train(part, *RESAMPLED, "--generations", "2", "--workers", "1") == 0
    path = part / "per_track.csv"
    if damage == "delete":
        path.unlink()
        expected = f"{path}: missing (it holds every generation's progress on each track)"
    else:
        lines = path.read_text().splitlines(keepends=True)
        path.write_text("".join(x for x in lines if not x.startswith("2,")))
        expected = f"{path}: ends at generation 1, before the checkpoint's 2"
    capsys.readouterr()
    assert _resume(part, "--set", "run.generations=4", "--workers", "1") == 2
    assert expected in capsys.readouterr().err
    assert len(_history(part)) == 3  # header and generations 1-2: nothing was trained


@pytest.mark.parametrize("args", [[], SET], ids=["one track", "a set"])
def test_a_per_track_csv_of_another_run_is_refused_on_resume(tmp_path, capsys, args):
    """Its rows name tracks this run does not train on (without resampling, it trains on
    the same tracks every generation)."""
    part = tmp_path / "part"
    assert _train(part, *args, "--generations", "2", "--workers", "1") == 0
    path = part / "per_track.csv"
    lines = path.read_text().splitlines(keepends=True)
    name = lines[1].split(",")[1]
    path.write_text("".join([lines[0], *(x.replace(f",{name},", ",other,") for x in lines[1:])]))
    capsys.readouterr()
    assert _resume(part, "--set", "run.generations=3", "--workers", "1") == 2
    err = capsys.readouterr().err
    assert f"{path}:2:1: track: not a track this run trains on (" in err and "got 'other')" in err
    assert len(_history(part)) == 3  # header and generations 1-2: nothing was trained


def test_a_lost_checkpoint_is_refused_once_the_history_has_outrun_it(tmp_path, capsys):
    """history.csv is written just before the checkpoint: one row without a checkpoint is a
    run stopped in between (it starts again), two are a deleted checkpoint (refused)."""
    part = tmp_path / "part"
    assert _train(part, "--generations", "2", "--workers", "1") == 0
    (part / "checkpoint.npz").unlink()
    capsys.readouterr()
    assert _resume(part, "--set", "run.generations=3", "--workers", "1") == 2
    assert capsys.readouterr().err.endswith(
        f"{part / 'checkpoint.npz'}: missing, but {part / 'history.csv'} holds generations "
        "1..2; the run cannot continue without losing them\n"
    )
    assert len(_history(part)) == 3  # untouched
    lines = (part / "history.csv").read_text().splitlines(keepends=True)
    (part / "history.csv").write_text("".join(lines[:2]))
    assert _resume(part, "--set", "run.generations=3", "--workers", "1") == 0
    assert len(_history(part)) == 4  # generations 1-3, from the start


# ---------------------------------------------------------------- resume refuses a changed set


def _track_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "set"
    folder.mkdir()
    shutil.copy(builtin.resolve("map1"), folder / "a.yaml")
    shutil.copy(builtin.resolve("map2"), folder / "b.yaml")
    return folder


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_resume_refuses_a_set_whose_track_file_changed(tmp_path, capsys, monkeypatch):
    tracks = _track_folder(tmp_path)
    run = tmp_path / "run"
    monkeypatch.chdir(tmp_path)
    assert _train(run, "--tracks", "set", "--generations", "1", "--workers", "1") == 0
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["track"]["names"] == [str(tracks)]  # stored absolute: resumes from anywhere
    assert [r.track for r in read_per_track(run / "per_track.csv")] == ["map1", "map2"]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    text = (tracks / "a.yaml").read_text()
    moved = text.replace("goal: {position: [940, 140]", "goal: {position: [930, 140]")
    assert moved != text
    (tracks / "a.yaml").write_text(moved)
    track_file.load(tracks / "a.yaml")  # still a valid track
    before = _snapshot(run)
    capsys.readouterr()
    assert _resume(run, "--set", "run.generations=2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"symnav: train: {run}: the track has changed since the checkpoint")
    assert f"the set {tracks} is now" in err
    assert _snapshot(run) == before
    (tracks / "a.yaml").write_text(text)  # put back: it resumes
    assert _resume(run, "--set", "run.generations=2", "--workers", "1") == 0
    assert len(read_history(run / "history.csv")) == 2


def test_resume_refuses_a_config_naming_another_set(tmp_path, capsys):
    run = tmp_path / "run"
    assert _train(run, *SET, "--generations", "1", "--workers", "1") == 0
    config = run / "config.yaml"
    text = config.read_text()
    changed = text.replace("names: [map1, 'generated:2']", "names: [map2, 'generated:2']")
    assert changed != text
    config.write_text(changed)
    before = _snapshot(run)
    capsys.readouterr()
    assert _resume(run, "--set", "run.generations=2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "config.yaml has changed since the checkpoint: track.names was ('map1', " in err
    assert "is now ('map2', 'generated:2')" in err
    assert _snapshot(run) == before


# ---------------------------------------------------------------- episode.aggregate


def test_min_and_mean_give_different_fitness(tmp_path):
    runs = {}
    for rule in ("mean", "min"):
        out = tmp_path / rule
        args = [*SET, "--generations", "2", "--workers", "1", "--set", f"episode.aggregate={rule}"]
        assert _train(out, *args) == 0
        runs[rule] = read_history(out / "history.csv")
    mean, low = runs["mean"], runs["min"]
    # generation 1 drives the same population: each chromosome's min is at most its mean
    assert low[0].best_fitness < mean[0].best_fitness
    assert low[0].mean_fitness < mean[0].mean_fitness
    assert [r.best_fitness for r in low] != [r.best_fitness for r in mean]
    for row in (*mean, *low):
        assert 0.0 <= row.best_fitness <= 1.1


# ---------------------------------------------------------------- one track


def test_a_single_track_run_is_the_same_whichever_way_it_is_named(tmp_path):
    flag = tmp_path / "flag"
    assert _train(flag, "--track", "map1", "--generations", "3", "--workers", "1") == 0
    config = tmp_path / "config.yaml"
    config.write_text("track:\n  name: map1\n")
    named = tmp_path / "named"
    assert _train(named, "--config", str(config), "--generations", "3", "--workers", "1") == 0
    assert _history(flag) == _history(named)
    assert _per_track(flag) == _per_track(named)
    history = _csv(flag / "history.csv")[1:]
    rows = _per_track(flag)[1:]
    assert len(rows) == len(history) == 3
    for h, p in zip(history, rows):
        assert p[0] == h[0] and p[1] == "map1"
        assert p[3] == h[4]  # leader_progress is best_progress, the same repr
        assert p[4] == h[5]  # leader_success is success
    best = yaml.safe_load((flag / "best.yaml").read_text())
    assert "tracks" not in best and best["track"]["name"] == "map1"
    assert best["fitness"] > 1.1  # the raw fitness [px^2/tick], not a fraction
    assert yaml.safe_load((flag / "config.yaml").read_text())["track"]["names"] == []
