"""symnav plot: the three PNGs of a tiny run (test_light_imports: importing it stays light)."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest

from symnav.app.cli.main import main
from symnav.app.media.plots import fitness_figure, plot_held_out, plot_run
from symnav.app.replay.controller import ControllerError
from symnav.app.runs.history import HistoryRow, read_history, write_history
from symnav.app.runs.run_folder import RunFileError
from symnav.tracks.model import ParamError

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, train_tiny_run) -> Path:
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run", track="map6")


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_plot_run_writes_the_three_pictures(run_dir):
    written = plot_run(run_dir)
    assert [p.name for p in written] == ["fitness.png", "trajectory.png", "steering.png"]
    for path in written:
        assert path.parent == run_dir
        width, height = _png_size(path)
        assert width > 300 and height > 200
    width, height = _png_size(run_dir / "trajectory.png")
    assert 1.1 < width / height < 1.8  # map6 is 1160 x 760 px: the figure keeps its shape
    assert not list(run_dir.glob(".*.tmp"))


def test_without_best_yaml_only_fitness_is_drawn(run_dir, tmp_path):
    folder = tmp_path / "partial"
    folder.mkdir()
    shutil.copy(run_dir / "history.csv", folder)
    assert [p.name for p in plot_run(folder)] == ["fitness.png"]


def test_first_success_is_marked():
    rows = [
        HistoryRow(g, 10.0 * g, 5.0 * g, 4.0 * g, 0.3 * g, g >= 3, 0.1) for g in range(1, 5)
    ] + [HistoryRow(5, float("-inf"), float("nan"), 0.0, 0.0, False, 0.1)]
    ax = fitness_figure(rows).axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert "first success (generation 3)" in labels
    assert "no success" in fitness_figure(rows[:2]).axes[0].get_title()


def test_errors_for_folders_that_are_not_runs(tmp_path):
    with pytest.raises(ControllerError, match="no history.csv"):
        plot_run(tmp_path)
    write_history(tmp_path / "history.csv", [])
    (tmp_path / "best.yaml").write_text("genes: [1]\n", encoding="utf-8")
    with pytest.raises(RunFileError, match=r"best.yaml:1:1: format: missing \(required: "):
        plot_run(tmp_path)


def test_cli_plot(run_dir, tmp_path, capsys):
    assert main(["plot", str(run_dir)]) == 0
    assert capsys.readouterr().err.count("wrote") == 3
    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert main(["plot", str(tmp_path)]) == 2
    assert "no history.csv" in capsys.readouterr().err


def test_plot_of_a_held_out_set_draws_one_panel_a_track(run_dir, capsys):
    from matplotlib.image import imread

    assert main(["plot", str(run_dir), "--tracks", "generated:4:7"]) == 0
    out = run_dir / "held_out.png"
    assert capsys.readouterr().err == f"wrote {out}\n"
    assert imread(out).shape[0] > 100
    with pytest.raises(ParamError, match=r"^tracks: a grid draws at most 100 tracks"):
        plot_held_out(run_dir, "generated:101")


def test_the_fitness_of_a_set_run_is_labelled_a_fraction_of_the_best_possible(tmp_path):
    out = tmp_path / "run"
    args = ["train", "--track", "map1", "--track", "map2", "--generations", "1", "--workers",
            "1", "--set", "ga.population=10", "--no-record", "-q", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    plot_run(out)
    rows = read_history(out / "history.csv")
    assert fitness_figure(rows, on_set=True).axes[0].get_ylabel() == (
        "fitness / best possible, over the tracks [1]"
    )
    assert fitness_figure(rows).axes[0].get_ylabel() == "fitness [px²/tick]"
    assert (out / "fitness.png").is_file() and (out / "trajectory.png").is_file()


def test_generation_axes_tick_whole_numbers_only():
    from symnav.app.runs.history import HistoryRow

    rows = [HistoryRow(g, 10.0 * g, 5.0, 5.0, 0.5, g == 2, None, 100, 0.1) for g in (1, 2, 3)]
    ax = fitness_figure(rows).axes[0]
    ax.figure.canvas.draw()
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
