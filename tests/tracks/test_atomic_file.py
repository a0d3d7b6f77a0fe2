"""Atomic writes: content, the mode open() would give, and the fallback without os.fchmod."""

from __future__ import annotations

import os

import pytest

from symnav.tracks import atomic_file
from symnav.tracks.atomic_file import write_bytes_atomic, write_text_atomic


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
