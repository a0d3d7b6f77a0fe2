"""Track sets on the command line and a saved driver measured on them (held-out tracks)."""

from __future__ import annotations

import json

import pytest

from symnav.app.cli.main import main
from symnav.app.replay.evaluation import evaluate_on
from symnav.app.setup.track_sets import HELD_OUT_SEED, TrackSetError, track_loaders
from symnav.tracks import builtin, track_file
from symnav.tracks.model import CarFootprint


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run):
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


def test_generated_sets_name_their_generator_seeds():
    assert [n for n, _ in track_loaders("generated:3:7")] == [
        "generated-7",
        "generated-8",
        "generated-9",
    ]
    names = [n for n, _ in track_loaders("generated:2")]
    assert names == [f"generated-{HELD_OUT_SEED}", f"generated-{HELD_OUT_SEED + 1}"]
    assert HELD_OUT_SEED == 2**32  # above every 32-bit seed a training run draws


def test_generated_seed_7_is_map7():
    (name, load), *_ = track_loaders("generated:1:7")
    made = load(CarFootprint())
    assert track_file.dumps(made).replace("name: generated-7", "name: map7") == (
        builtin.resolve("map7").read_text(encoding="utf-8")
    )


def test_folders_and_list_files(tmp_path):
    for name in ("b", "a"):
        (tmp_path / f"{name}.yaml").write_text(builtin.resolve("map1").read_text())
    assert [n for n, _ in track_loaders(str(tmp_path))] == [
        str(tmp_path / "a.yaml"),
        str(tmp_path / "b.yaml"),
    ]
    listing = tmp_path / "tracks.txt"
    listing.write_text("# held-out\nmap2\n\na.yaml\n")
    assert [n for n, _ in track_loaders(str(listing))] == ["map2", str(tmp_path / "a.yaml")]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("generated:0", "tracks: N must be between 1 and 10000 (got 'generated:0')"),
        (
            "generated:abc",
            "tracks: expected generated:N or generated:N:SEED, then ,OPTION... "
            "(got 'generated:abc')",
        ),
        ("generated:1:2:3", "tracks: expected generated:N or generated:N:SEED"),
        ("generated:2:18446744073709551615", "tracks: generator seeds must stay below 2**64"),
    ],
)
def test_bad_sets_are_refused(spec, message):
    with pytest.raises(TrackSetError) as info:
        track_loaders(spec)
    assert str(info.value).startswith(message)


def test_an_empty_folder_is_refused(tmp_path):
    with pytest.raises(TrackSetError, match="holds no .yaml track files"):
        track_loaders(str(tmp_path))


def test_evaluate_on_a_set(run_dir):
    result = evaluate_on(run_dir, "generated:2:7", noise_seeds=3)
    assert result["tracks"] == 2 and len(result["per_track"]) == 6
    assert [r["noise_seed"] for r in result["per_track"]] == [0, 1, 2, 0, 1, 2]
    rate = sum(r["success"] for r in result["per_track"]) / 6
    assert result["success_rate"] == pytest.approx(rate)
    assert all(0.0 <= r["progress_fraction"] <= 1.0 for r in result["per_track"])


def test_one_draw_on_the_trained_track_is_the_single_evaluation(run_dir, capsys):
    assert main(["evaluate", str(run_dir), "--json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert main(["evaluate", str(run_dir), "--tracks", "map1", "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["per_track"]
    assert row == {
        "track": "map1",
        "noise_seed": None,
        "success": single["success"],
        "progress_fraction": single["progress_fraction"],
        "ticks": single["ticks"],
    }


def test_track_and_tracks_together_are_refused(run_dir, capsys):
    assert main(["evaluate", str(run_dir), "--track", "map1", "--tracks", "map2"]) == 2
    assert "give --track or --tracks, not both" in capsys.readouterr().err


def test_a_set_the_generator_cannot_lay_out_is_one_line(run_dir, capsys):
    assert main(["evaluate", str(run_dir), "--tracks", "generated:1,branches=50"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "symnav: tracks: generated-4294967296+branches=50: no valid track found for seed "
        "4294967296 on a 14 x 9 lattice with these options after 1000 layouts\n"
    )
