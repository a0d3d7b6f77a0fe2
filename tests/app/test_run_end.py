"""A run's end drives its best once, from what the trainer holds, and that episode is the
one `symnav record RUN` and `symnav plot RUN` drive from the folder alone."""

from __future__ import annotations

import numpy as np

from symnav.agents.episode import Simulation
from symnav.app.cli.main import main
from symnav.app.media import plots
from symnav.app.replay import controller as controller_module
from symnav.app.replay.controller import load_controller, replay
from symnav.app.setup.config import load_config
from symnav.app.training import run_end
from symnav.app.training.reporter import Reporter
from symnav.app.training.train import Trainer

TINY = ["ga.population=12", "ga.tournament_size=3", "sensor.beams=7", "episode.max_ticks=150"]


def _trained(folder) -> Trainer:
    config = load_config(None, [*TINY, "track.name=map1", "run.seed=1", "run.generations=2",
                                "run.stop_on_success=false", "run.record=false",
                                "run.workers=1"])  # fmt: skip
    folder.mkdir()
    trainer = Trainer(config, None, folder, Reporter(quiet=True))
    assert trainer.run(None, []) == 0
    return trainer


def test_the_held_driver_is_the_one_best_yaml_reads_back(tmp_path):
    trainer = _trained(tmp_path / "run")
    held, read = trainer.best_driver, load_controller(tmp_path / "run")
    assert held is not None
    assert np.array_equal(held.genes, read.genes) and held.generation == read.generation
    assert held.noise.entropy == read.noise.entropy
    assert held.noise.spawn_key == read.noise.spawn_key
    setup, back = held.setup, read.setup
    assert (setup.vehicle, setup.sensor, setup.network, setup.episode, setup.backend) == (
        back.vehicle,
        back.sensor,
        back.network,
        back.episode,
        back.backend,
    )
    assert np.array_equal(setup.track.segments(), back.track.segments())
    one = replay(Simulation(held.setup, 1), held.genes, held.noise)
    other = replay(Simulation(read.setup, 1), read.genes, read.noise)
    assert np.array_equal(one.poses, other.poses) and np.array_equal(one.ranges, other.ranges)


def test_the_end_drives_once_and_matches_record_and_plot(tmp_path, monkeypatch):
    trainer = _trained(tmp_path / "run")
    driven = []
    real = controller_module.replay

    def counting(*args):
        driven.append(1)
        return real(*args)

    monkeypatch.setattr(run_end, "replay", counting)
    monkeypatch.setattr(plots, "replay", counting)
    folder = tmp_path / "run"
    status = run_end.record_run(
        folder, trainer.config.run, trainer.setup, trainer.best_driver, None, Reporter(True)
    )
    assert status == 0 and len(driven) == 1  # one episode for the film and the three plots
    held = trainer.best_driver
    episode = real(Simulation(held.setup, 1), held.genes, held.noise)
    plots.plot_run(folder, replayed=(held, episode))  # what the plots' process is given
    assert len(driven) == 1  # it drives nothing again
    made = {name: (folder / name).read_bytes() for name in ("best.mp4", "trajectory.png")}
    again = tmp_path / "again.mp4"
    assert main(["record", str(folder), "-o", str(again)]) == 0
    assert again.read_bytes() == made["best.mp4"]
    assert main(["plot", str(folder)]) == 0
    assert (folder / "trajectory.png").read_bytes() == made["trajectory.png"]


def test_a_plot_that_cannot_be_written_fails_the_recording_in_one_line(tmp_path, capsys):
    """The plots are drawn in a process of their own; what it raises reaches this one as
    the same one line, and the film is still made."""
    trainer = _trained(tmp_path / "run")
    folder = tmp_path / "run"
    (folder / "steering.png").mkdir()
    status = run_end.record_run(
        folder, trainer.config.run, trainer.setup, trainer.best_driver, None, Reporter(True)
    )
    err = capsys.readouterr().err
    assert status == 1
    assert err.startswith("symnav train: the run is complete but recording failed: ")
    assert "steering.png" in err and err.count("\n") == 1, err
    assert (folder / "best.mp4").stat().st_size > 0
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no temporary left


def test_a_plots_process_that_died_fails_the_recording_in_one_line(tmp_path, capsys, monkeypatch):
    trainer = _trained(tmp_path / "run")
    folder = tmp_path / "run"
    made = run_end._plotter

    def dead():
        pool = made()
        for process in list(pool._processes.values()):
            process.kill()
            process.join()
        return pool

    monkeypatch.setattr(run_end, "_plotter", dead)
    status = run_end.record_run(
        folder, trainer.config.run, trainer.setup, trainer.best_driver, None, Reporter(True)
    )
    assert status == 1
    assert capsys.readouterr().err == (
        "symnav train: the run is complete but recording failed: the plots' process died\n"
    )


def test_a_damaged_file_the_plots_read_is_its_own_one_line(tmp_path, capsys):
    """A SourceError raised in the plots' process (which cannot be pickled back) arrives as
    its own line, file and line included, not as a dead process."""
    trainer = _trained(tmp_path / "run")
    folder = tmp_path / "run"
    history = folder / "history.csv"
    history.write_text(history.read_text().replace(",", ";", 12), encoding="utf-8")
    status = run_end.record_run(
        folder, trainer.config.run, trainer.setup, trainer.best_driver, None, Reporter(True)
    )
    err = capsys.readouterr().err
    assert status == 1
    assert err.startswith("symnav train: the run is complete but recording failed: ")
    assert f"{history}:" in err and err.count("\n") == 1, err
