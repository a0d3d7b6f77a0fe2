"""track.validation: the final driver chosen on tracks apart from training and held-out sets
(app/training/validation.py)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import yaml

from symnav.agents.seeding import TRAINING_TRACK_SEEDS, training_track_seeds, validation_track_seeds
from symnav.app.cli.main import main
from symnav.app.replay.evaluation import evaluate_on
from symnav.app.runs.checkpoint import read_checkpoint
from symnav.app.runs.history import read_history
from symnav.app.runs.run_folder import VALIDATION
from symnav.app.setup.config import ConfigError, load_config, load_run_config
from symnav.app.setup.track_sets import ValidationSet
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import Trainer
from symnav.app.training.validation import (
    VALIDATION_HEADER,
    ValidationRow,
    pick,
    read_rows,
    write_rows,
)

TINY = ["--workers", "1", "--keep-going", "--no-record", "-q", "--set", "ga.population=12"]
TINY += ["--set", "sensor.beams=7", "--set", "ga.tournament_size=3"]
VALIDATE = ["--set", 'track.validation=["generated:2","map1"]']


def _rows(*driven: int) -> list[ValidationRow]:
    return [ValidationRow(g, d, 5, d / 5) for g, d in enumerate(driven, start=1)]


# ---------------------------------------------------------------- the rule


def test_the_most_goals_wins_and_a_tie_goes_to_the_later_generation():
    assert pick(_rows(1, 4, 2)).generation == 2
    assert pick(_rows(3, 5, 5, 1)).generation == 3
    assert pick(_rows(0, 0, 0)).generation == 3
    with pytest.raises(ValueError, match="no generation"):
        pick([])


def test_validation_seeds_are_their_own_stream_below_the_held_out_sets():
    seeds = validation_track_seeds(7, 0, 50)
    assert seeds == validation_track_seeds(7, 0, 50)  # rebuilt from the run's seed alone
    assert len(set(seeds)) == 50 and all(0 <= s < TRAINING_TRACK_SEEDS for s in seeds)
    assert seeds != validation_track_seeds(7, 1, 50) != validation_track_seeds(8, 0, 50)
    trained = {s for epoch in range(20) for s in training_track_seeds(7, epoch, 0, 50)}
    assert not trained & set(seeds)


def test_a_validation_set_names_its_generated_tracks_from_the_run_seed():
    names = [name for name, _ in ValidationSet(("generated:3,steps=2", "map1"), 7).loaders()]
    expected = [f"generated-{s}+steps=2" for s in validation_track_seeds(7, 0, 3)]
    assert names == [*expected, "map1"]


# ---------------------------------------------------------------- the config


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ('["map99"]', "no built-in track or file named 'map99'; did you mean map9?"),
        ('["generated:x"]', "expected generated:N or generated:N:SEED"),
        ('["generated:1001"]', "at most 1000 validation tracks, each driven once by every"),
        ('["generated:2,colour=red"]', "unknown generator option 'colour'"),
    ],
)
def test_a_bad_validation_entry_is_refused_naming_the_field(value, message):
    with pytest.raises(ConfigError) as caught:
        load_config(None, [f"track.validation={value}"])
    text = str(caught.value)
    assert "track.validation" in text and message in text and "\n" not in text


def test_validation_is_off_by_default_and_on_in_the_all_terrain_config():
    assert load_config().track.validation == ()
    shipped = load_config("all-terrain").track.validation
    assert len(ValidationSet(shipped, 0).loaders()) == 120


# ---------------------------------------------------------------- validation.csv


def test_validation_csv_round_trips_and_anything_else_reads_as_missing(tmp_path):
    rows = [ValidationRow(1, 2, 3, 0.5), ValidationRow(2, 3, 3, 1 / 3)]
    write_rows(tmp_path, rows)
    assert read_rows(tmp_path) == rows
    header = ",".join(VALIDATION_HEADER)
    damages = ["", "a,b\n1,2", "2,1,3,0.5", "1,4,3,0.5", "1,1,3,nan", "1,1,3", "1,x,3,0.5"]
    damages += ["1,+1,3,0.5", "1,1,3,0.5,"]  # a whole number is digits alone; four cells
    for damaged in damages[:2] + [f"{header}\n{row}" for row in damages[2:]]:
        (tmp_path / VALIDATION).write_text(damaged)
        assert read_rows(tmp_path) is None, damaged
    (tmp_path / VALIDATION).unlink()
    assert read_rows(tmp_path) is None
    (tmp_path / VALIDATION).mkdir()
    assert read_rows(tmp_path) is None


# ---------------------------------------------------------------- a run


def _validated_run(folder: Path) -> Path:
    status = main(["train", "--track", "map2", "--seed", "3", "--generations", "5",
                   "--out", str(folder), *TINY, *VALIDATE])  # fmt: skip
    assert status == 0
    return folder


def _table(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def validated(tmp_path_factory) -> Path:
    return _validated_run(tmp_path_factory.mktemp("validated") / "run")


def test_best_yaml_is_the_generation_validation_chose_with_its_training_facts(validated):
    rows = read_rows(validated)
    assert [r.generation for r in rows] == [1, 2, 3, 4, 5]
    assert {r.tracks for r in rows} == {3}
    best = yaml.safe_load((validated / "best.yaml").read_text())
    chosen = pick(rows)
    assert best["generation"] == chosen.generation
    history = read_history(validated / "history.csv")
    assert best["fitness"] == history[chosen.generation - 1].best_fitness  # driven again, alone
    genes = read_checkpoint(validated).leaders.genes[chosen.generation - 1]
    assert best["genes"] == genes.tolist()


def test_each_rows_count_is_what_evaluate_measures_for_the_chosen_driver(validated):
    chosen = pick(read_rows(validated))
    seeds = validation_track_seeds(3, 0, 2)
    specs = [f"generated:1:{s}" for s in seeds] + ["map1"]
    reached = sum(evaluate_on(validated, spec)["per_track"][0]["success"] for spec in specs)
    fractions = [evaluate_on(validated, spec)["mean_progress_fraction"] for spec in specs]
    assert reached == chosen.driven
    assert math.isclose(sum(fractions) / 3, chosen.mean_progress_fraction, rel_tol=1e-12)


def _without_time(folder: Path) -> dict:
    """best.yaml but the time in its provenance and its track's source (a resumed run reads
    its track from the folder's copy, as every resumed run does)."""
    best = yaml.safe_load((folder / "best.yaml").read_text())
    best["provenance"] = {k: v for k, v in best["provenance"].items() if k != "created"}
    best["track"] = best["track"]["name"]
    return best


def test_a_resumed_finished_run_computes_a_missing_validation_again_the_same(validated, tmp_path):
    again = _validated_run(tmp_path / "again")
    rows, best = (again / VALIDATION).read_bytes(), _without_time(again)
    assert rows == (validated / VALIDATION).read_bytes()
    for damage in ("missing", "garbage"):
        if damage == "missing":
            (again / VALIDATION).unlink()
        else:
            (again / VALIDATION).write_text("garbage")
        assert main(["train", "--resume", str(again), "-q"]) == 0
        assert (again / VALIDATION).read_bytes() == rows, damage
        assert _without_time(again) == best, damage


def test_a_finished_validated_run_resumes_without_driving_again(validated, capsys):
    before = (validated / VALIDATION).stat().st_mtime_ns
    assert main(["train", "--resume", str(validated)]) == 0
    err = capsys.readouterr()
    assert "run already finished at generation 5" in err.out + err.err
    assert "validation:" not in err.out + err.err
    assert (validated / VALIDATION).stat().st_mtime_ns == before


def test_an_earlier_draws_generation_writes_the_best_yaml_training_wrote(tmp_path):
    """On a set drawn afresh every 2 generations, generation 2's best.yaml, written again
    from the checkpoint after the run went on to a later draw, is the one training wrote."""
    folder = tmp_path / "set"
    common = ["--tracks", "generated:2", "--seed", "4", "--set", "track.resample_every=2"]
    assert main(["train", *common, "--generations", "2", "--out", str(folder), *TINY]) == 0
    written = yaml.safe_load((folder / "best.yaml").read_text())
    track_copy = (folder / "track.yaml").read_text()
    assert main(["train", "--resume", str(folder), "--generations", "5", "-q"]) == 0
    assert yaml.safe_load((folder / "best.yaml").read_text())["generation"] > 2
    trainer = Trainer(load_run_config(folder / "config.yaml"), None, folder, Reporter(quiet=True))
    history = read_history(folder / "history.csv")
    trainer._write_chosen(written["generation"], read_checkpoint(folder).leaders, history)
    again = yaml.safe_load((folder / "best.yaml").read_text())
    assert {k: v for k, v in again.items() if k != "provenance"} == {
        k: v for k, v in written.items() if k != "provenance"
    }
    assert again["provenance"]["track_sha256"] == written["provenance"]["track_sha256"]
    assert (folder / "track.yaml").read_text() == track_copy
    assert _table(folder / "history.csv")[0][0] == "generation"


@pytest.mark.slow
def test_validation_on_two_workers_gives_the_same_rows(validated, tmp_path):
    folder = tmp_path / "two"
    tiny = [
        a if a != "1" or i == 0 or TINY[i - 1] != "--workers" else "2" for i, a in enumerate(TINY)
    ]
    assert "2" in tiny
    status = main(["train", "--track", "map2", "--seed", "3", "--generations", "5",
                   "--out", str(folder), *tiny, *VALIDATE])  # fmt: skip
    assert status == 0
    assert (folder / VALIDATION).read_bytes() == (validated / VALIDATION).read_bytes()
    assert _without_time(folder) == _without_time(validated) | {"track": "map2"}
