"""--resume and --out never lose or mix what a folder holds: each refusal names the file and
leaves every file as it was; a finished run whose recording was cut short is recorded."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from symnav.app.cli.main import main
from symnav.app.setup.config import dumps_config, load_config


@pytest.fixture(scope="module")
def finished(tmp_path_factory, train_tiny_run) -> Path:
    """A tiny finished run (2 generations, no recording); tests copy it before changing it."""
    return train_tiny_run(tmp_path_factory.mktemp("run") / "run")


def _copy(run: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    shutil.copytree(run, folder)
    return folder


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _resume(folder: Path, *extra: str) -> int:
    return main(["train", "--resume", str(folder), "-q", *extra])


def test_a_folder_with_a_users_config_is_not_a_run(tmp_path, capsys):
    folder = tmp_path / "experiment"
    folder.mkdir()
    (folder / "config.yaml").write_text(dumps_config(load_config()), encoding="utf-8")
    (folder / "history.csv").write_text("my notes\n", encoding="utf-8")
    before = _snapshot(folder)
    assert _resume(folder) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"symnav: train: {folder} holds no symnav run to resume: no checkpoint")
    assert _snapshot(folder) == before


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "history.csv: is empty; expected the header line generation,best_fitness,"),
        (
            b"generation,best_fitness,mean_fitness,median_fitness,best_progress,success,seconds\n",
            "history.csv: holds no generation, the checkpoint is at generation 2",
        ),
        (b"generation,best\x00_fitness\n", "history.csv:1:16: contains a NUL byte"),
    ],
    ids=["empty", "header only", "NUL"],
)
def test_a_damaged_history_is_refused_and_kept(finished, tmp_path, capsys, content, message):
    folder = _copy(finished, tmp_path)
    (folder / "history.csv").write_bytes(content)
    before = _snapshot(folder)
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert message in capsys.readouterr().err
    assert _snapshot(folder) == before


def test_a_duplicated_history_row_is_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    lines = (folder / "history.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    (folder / "history.csv").write_text("".join([*lines[:2], lines[1], *lines[2:]]))
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert "history.csv:3:1: generation: " in capsys.readouterr().err


def test_a_config_changed_since_the_checkpoint_is_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    config = folder / "config.yaml"
    config.write_text(config.read_text().replace("name: map1", "name: map2"))
    before = _snapshot(folder)
    assert _resume(folder, "--set", "run.generations=3") == 2
    err = capsys.readouterr().err
    assert (
        "config.yaml has changed since the checkpoint: track.name was 'map1', is now 'map2'" in err
    )
    assert _snapshot(folder) == before


def test_a_population_changed_since_the_checkpoint_is_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    config = folder / "config.yaml"
    config.write_text(config.read_text().replace("population: 12", "population: 20"))
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert "checkpoint.npz: holds a population of 12 x " in capsys.readouterr().err


def test_a_truncated_checkpoint_is_refused_and_kept(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    data = (folder / "checkpoint.npz").read_bytes()
    (folder / "checkpoint.npz").write_bytes(data[: len(data) // 2])
    before = _snapshot(folder)
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert f"{folder / 'checkpoint.npz'}: damaged" in capsys.readouterr().err
    assert _snapshot(folder) == before


def test_resume_removes_what_a_killed_process_left_and_continues(finished, tmp_path):
    folder = _copy(finished, tmp_path)
    (folder / ".checkpoint.npz.x1y2.tmp").write_bytes(b"half")
    (folder / ".best.mp4.abc.partial").write_bytes(b"half")
    assert _resume(folder, "--set", "run.generations=3") == 0
    names = sorted(p.name for p in folder.iterdir())
    assert not [n for n in names if n.endswith((".tmp", ".partial"))]
    assert ".symnav.lock" not in names  # released at the end
    assert (folder / "history.csv").read_text().count("\n") == 4  # header + 3 generations


@contextlib.contextmanager
def _locked_by_another_process(folder: Path):
    """A child process holding the run lock of `folder` for the block."""
    code = (
        "import sys, time; from symnav.app.runs.run_lock import RunLock; "
        "RunLock(sys.argv[1]).acquire(); print('locked', flush=True); time.sleep(60)"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(folder)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout.readline().strip() == "locked"
        yield child.pid
    finally:
        child.kill()
        child.wait()


def test_a_locked_folder_is_refused_for_resume_and_for_out(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    with _locked_by_another_process(folder) as pid:
        before = _snapshot(folder)
        assert _resume(folder, "--set", "run.generations=3") == 2
        err = capsys.readouterr().err
        assert f"{folder} is in use by another symnav process (pid {pid} on " in err
        assert _snapshot(folder) == before
    assert _resume(folder, "--set", "run.generations=3") == 0  # a killed owner's lock is taken
    empty = tmp_path / "empty"
    empty.mkdir()
    with _locked_by_another_process(empty):
        assert main(["train", "--out", str(empty), "-q", "--no-record", "--generations", "1"]) == 2
        assert "is in use by another symnav process" in capsys.readouterr().err
        assert [p.name for p in empty.iterdir()] == [".symnav.lock"]


def test_out_never_replaces_a_users_file(tmp_path, capsys):
    mine = tmp_path / "notes.txt"
    mine.write_text("keep me")
    assert main(["train", "--out", str(mine), "-q", "--no-record", "--generations", "1"]) == 2
    assert capsys.readouterr().err == (
        f"symnav: train: {mine} is a file, not a folder; give a new folder's name\n"
    )
    assert mine.read_text() == "keep me"


def test_resume_records_a_finished_run_whose_recording_is_missing(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    assert not (folder / "best.mp4").exists()
    assert _resume(folder, "--set", "run.record=true") == 0
    assert (folder / "best.mp4").stat().st_size > 0
    assert all((folder / n).is_file() for n in ("fitness.png", "trajectory.png", "steering.png"))
    capsys.readouterr()
    before = _snapshot(folder)
    assert _resume(folder, "--set", "run.record=true") == 0  # now complete: nothing to redo
    assert _snapshot(folder) == before


def test_a_lock_file_that_is_a_link_is_never_written_through(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me")
    (folder / ".symnav.lock").symlink_to(victim)
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert "is a symbolic link; a lock file must be a plain file" in capsys.readouterr().err
    assert victim.read_text() == "keep me" and (folder / ".symnav.lock").is_symlink()


@pytest.mark.parametrize("kind", ["folder", "fifo", "dangling link"])
def test_a_checkpoint_that_is_no_file_is_refused_not_restarted(finished, tmp_path, capsys, kind):
    folder = _copy(finished, tmp_path)
    checkpoint = folder / "checkpoint.npz"
    checkpoint.unlink()
    if kind == "folder":
        checkpoint.mkdir()
    elif kind == "fifo":
        os.mkfifo(checkpoint)
    else:
        checkpoint.symlink_to(tmp_path / "nowhere")
    before = _snapshot(folder)
    assert _resume(folder, "--set", "run.generations=3") == 2
    assert f"{checkpoint}: " in capsys.readouterr().err
    assert _snapshot(folder) == before
