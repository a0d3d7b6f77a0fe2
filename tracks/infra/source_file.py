"""Reading a user's text file safely: regular files only, a size cap, strict UTF-8.

A FIFO, a device (`/dev/zero`), a folder or a socket given where a file is expected is refused
before a byte is read, so nothing hangs and nothing reads without a bound. Every refusal is a
`SourceError` (or the subclass the caller names) with one line that says what was given.
"""

from __future__ import annotations

import os
import stat

from symnav.tracks.infra.located_yaml import SourceError

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def file_kind(mode: int) -> str:
    """'a folder', 'a FIFO (named pipe)', ... for a `st_mode` that is not a regular file."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def read_bytes(
    path: str | os.PathLike, max_bytes: int, error: type[SourceError] = SourceError
) -> bytes:
    """The bytes of the regular file `path`, at most `max_bytes` of them, else `error`."""
    source = str(path)

    def fail(message: str) -> SourceError:
        return error(source, 0, 0, (), message)

    try:  # name what is not a file before opening it (a socket cannot even be opened)
        info = os.stat(path)
    except FileNotFoundError:
        raise fail("cannot read: the file does not exist") from None
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror}") from None
    except ValueError:  # a NUL in the name, or a character the file system cannot encode
        raise fail("cannot read: the name is not a valid file name") from None
    if not stat.S_ISREG(info.st_mode):
        raise fail(f"is {file_kind(info.st_mode)}, not a file")
    try:
        # O_NONBLOCK: opening a FIFO with no writer returns at once instead of waiting (the
        # path may have been swapped for one since the stat above; fstat checks again).
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise fail("cannot read: the file does not exist") from None
    except IsADirectoryError:  # Windows; POSIX opens a folder and fstat says so below
        raise fail("is a folder, not a file") from None
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise fail(f"is {file_kind(info.st_mode)}, not a file")
        if info.st_size > max_bytes:
            raise fail(f"is {info.st_size} bytes, more than the limit of {max_bytes}")
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > max_bytes:  # it grew while being read
            raise fail(f"is more than the limit of {max_bytes} bytes")
        return b"".join(chunks)
    except OSError as exc:
        raise fail(f"cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)


def decode_text(data: bytes, source: str, error: type[SourceError] = SourceError) -> str:
    """`data` as UTF-8 text (a leading byte-order mark dropped); a byte that is not UTF-8, or
    a NUL, raises `error` located at its line and column (columns count characters)."""
    data = data.removeprefix(b"\xef\xbb\xbf")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, column = _line_column(data[: exc.start].decode("utf-8"), exc.start)
        raise error(
            source, line, column, (), f"not UTF-8 text (byte 0x{data[exc.start]:02x})"
        ) from None
    nul = text.find("\0")
    if nul >= 0:
        line, column = _line_column(text, nul)
        raise error(source, line, column, (), "contains a NUL byte; a text file has none")
    return text


def _line_column(text: str, offset: int) -> tuple[int, int]:
    """1-based line and column of character `offset` of `text` (or of its end)."""
    offset = min(offset, len(text))
    return text.count("\n", 0, offset) + 1, offset - (text.rfind("\n", 0, offset) + 1) + 1


def read_text(
    path: str | os.PathLike, max_bytes: int, error: type[SourceError] = SourceError
) -> str:
    """The UTF-8 text of the regular file `path` (see `read_bytes` and `decode_text`)."""
    return decode_text(read_bytes(path, max_bytes, error), str(path), error)
