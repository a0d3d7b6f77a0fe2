"""Shipped configs (`--config all-terrain`), the shipped track set `hand`, and suites that
start every run from a config."""

from __future__ import annotations

import pytest

from symnav.app.cli.arguments import CONFIG_HELP
from symnav.app.cli.main import main
from symnav.app.experiments.suite import SuiteError
from symnav.app.experiments.suite_file import parse_suite
from symnav.app.setup.config import builtin_configs, load_config
from symnav.app.setup.track_sets import track_loaders
from symnav.tracks import builtin
from symnav.tracks.model import CarFootprint


def test_every_shipped_config_loads_and_is_named_in_the_help():
    assert builtin_configs() == ["all-terrain"]
    for name in builtin_configs():
        assert name in CONFIG_HELP
        load_config(name)
    config = load_config("all-terrain", ["run.generations=3"])
    assert config.sensor.goal_bearing and config.sensor.bearing == "route"
    assert config.run.generations == 3 and config.track.resample_every > 0


def test_a_file_of_that_name_in_the_working_folder_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "all-terrain").write_text("ga:\n  population: 12\n")
    assert load_config("all-terrain").ga.population == 12


def test_a_config_path_of_the_wrong_type_is_a_type_error():
    with pytest.raises(TypeError, match="path must be a str or a Path"):
        load_config(5)


def test_an_unknown_config_name_is_a_missing_file(capsys):
    assert main(["config", "show", "--config", "no-such-config"]) == 2
    assert "no-such-config" in capsys.readouterr().err


def test_the_hand_set_is_shipped_and_every_track_loads():
    assert "hand" in builtin.set_names()
    loaders = track_loaders("hand")
    assert len(loaders) == 12
    for _, load in loaders:
        track = load(CarFootprint())
        assert track.name in {"hook-1", "hook-2", "stairs-1", "stairs-2", "spiral-1",
                              "spiral-2", "junction-1", "junction-2", "junction-3",
                              "zigzag-1", "mixed-1", "wide-1"}  # fmt: skip


SUITE = """\
suite: based
seeds: 1
generations: 2
config: all-terrain
experiments:
  - id: e
    title: one
    kinds: [symmetric]
    settings: [{name: s, set: [ga.population=10]}]
    claims: []
"""


def test_a_suite_config_is_where_every_run_starts():
    suite = parse_suite(SUITE, "based.yaml")
    (spec,) = suite.runs()
    config = spec.load()
    assert config.sensor.bearing == "route" and config.ga.population == 10
    assert config.run.generations == 2


def test_a_suite_config_that_cannot_be_read_names_the_field():
    with pytest.raises(SuiteError, match=r"config: expected a shipped config's name: "
                       r"all-terrain \(got 'no-such.yaml'\)"):  # fmt: skip
        parse_suite(SUITE.replace("config: all-terrain", "config: no-such.yaml"), "based.yaml")
    # Checked against the config: its generated sets allow resampling, the defaults' none.
    resampled = SUITE.replace("set: [ga.population=10]", "set: [track.resample_every=3]")
    parse_suite(resampled, "based.yaml")
    with pytest.raises(SuiteError, match="resample_every"):
        parse_suite(resampled.replace("config: all-terrain\n", ""), "based.yaml")


def test_a_suite_with_a_config_takes_its_generation_limit():
    suite = parse_suite(SUITE.replace("generations: 2\n", ""), "based.yaml")
    assert suite.generations == load_config("all-terrain").run.generations
    with pytest.raises(SuiteError, match=r"generations: missing \(required without a config:"):
        parse_suite(SUITE.replace("generations: 2\n", "").replace("config: all-terrain\n", ""),
                    "based.yaml")  # fmt: skip


def test_the_all_terrain_suite_is_the_config_on_three_seeds():
    from symnav.app.experiments.suite_file import load_suite

    suite = load_suite("all-terrain")
    assert suite.config == "all-terrain" and suite.seeds == (0, 1, 2)
    (spec,) = [s for s in suite.runs() if s.seed == 0]
    trained = spec.load()
    shipped = load_config("all-terrain")
    assert trained.track == shipped.track and trained.sensor == shipped.sensor
    assert trained.ga == shipped.ga and trained.run.generations == shipped.run.generations


def test_a_config_path_with_a_folder_part_is_never_the_shipped_one(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["config", "show", "--config", "./all-terrain"]) == 2
    assert "all-terrain" in capsys.readouterr().err
