"""Atomic writes: content, the mode open() would give, and the fallback without os.fchmod;
the target checks (device, FIFO, folder, links, missing parent), kept permissions, failures
that leave no temporary file, and the pending and leftover temporaries."""

from __future__ import annotations

import errno
import io
import os
import stat
from pathlib import Path

import pytest

from symnav.tracks.infra import atomic_file
from symnav.tracks.infra.atomic_file import (
    OutputPathError,
    WriteError,
    check_target,
    commit,
    discard,
    leftover_temporaries,
    open_temporary,
    remove_pending,
    temporary_beside,
    write_bytes_atomic,
    write_text_atomic,
)

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX file kinds and links")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_writes_and_replaces(tmp_path):
    path = tmp_path / "a.txt"
    write_text_atomic(path, "one")
    write_text_atomic(path, "two\u00e9")
    assert path.read_text(encoding="utf-8") == "two\u00e9"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]  # no temporary left


@pytest.mark.skipif(os.name != "posix", reason="permission bits are POSIX")
def test_mode_is_what_open_would_give(tmp_path):
    path = tmp_path / "a.bin"
    write_bytes_atomic(path, b"x")
    assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()


def test_without_fchmod_the_mode_is_set_by_name(tmp_path, monkeypatch):
    """Windows has no os.fchmod: the temporary file gets its mode through os.chmod."""
    calls: list[tuple[str, int]] = []
    chmod = os.chmod

    def spy(path, mode, *args, **kwargs):
        calls.append((os.path.basename(path), mode))
        chmod(path, mode, *args, **kwargs)

    monkeypatch.delattr(atomic_file.os, "fchmod", raising=False)
    monkeypatch.setattr(atomic_file.os, "chmod", spy)
    path = tmp_path / "b.txt"
    write_text_atomic(path, "hello")
    assert path.read_text(encoding="utf-8") == "hello"
    assert len(calls) == 1 and calls[0][0].startswith(".b.txt.") and calls[0][0].endswith(".tmp")
    assert calls[0][1] == 0o666 & ~_umask()
    if os.name == "posix":
        assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()


def test_failed_write_leaves_no_temporary(tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic_file.os, "fsync", fail)
    path = tmp_path / "c.txt"
    with pytest.raises(OSError, match="No space"):
        write_text_atomic(path, "x")
    assert list(tmp_path.iterdir()) == []


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --- targets that are refused --------------------------------------------------------------------


@posix_only
def test_a_fifo_target_is_refused_and_stays_a_fifo(tmp_path):
    fifo = tmp_path / "out.yaml"
    os.mkfifo(fifo)
    message = f"{fifo} is a FIFO (named pipe); refusing to replace it with a file"
    with pytest.raises(OutputPathError) as info:
        check_target(fifo)
    assert str(info.value) == message
    for write in (write_text_atomic, write_bytes_atomic):
        with pytest.raises(OutputPathError) as info:
            write(fifo, "x" if write is write_text_atomic else b"x")
        assert str(info.value) == message
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert _names(tmp_path) == ["out.yaml"]  # no temporary left


@posix_only
def test_a_character_device_target_is_refused(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mknod of a device needs root")
    device = tmp_path / "out.mp4"
    try:
        os.mknod(device, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # a second /dev/null
    except PermissionError:
        pytest.skip("this container may not make devices")
    with pytest.raises(OutputPathError) as info:
        write_bytes_atomic(device, b"x")
    assert str(info.value) == f"{device} is a character device; refusing to replace it with a file"
    assert stat.S_ISCHR(os.lstat(device).st_mode)
    assert _names(tmp_path) == ["out.mp4"]


def test_a_folder_target_is_refused(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "keep.txt").write_text("kept", encoding="utf-8")
    with pytest.raises(OutputPathError) as info:
        write_text_atomic(folder, "x")
    assert str(info.value) == f"{folder} is a folder; give a file name"
    assert isinstance(info.value, ValueError)
    assert folder.is_dir() and (folder / "keep.txt").read_text(encoding="utf-8") == "kept"
    assert _names(tmp_path) == ["run"] and _names(folder) == ["keep.txt"]


@posix_only
def test_a_symbolic_link_to_a_folder_is_refused(tmp_path):
    (tmp_path / "run").mkdir()
    os.symlink("run", tmp_path / "link")
    with pytest.raises(OutputPathError) as info:
        write_text_atomic(tmp_path / "link", "x")
    assert str(info.value) == f"{tmp_path / 'link'} is a folder; give a file name"
    assert os.path.islink(tmp_path / "link") and _names(tmp_path / "run") == []


@posix_only
def test_a_dangling_symbolic_link_is_refused(tmp_path):
    link = tmp_path / "best.yaml"
    os.symlink("gone/best.yaml", link)
    pointed = Path(os.path.realpath(link))
    with pytest.raises(OutputPathError) as info:
        write_text_atomic(link, "x")
    assert str(info.value) == f"{link} is a symbolic link to {pointed}, which does not exist"
    assert os.path.islink(link) and os.readlink(link) == "gone/best.yaml"
    assert not (tmp_path / "gone").exists()
    assert _names(tmp_path) == ["best.yaml"]


@posix_only
def test_a_symbolic_link_loop_is_an_output_path_error(tmp_path):
    loop = tmp_path / "loop.yaml"
    os.symlink("loop.yaml", loop)
    with pytest.raises(OutputPathError):
        write_text_atomic(loop, "x")


@posix_only
def test_a_file_with_two_hard_links_is_refused(tmp_path):
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_text("shared", encoding="utf-8")
    os.link(first, second)
    for name in (first, second):
        with pytest.raises(OutputPathError) as info:
            write_text_atomic(name, "new")
        assert str(info.value) == (
            f"{name} has 2 hard links; replacing it would break them "
            "(remove it first, or write elsewhere)"
        )
    assert first.read_text(encoding="utf-8") == second.read_text(encoding="utf-8") == "shared"
    assert os.stat(first).st_ino == os.stat(second).st_ino
    assert _names(tmp_path) == ["a.yaml", "b.yaml"]


def test_a_missing_parent_folder(tmp_path):
    for path, parent in [
        (tmp_path / "nodir" / "out.txt", tmp_path / "nodir"),
        (tmp_path / "nodir" / "deeper" / "out.txt", tmp_path / "nodir" / "deeper"),
    ]:
        with pytest.raises(OutputPathError) as info:
            write_text_atomic(path, "x")
        assert str(info.value) == f"cannot write {path}: folder {parent} does not exist"
    assert _names(tmp_path) == []  # no folder made


def test_a_parent_that_is_a_file_is_refused_and_kept(tmp_path):
    parent = tmp_path / "f.txt"
    parent.write_text("old", encoding="utf-8")
    with pytest.raises((OutputPathError, WriteError)):
        write_text_atomic(parent / "out.txt", "x")
    assert parent.read_text(encoding="utf-8") == "old"
    assert _names(tmp_path) == ["f.txt"]


def test_a_parent_that_is_a_file_is_an_output_path_error(tmp_path):
    parent = tmp_path / "f.txt"
    parent.write_text("old", encoding="utf-8")
    with pytest.raises(OutputPathError) as info:
        write_text_atomic(parent / "out.txt", "x")
    assert str(info.value) == f"cannot write {parent / 'out.txt'}: {parent} is not a folder"


class _FullDisk(io.RawIOBase):
    """A file on a full disk: every write fails, as ENOSPC does."""

    def __init__(self, fd: int):
        self.fd = fd

    def writable(self) -> bool:
        return True

    def write(self, data) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    def close(self) -> None:
        if not self.closed:
            os.close(self.fd)
        super().close()


def test_a_full_disk_names_the_file_and_leaves_nothing(tmp_path, monkeypatch):
    """The write fails, and so does the close's flush of the same buffer: the error is the
    first, naming the file asked for, and the temporary file is gone."""
    monkeypatch.setattr(atomic_file.os, "fdopen", lambda fd, mode: io.BufferedWriter(_FullDisk(fd)))
    path = tmp_path / "out.txt"
    for data in ("x", "x" * 100_000):  # buffered until the flush, and written at once
        with pytest.raises(WriteError) as info:
            write_text_atomic(path, data)
        assert str(info.value) == f"cannot write {path}: No space left on device"
        assert _names(tmp_path) == []


def test_check_target_names_the_file_to_write(tmp_path):
    new = tmp_path / "new.yaml"
    assert check_target(new) == new
    assert not new.exists()
    (tmp_path / "old.yaml").write_text("x", encoding="utf-8")
    assert check_target(tmp_path / "old.yaml") == tmp_path / "old.yaml"


# --- what a write keeps --------------------------------------------------------------------------


@posix_only
def test_a_symbolic_link_stays_a_link_and_its_file_is_replaced(tmp_path):
    store, run = tmp_path / "store", tmp_path / "run"
    store.mkdir()
    run.mkdir()
    real = store / "best.yaml"
    real.write_text("old", encoding="utf-8")
    real.chmod(0o640)
    link = run / "best.yaml"
    os.symlink(real, link)
    assert check_target(link) == Path(os.path.realpath(real))
    write_text_atomic(link, "new")
    assert os.path.islink(link) and os.readlink(link) == str(real)
    assert real.read_text(encoding="utf-8") == "new"
    assert not real.is_symlink()
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    assert _names(store) == ["best.yaml"] and _names(run) == ["best.yaml"]


@posix_only
@pytest.mark.parametrize("mode", [0o600, 0o640, 0o755, 0o444])
def test_an_existing_file_keeps_its_mode(tmp_path, mode):
    path = tmp_path / "secret.yaml"
    path.write_text("old", encoding="utf-8")
    path.chmod(mode)
    write_text_atomic(path, "new")
    assert path.read_text(encoding="utf-8") == "new"
    assert stat.S_IMODE(path.stat().st_mode) == mode
    path.chmod(0o600)


@posix_only
def test_a_new_file_gets_the_mode_open_would_give(tmp_path):
    path = tmp_path / "new.yaml"
    write_text_atomic(path, "x")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~_umask()
    # A rewrite keeps it.
    write_text_atomic(path, "y")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~_umask()


def test_bytes_round_trip_of_every_byte(tmp_path):
    data = bytes(range(256)) * 3
    path = tmp_path / "data.bin"
    write_bytes_atomic(path, data)
    assert path.read_bytes() == data
    write_bytes_atomic(path, b"")
    assert path.read_bytes() == b""


# --- failures leave the old file and no temporary ------------------------------------------------


def test_a_full_disk_is_a_write_error_and_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "best.yaml"
    path.write_text("old", encoding="utf-8")

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic_file.os, "fsync", full)
    with pytest.raises(WriteError) as info:
        write_text_atomic(path, "new content")
    assert str(info.value) == f"cannot write {path}: No space left on device"
    assert isinstance(info.value, OSError) and info.value.errno == 28
    assert path.read_text(encoding="utf-8") == "old"
    assert _names(tmp_path) == ["best.yaml"]
    assert leftover_temporaries(tmp_path) == []


def test_a_failed_rename_is_a_write_error_and_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "best.yaml"
    path.write_text("old", encoding="utf-8")

    def cross_device(*args, **kwargs):
        raise OSError(18, "Invalid cross-device link")

    monkeypatch.setattr(atomic_file.os, "replace", cross_device)
    with pytest.raises(WriteError) as info:
        write_text_atomic(path, "new")
    assert str(info.value) == f"cannot write {path}: Invalid cross-device link"
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == "old"
    assert _names(tmp_path) == ["best.yaml"]


def test_a_failure_inside_the_block_deletes_the_temporary(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text("old", encoding="utf-8")
    seen: list[Path] = []
    with pytest.raises(KeyboardInterrupt):
        with temporary_beside(path) as (fh, tmp):
            fh.write(b"half")
            fh.flush()
            seen.append(tmp)
            assert leftover_temporaries(tmp_path) == [tmp]
            raise KeyboardInterrupt  # a signal in the middle of a write
    assert not seen[0].exists()
    assert path.read_text(encoding="utf-8") == "old"
    assert _names(tmp_path) == ["best.yaml"]
    assert remove_pending() == []  # and it is no longer pending


def test_temporary_beside_and_commit(tmp_path):
    path = tmp_path / "best.mp4"
    path.write_bytes(b"old")
    with temporary_beside(path, suffix=".partial") as (fh, tmp):
        assert tmp.parent == tmp_path
        assert tmp.name.startswith(".best.mp4.") and tmp.name.endswith(".partial")
        assert leftover_temporaries(tmp_path) == [tmp]
        assert path.read_bytes() == b"old"  # a reader still sees the old content
        fh.write(b"new video")
        fh.close()
        commit(tmp, path)
    assert path.read_bytes() == b"new video"
    assert _names(tmp_path) == ["best.mp4"]
    assert remove_pending() == []


@posix_only
def test_commit_rechecks_the_target(tmp_path):
    """The target became a folder while the content was made: the rename is refused."""
    path = tmp_path / "best.yaml"
    with pytest.raises(OutputPathError):
        with temporary_beside(path) as (fh, tmp):
            fh.close()
            path.mkdir()
            commit(tmp, path)
    assert path.is_dir() and _names(tmp_path) == ["best.yaml"]


# --- pending and leftover temporaries ------------------------------------------------------------


def test_remove_pending_deletes_a_temporary_file_and_returns_its_name(tmp_path):
    fd, partial = open_temporary(tmp_path / "best.mp4", ".partial")
    os.write(fd, b"frames")
    os.close(fd)
    assert remove_pending() == [str(partial)]
    assert not partial.exists()
    assert remove_pending() == []  # forgotten once removed


def test_remove_pending_skips_what_was_committed_or_discarded(tmp_path):
    fd, kept = open_temporary(tmp_path / "best.yaml")
    os.write(fd, b"done")
    os.close(fd)
    commit(kept, tmp_path / "best.yaml")  # its writer finished with it
    fd, dropped = open_temporary(tmp_path / "history.csv")
    os.close(fd)
    discard(dropped)
    assert remove_pending() == []
    assert (tmp_path / "best.yaml").read_bytes() == b"done" and not dropped.exists()


def test_remove_pending_during_a_write(tmp_path):
    """A hard stop while the content is made: the temporary file goes, the old file stays."""
    path = tmp_path / "best.yaml"
    path.write_text("old", encoding="utf-8")
    with pytest.raises(SystemExit):
        with temporary_beside(path) as (fh, tmp):
            fh.close()
            assert remove_pending() == [str(tmp)]
            assert not tmp.exists()
            raise SystemExit(130)
    assert path.read_text(encoding="utf-8") == "old"
    assert _names(tmp_path) == ["best.yaml"]


def test_leftover_temporaries(tmp_path):
    for name in (".best.mp4.abc.partial", ".checkpoint.npz.x.tmp", "notes.tmp", ".hidden",
                 "best.mp4", "run.partial"):  # fmt: skip
        (tmp_path / name).write_bytes(b"x")
    (tmp_path / ".folder.x.tmp").mkdir()  # not a file
    assert leftover_temporaries(tmp_path) == [
        tmp_path / ".best.mp4.abc.partial",
        tmp_path / ".checkpoint.npz.x.tmp",
    ]
    assert leftover_temporaries(str(tmp_path)) == leftover_temporaries(tmp_path)


def test_leftover_temporaries_of_what_is_not_a_folder(tmp_path):
    assert leftover_temporaries(tmp_path / "missing") == []
    (tmp_path / "file").write_bytes(b"x")
    assert leftover_temporaries(tmp_path / "file") == []


class _Stop(KeyboardInterrupt):
    """What tracks/infra/signals.py raises for a first SIGTERM: at any Python instruction."""


def _stopping_at(k: int):
    """A tracer that raises _Stop at the k-th line run by any Python code from now on."""
    seen = [0]

    def trace(frame, event, arg):
        if event == "line":
            seen[0] += 1
            if seen[0] == k:
                raise _Stop
        return trace

    return trace, seen


def test_a_stop_at_any_line_of_a_write_leaves_nothing_after_remove_pending(tmp_path):
    """A signal's exception can come between any two lines, the standard library's included:
    whatever a write left behind, the pending list knows (the CLI removes it when a command
    ends), and the target holds the old content or the new, never a half."""
    import faulthandler
    import gc
    import sys

    faulthandler.dump_traceback_later(120, exit=True)  # a write that deadlocks fails, not hangs
    gc.collect()  # the lines counted are the write's: no finalizer of an earlier test's objects
    gc.disable()  # (pymunk's, say) runs inside it, where a stop is unraisable, not raised
    try:
        target = tmp_path / "history.csv"
        target.write_text("old\n", encoding="utf-8")
        k, stops = 0, 0
        while True:
            k += 1
            trace, seen = _stopping_at(k)
            sys.settrace(trace)
            try:
                write_text_atomic(target, "new\n")
            except _Stop:
                stops += 1
            finally:
                sys.settrace(None)
            atomic_file.remove_pending()
            assert sorted(p.name for p in tmp_path.iterdir()) == ["history.csv"], k
            assert target.read_text(encoding="utf-8") in ("old\n", "new\n")
            if seen[0] < k:  # the write ran to its end without reaching line k
                break
            target.write_text("old\n", encoding="utf-8")
    finally:
        gc.enable()
        faulthandler.cancel_dump_traceback_later()
    assert stops == k - 1 and stops > 30  # every line of the write was a stopping point
