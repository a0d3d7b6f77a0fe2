"""Every command that takes a track says plainly when the name is no track at all."""

from __future__ import annotations

import pytest

from symnav.app.cli.main import main


@pytest.fixture(autouse=True)
def _empty_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def test_validate_misspelt_name(capsys):
    assert main(["tracks", "validate", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("symnav: no built-in track or file named 'nope' (built-ins: map1, ")
    assert err.endswith("map9, map10, map10-tight)") and "\n" not in err


def test_validate_missing_file(capsys):
    assert main(["tracks", "validate", "nope.yaml"]) == 2
    assert capsys.readouterr().err.strip() == ("nope.yaml: cannot read: the file does not exist")


def test_show_misspelt_name(tmp_path, capsys):
    assert main(["tracks", "show", "mapp6", "-o", str(tmp_path / "t.png")]) == 2
    assert capsys.readouterr().err.startswith("symnav: no built-in track or file named 'mapp6'")


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--track", "map66", "-q", "--generations", "1"],
        ["train", "--tracks", "map66", "-q", "--generations", "1"],
        ["compare", "--track", "map66", "--seeds", "1", "-q"],
        ["sense", "map66", "--x", "60", "--y", "60", "--heading", "0"],
        ["tracks", "validate", "map66"],
    ],
)
def test_a_misspelt_name_names_the_closest_built_in_in_every_command(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "no built-in track or file named 'map66'; did you mean map6? (built-ins: map1, " in err
    assert "\n" not in err


def test_noise_seeds_without_a_set_is_refused(capsys):
    assert main(["evaluate", "no-run", "--noise-seeds", "3"]) == 2
    assert "--noise-seeds draws on a set: give --tracks" in capsys.readouterr().err


@pytest.mark.parametrize("how", [["--track"], ["--set"]])
def test_train_names_the_key_of_a_track_that_is_no_track_file(tmp_path, capsys, how):
    """As track.names' errors do: `track.name: PATH: why`."""
    given = [*how, str(tmp_path) if how == ["--track"] else f"track.name={tmp_path}"]
    assert main(["train", *given, "-q", "--generations", "1", "--no-record"]) == 2
    err = capsys.readouterr().err
    assert err == f"symnav: train: track.name: {tmp_path}: is a folder, not a file\n"
