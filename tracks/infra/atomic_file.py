"""Safe, atomic file writes: a reader sees the old content or the whole new one, never half,
and nothing a user had is replaced by mistake.

Before writing, the target is checked (`check_target`): a folder, a device, a FIFO or a
socket is refused, so is a dangling symbolic link, a file with other hard links, and a
missing parent folder. The new content goes to a temporary file beside the target, is
fsynced and renamed over it; an existing file keeps its permissions and a symbolic link
keeps pointing where it did (the file it points to is replaced). Temporary files being
written are remembered, so that a hard stop (`remove_pending`) can delete them, and a run
folder's leftovers from a killed process are found by `leftover_temporaries`.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from symnav.tracks.infra.source_file import file_kind

TEMPORARY_SUFFIXES = (".tmp", ".partial")
"""How this project's temporary files end: `.NAME.RANDOM.tmp` or `.NAME.RANDOM.partial`."""
_NAME_TRIES = 100  # random names tried before giving up (each of 2**48)
# what tempfile.mkstemp opens with: a new file only, never through a symbolic link
_CREATE_FLAGS = (
    os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
)


class OutputPathError(ValueError):
    """A target path that must not be written (a device, a folder, ...): a user error."""


class WriteError(OSError):
    """Writing failed for a reason of the machine (disk full, permission): `cannot write
    PATH: reason`."""

    def __str__(self) -> str:
        return f"cannot write {self.filename}: {self.strerror}"


def _read_umask() -> int:
    mask = os.umask(0)  # the only way to read it; done once, at import
    os.umask(mask)
    return mask


_UMASK = _read_umask()
_pending: set[str] = set()


def check_target(path: str | os.PathLike) -> Path:
    """The file to write for `path` (the file a symbolic link points to), or OutputPathError
    saying why `path` must not be written."""
    path = Path(path)
    target = path
    try:
        link = path.is_symlink()
    except OSError as exc:  # a name too long, a loop in a parent: the machine's answer
        raise WriteError(exc.errno, exc.strerror, str(path)) from None
    if link:
        try:
            target = path.resolve(strict=True)
        except FileNotFoundError:
            raise OutputPathError(
                f"{path} is a symbolic link to {path.resolve()}, which does not exist"
            ) from None
        except (RuntimeError, OSError):  # a loop: RuntimeError before Python 3.13, then OSError
            raise OutputPathError(f"{path} is a loop of symbolic links") from None
    try:
        info = target.stat()
    except FileNotFoundError:
        info = None
    except NotADirectoryError:
        info = None  # a parent is not a folder: said below
    except OSError as exc:
        raise WriteError(exc.errno, exc.strerror, str(path)) from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise OutputPathError(f"{path} is a folder; give a file name")
        if not stat.S_ISREG(info.st_mode):
            raise OutputPathError(
                f"{path} is {file_kind(info.st_mode)}; refusing to replace it with a file"
            )
        if info.st_nlink > 1:
            raise OutputPathError(
                f"{path} has {info.st_nlink} hard links; replacing it would break them "
                "(remove it first, or write elsewhere)"
            )
    parent = target.parent
    for folder in (*reversed(parent.parents), parent):  # the outermost first
        if folder.exists() and not folder.is_dir():
            raise OutputPathError(f"cannot write {path}: {folder} is not a folder")
    if not parent.exists():
        raise OutputPathError(f"cannot write {path}: folder {parent} does not exist")
    return target


def _mode_for(target: Path) -> int:
    """The existing file's permissions, or what open() would give a new one."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~_UMASK


def open_temporary(path: str | os.PathLike, suffix: str = ".tmp") -> tuple[int, Path]:
    """(descriptor, name) of a new temporary file beside the checked target of `path`, with
    the permissions the target will have, remembered as pending until `commit` or `discard`.

    The name is remembered before the file is made, so a stop (a signal's exception) at any
    instruction leaves no temporary file that `remove_pending` does not know of."""
    target = check_target(path)
    folder = os.path.abspath(target.parent)
    for _ in range(_NAME_TRIES):
        tmp = os.path.join(folder, f".{target.name}.{secrets.token_hex(6)}{suffix}")
        _pending.add(tmp)
        try:
            fd = os.open(tmp, _CREATE_FLAGS, 0o600)
        except FileExistsError:
            _pending.discard(tmp)
            continue
        except PermissionError as exc:  # Windows says so of a folder by that name: as mkstemp
            _pending.discard(tmp)
            if os.name == "nt" and os.path.isdir(tmp):
                continue
            raise WriteError(exc.errno, exc.strerror, str(path)) from None
        except OSError as exc:
            _pending.discard(tmp)
            raise WriteError(exc.errno, exc.strerror, str(path)) from None
        if hasattr(os, "fchmod"):
            os.fchmod(fd, _mode_for(target))
        return fd, Path(tmp)
    raise WriteError(errno.EEXIST, "no unused temporary file name beside it", str(path))


def discard(tmp: Path) -> None:
    """Delete an unfinished temporary file."""
    Path(tmp).unlink(missing_ok=True)
    _pending.discard(str(tmp))


@contextlib.contextmanager
def temporary_beside(
    path: str | os.PathLike, suffix: str = ".tmp"
) -> Iterator[tuple[BinaryIO, Path]]:
    """(open binary file, name) of an `open_temporary` for a block, which ends by renaming it
    over the target with `commit`; the file is closed at the end, and deleted on any error
    (or a signal) in the block."""
    fd, tmp = open_temporary(path, suffix)
    fh = os.fdopen(fd, "wb")
    try:
        yield fh, tmp
        try:
            fh.close()
        except OSError as exc:  # (its last buffer did not fit)
            raise WriteError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        with contextlib.suppress(OSError):  # a full disk fails the close's flush again; the
            fh.close()  # descriptor is closed all the same, and the error raised is the first
        discard(tmp)
        raise
    finally:
        _pending.discard(str(tmp))


def commit(tmp: Path, path: str | os.PathLike) -> None:
    """Rename the finished temporary file `tmp` over the target of `path`, durably."""
    target = check_target(path)  # again: it may have changed while the content was made
    if not hasattr(os, "fchmod"):  # Windows: only the read-only bit exists
        os.chmod(tmp, _mode_for(target))
    try:
        os.replace(tmp, target)
    except OSError as exc:
        raise WriteError(exc.errno, exc.strerror, str(path)) from None
    _pending.discard(str(tmp))
    _fsync_folder(target.parent)


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems do not sync folders; the rename has still happened
    finally:
        os.close(fd)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to a temporary file beside `path`, fsync it, then rename it over `path`."""
    with temporary_beside(path) as (fh, tmp):
        try:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        except OSError as exc:
            raise WriteError(exc.errno, exc.strerror, str(path)) from None
        fh.close()
        commit(tmp, path)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Atomic UTF-8 text write."""
    write_bytes_atomic(path, text.encode("utf-8"))


def remove_pending() -> list[str]:
    """Delete every temporary file this process is writing (for a hard stop); their names."""
    removed = []
    for name in list(_pending):
        with contextlib.suppress(OSError):
            os.unlink(name)
            removed.append(name)
        _pending.discard(name)
    return removed


def leftover_temporaries(folder: str | os.PathLike) -> list[Path]:
    """This project's temporary files in `folder` (`.NAME.RANDOM.tmp|.partial`): left by a
    process that was killed while writing; safe to delete when nothing writes there now."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(
        p
        for p in folder.iterdir()
        if p.name.startswith(".")
        and p.name.endswith(TEMPORARY_SUFFIXES)
        and p.name.count(".") >= 3  # .NAME.RANDOM.tmp
        and p.is_file()
    )
