"""Flags and API keywords reach the config as typed overrides, not text, and their errors
name what the user gave: the flag, the keyword, the `--set` item."""

from __future__ import annotations

import pytest

from symnav.app import api
from symnav.app.cli.main import main
from symnav.app.setup.config import ConfigError, Override, load_config, with_overrides


@pytest.fixture(autouse=True)
def _empty_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["--track", ""], "symnav: train: --track: expected a non-empty string (got '')"),
        (["--tracks", ""], "symnav: train: --tracks: expected a non-empty string (got '')"),
        (
            ["--track", "map1", "--tracks", ""],
            "symnav: train: --track/--tracks: expected a non-empty string (got '')",
        ),
        (["--workers", "2000"], "symnav: train: --workers: must be <= 1024 (got 2000)"),
        (
            ["--set", "run.workers=2000"],
            "--set run.workers=2000: run.workers: must be <= 1024 (got 2000)",
        ),
    ],
)
def test_a_bad_flag_value_names_the_flag(argv, line, capsys):
    assert main(["train", *argv]) == 2
    assert capsys.readouterr().err.strip() == line


def test_a_track_name_is_taken_as_given_not_as_yaml():
    # As text, `track.name=yes` would read as the boolean true; typed, it is the string.
    config = load_config(None, [Override("track", "name", "yes", "--track")])
    assert config.track.name == "yes"
    assert load_config(None, [Override("track", "names", ["a", "b"], "--tracks")]).track.names == (
        "a",
        "b",
    )


def test_with_overrides_checks_each_value_and_the_whole():
    config = load_config()
    changed = with_overrides(config, [Override("ga", "population", 12, "x")])
    assert changed.ga.population == 12 and changed.network == config.network
    with pytest.raises(ConfigError) as err:
        with_overrides(config, [Override("ga", "population", "many", "train(x=...)")])
    assert str(err.value) == "train(x=...): ga.population: expected a whole number (got 'many')"
    with pytest.raises(ConfigError) as err:  # a rule between fields, judged by the domain
        with_overrides(config, [Override("ga", "gene_high", -5.0, "k")])
    assert str(err.value) == "k: ga.gene_high: must be > gene_low = -1.0 (got -5.0)"


def test_api_train_names_the_keyword(tmp_path):
    with pytest.raises(ConfigError) as err:
        api.train(api.load_config(), api.load_track("map1"), generations=0, out=tmp_path / "r")
    assert str(err.value) == "train(generations=...): run.generations: must be >= 1 (got 0)"
    assert not (tmp_path / "r").exists()  # refused before any folder is made
