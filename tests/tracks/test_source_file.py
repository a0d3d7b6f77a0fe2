"""source_file: regular files only, a size cap, strict UTF-8, one-line located errors."""

from __future__ import annotations

import os
import socket
import stat
import threading
from pathlib import Path

import pytest

from symnav.tracks.infra import source_file
from symnav.tracks.infra.located_yaml import SourceError
from symnav.tracks.infra.source_file import decode_text, file_kind, read_bytes, read_text

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX file kinds")


class MyError(SourceError):
    """A caller's own error class (as track_file's TrackFormatError)."""


def raised(call, *args) -> SourceError:
    with pytest.raises(SourceError) as info:
        call(*args)
    return info.value


def one_line(error: Exception) -> bool:
    text = str(error)
    return len(text.splitlines()) == 1 and "\n" not in text and "\r" not in text


# --- regular files -------------------------------------------------------------------------------


def test_round_trip_of_a_regular_file(tmp_path):
    path = tmp_path / "a.yaml"
    text = "name: caf\u00e9\n  \u2192 \U0001f697\r\nlast line without newline"
    path.write_bytes(text.encode("utf-8"))
    assert read_bytes(path, 1000) == text.encode("utf-8")
    assert read_text(path, 1000) == text  # "\r\n" kept: no newline translation
    assert read_text(str(path), 1000) == text


def test_empty_file(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_bytes(b"")
    assert read_bytes(path, 0) == b""
    assert read_text(path, 10) == ""


def test_a_file_of_exactly_max_bytes_is_read(tmp_path):
    path = tmp_path / "a.txt"
    path.write_bytes(b"x" * 100)
    assert read_bytes(path, 100) == b"x" * 100


def test_a_file_larger_than_max_bytes(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(b"x" * 101)
    error = raised(read_bytes, path, 100)
    assert str(error) == f"{path}: is 101 bytes, more than the limit of 100"
    assert (error.source, error.line, error.column, error.path) == (str(path), 0, 0, ())
    assert error.message == "is 101 bytes, more than the limit of 100"
    assert str(raised(read_text, path, 100)) == f"{path}: is 101 bytes, more than the limit of 100"


def test_a_file_that_grows_while_read_is_refused(tmp_path, monkeypatch):
    """fstat said the size was within the limit, but more bytes came: the read stops at the cap."""
    path = tmp_path / "growing.txt"
    path.write_bytes(b"y" * 50)
    real_fstat = os.fstat

    def small_fstat(fd):
        info = real_fstat(fd)
        fields = list(info)
        fields[stat.ST_SIZE] = 0  # as if the file had been empty when it was opened
        return os.stat_result(fields)

    with monkeypatch.context() as patch:
        patch.setattr(source_file.os, "fstat", small_fstat)
        with pytest.raises(SourceError) as info:
            read_bytes(path, 10)
    assert str(info.value) == f"{path}: is more than the limit of 10 bytes"


# --- what is not a regular file ------------------------------------------------------------------


def test_a_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    for call in (read_bytes, read_text):
        error = raised(call, path, 100)
        assert str(error) == f"{path}: cannot read: the file does not exist"
        assert error.message == "cannot read: the file does not exist"
        assert (error.line, error.column) == (0, 0)


def test_a_folder(tmp_path):
    for call in (read_bytes, read_text):
        error = raised(call, tmp_path, 100)
        assert str(error) == f"{tmp_path}: is a folder, not a file"


@posix_only
def test_a_path_through_a_file_keeps_the_reason(tmp_path):
    (tmp_path / "a.txt").write_text("x", encoding="utf-8")
    path = tmp_path / "a.txt" / "b.yaml"
    assert str(raised(read_bytes, path, 100)) == f"{path}: cannot read: Not a directory"


@posix_only
def test_a_fifo_is_refused_at_once(tmp_path):
    """Opening a FIFO with no writer blocks in a plain open(); read_bytes must not wait."""
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    outcome: list[BaseException | bytes] = []

    def call():
        try:
            outcome.append(read_bytes(fifo, 100))
        except BaseException as exc:  # noqa: BLE001  (handed to the test thread)
            outcome.append(exc)

    worker = threading.Thread(target=call, daemon=True)
    worker.start()
    worker.join(timeout=10)
    if worker.is_alive():  # a regression: open() waits for a writer; be one, so it ends
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        worker.join(timeout=10)
        pytest.fail("read_bytes blocked on a FIFO")
    assert len(outcome) == 1 and isinstance(outcome[0], SourceError), outcome
    assert str(outcome[0]) == f"{fifo}: is a FIFO (named pipe), not a file"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # nothing replaced it


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_a_character_device_is_not_read(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    for call in (read_bytes, read_text):
        error = raised(call, device, 1000)
        assert str(error) == f"{device}: is a character device, not a file"


@posix_only
def test_a_character_device_made_here(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mknod of a device needs root")
    path = tmp_path / "null.yaml"
    try:
        os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("this container may not make devices")
    assert str(raised(read_bytes, path, 10)) == f"{path}: is a character device, not a file"


@posix_only
def test_a_symbolic_link_to_a_file_is_read_and_one_to_a_fifo_refused(tmp_path):
    (tmp_path / "real.yaml").write_text("a: 1\n", encoding="utf-8")
    os.symlink("real.yaml", tmp_path / "link.yaml")
    assert read_text(tmp_path / "link.yaml", 100) == "a: 1\n"
    os.mkfifo(tmp_path / "pipe")
    os.symlink("pipe", tmp_path / "pipe.yaml")
    error = raised(read_bytes, tmp_path / "pipe.yaml", 100)
    assert str(error) == f"{tmp_path / 'pipe.yaml'}: is a FIFO (named pipe), not a file"


@posix_only
def test_a_dangling_symbolic_link_does_not_exist(tmp_path):
    os.symlink("missing.yaml", tmp_path / "link.yaml")
    error = raised(read_bytes, tmp_path / "link.yaml", 100)
    assert str(error) == f"{tmp_path / 'link.yaml'}: cannot read: the file does not exist"


@posix_only
def test_a_socket_is_named(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a short relative name: AF_UNIX paths are limited to ~100 bytes
    server = socket.socket(socket.AF_UNIX)
    try:
        server.bind("sock.yaml")
        assert str(raised(read_bytes, "sock.yaml", 100)) == "sock.yaml: is a socket, not a file"
    finally:
        server.close()


@posix_only
def test_an_unreadable_file(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root reads a file whatever its mode")
    path = tmp_path / "secret.yaml"
    path.write_text("a: 1\n", encoding="utf-8")
    path.chmod(0)
    try:
        assert str(raised(read_bytes, path, 100)) == f"{path}: cannot read: Permission denied"
    finally:
        path.chmod(0o600)


@pytest.mark.parametrize(
    ("mode", "kind"),
    [
        (stat.S_IFDIR | 0o755, "a folder"),
        (stat.S_IFIFO | 0o644, "a FIFO (named pipe)"),
        (stat.S_IFCHR | 0o600, "a character device"),
        (stat.S_IFBLK | 0o600, "a block device"),
        (stat.S_IFSOCK | 0o777, "a socket"),
        (0, "not a regular file"),
    ],
)
def test_file_kind(mode, kind):
    assert file_kind(mode) == kind


# --- text ----------------------------------------------------------------------------------------


def test_latin1_bytes_are_located(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("format: 1\nname: caf\u00e9\n".encode("latin-1"))
    error = raised(read_text, path, 100)
    assert str(error) == f"{path}:2:10: not UTF-8 text (byte 0xe9)"
    assert (error.line, error.column, error.message) == (2, 10, "not UTF-8 text (byte 0xe9)")


@pytest.mark.parametrize(
    ("data", "line", "column", "byte"),
    [
        (b"\xff", 1, 1, 0xFF),
        (b"ab\ncd\xe9f", 2, 3, 0xE9),
        (b"a\nb\nc\n\x80", 4, 1, 0x80),
        (b"ok: \xc3", 1, 5, 0xC3),  # a sequence cut short at the end
        (b"ok: \xc3(", 1, 5, 0xC3),  # a lead byte followed by no continuation byte
        (b"\xed\xa0\x80", 1, 1, 0xED),  # an encoded surrogate is not UTF-8
    ],
)
def test_decode_text_locates_the_bad_byte(data, line, column, byte):
    error = raised(decode_text, data, "s.yaml")
    assert str(error) == f"s.yaml:{line}:{column}: not UTF-8 text (byte 0x{byte:02x})"
    assert one_line(error)


def test_a_bad_byte_after_a_byte_order_mark():
    error = raised(decode_text, b"\xef\xbb\xbfab\ncd\xe9", "s.yaml")
    assert str(error) == "s.yaml:2:3: not UTF-8 text (byte 0xe9)"


def test_the_column_of_a_bad_byte_counts_characters():
    nul = raised(decode_text, "\u00e9\u00e9\0".encode(), "s")
    assert (nul.line, nul.column) == (1, 3)
    bad = raised(decode_text, "\u00e9\u00e9".encode() + b"\xe9", "s")
    assert (bad.line, bad.column) == (1, 3)


@pytest.mark.parametrize(
    ("data", "line", "column"),
    [
        (b"\0", 1, 1),
        (b"a: 1\nb: x\0y\n", 2, 5),
        (b"a\r\ncd\0", 2, 3),
        ("\u00e9\u00e9\0".encode(), 1, 3),  # columns count characters
        (b"\xef\xbb\xbfab\0", 1, 3),  # the byte-order mark is not a column
    ],
)
def test_a_nul_byte_is_located(data, line, column):
    error = raised(decode_text, data, "s.yaml")
    assert str(error) == (f"s.yaml:{line}:{column}: contains a NUL byte; a text file has none")


def test_a_nul_byte_in_a_file(tmp_path):
    path = tmp_path / "nul.yaml"
    path.write_bytes(b"name: a\0b\n")
    error = raised(read_text, path, 100)
    assert str(error) == f"{path}:1:8: contains a NUL byte; a text file has none"


def test_a_byte_order_mark_is_dropped(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfformat: 1\n")
    assert read_text(path, 100) == "format: 1\n"
    assert read_bytes(path, 100) == b"\xef\xbb\xbfformat: 1\n"  # bytes are bytes
    assert decode_text(b"\xef\xbb\xbf", "s") == ""
    # Only a leading mark is one; a later U+FEFF is text.
    assert decode_text(b"ab\xef\xbb\xbf", "s") == "ab\ufeff"


# --- the error class and its text ----------------------------------------------------------------


def test_the_callers_error_class_is_raised(tmp_path):
    (tmp_path / "big.txt").write_bytes(b"x" * 20)
    (tmp_path / "latin1.txt").write_bytes(b"\xe9")
    (tmp_path / "nul.txt").write_bytes(b"\0")
    calls = [
        (read_bytes, tmp_path / "missing.txt", 10),
        (read_bytes, tmp_path, 10),
        (read_bytes, tmp_path / "big.txt", 10),
        (read_text, tmp_path / "missing.txt", 10),
        (read_text, tmp_path / "latin1.txt", 10),
        (read_text, tmp_path / "nul.txt", 10),
    ]
    for call, path, limit in calls:
        with pytest.raises(MyError) as info:
            call(path, limit, MyError)
        assert type(info.value) is MyError
        assert isinstance(info.value, SourceError) and isinstance(info.value, ValueError)
    with pytest.raises(MyError):
        decode_text(b"\xe9", "s", MyError)
    with pytest.raises(MyError):
        decode_text(b"\0", "s", MyError)


def test_errors_are_one_line(tmp_path):
    (tmp_path / "big.txt").write_bytes(b"x" * 20)
    (tmp_path / "latin1.txt").write_bytes(b"a\nb\n\xe9\n")
    (tmp_path / "nul.txt").write_bytes(b"a\n\0\n")
    errors = [
        raised(read_text, tmp_path / "missing.txt", 10),
        raised(read_text, tmp_path, 10),
        raised(read_text, tmp_path / "big.txt", 10),
        raised(read_text, tmp_path / "latin1.txt", 10),
        raised(read_text, tmp_path / "nul.txt", 10),
    ]
    if os.path.exists("/dev/zero"):
        errors.append(raised(read_text, "/dev/zero", 10))
    for error in errors:
        assert one_line(error), repr(str(error))


@posix_only
def test_a_name_with_a_newline_still_gives_one_line(tmp_path):
    assert one_line(raised(read_bytes, tmp_path / "two\nlines.yaml", 10))


def test_the_file_is_named_alike_in_every_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("latin1.yaml").write_bytes(b"\xe9")
    assert raised(read_text, "./missing.yaml", 10).source == "./missing.yaml"
    assert raised(read_text, "./latin1.yaml", 10).source == "./latin1.yaml"
