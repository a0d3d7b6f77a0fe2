"""A misspelt choice, suite, config or reading is answered with the closest valid one."""

from __future__ import annotations

import pytest

from symnav.app.cli.main import main
from symnav.tracks.infra.suggest import did_you_mean


def test_the_closest_choice_or_nothing():
    assert did_you_mean("lidr", ["basic", "lidar", "camera"]) == "; did you mean lidar?"
    assert did_you_mean("zzzz", ["basic", "lidar"]) == ""
    assert did_you_mean(5, ["basic"]) == ""
    assert did_you_mean("x", []) == ""


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["train", "--set", "sensor.model=lidr"],
         "--set sensor.model=lidr: sensor.model: must be one of basic, camera, lidar, radar_long, "
         "radar_medium (got 'lidr'); did you mean lidar?"),
        (["train", "--set", "ga.selection=tournment"],
         "--set ga.selection=tournment: ga.selection: must be one of tournament, top_random, "
         "elitism, roulette (got 'tournment'); did you mean tournament?"),
        (["train", "--config", "all-terain"],
         "all-terain: no shipped config or file named 'all-terain'; did you mean all-terrain? "
         "(shipped: all-terrain)"),
        (["reproduce", "--suite", "quik", "--out", "OUT"],
         "quik: no shipped suite or file named 'quik'; did you mean quick? (shipped: all-terrain, "
         "generalisation, paper, quick)"),
    ],
)  # fmt: skip
def test_a_misspelt_name_gets_the_closest_one(argv, line, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == line
    assert not (tmp_path / "OUT").exists() and not (tmp_path / "runs").exists()


def test_a_misspelt_reading_gets_the_closest_one(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["reproduce", "--suite", "quick", "--readings", "elitsm_fill", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(
        "readings: no reading 'elitsm_fill'; did you mean elitism_fill? (the suite has default, "
        "elitism_fill, or all)"
    )
    assert "\n" not in err and not out.exists()
