"""One symnav process at a time in a run folder.

`RunLock(folder)` holds an exclusive `flock` on `folder/.symnav.lock` and writes who holds it
(`pid N host HOST started TIME`) into the file; a second process is refused with those facts.
The kernel drops a flock when its process ends, however it ends, so a lock file left by a
killed process is not locked and is simply taken over: that is the stale-lock detection, with
no pid guessing. `release()` deletes the file.

Where `fcntl` does not exist (Windows) the lock is the file's exclusive creation instead, and
a lock file whose pid no longer runs on this host is taken over: best effort (a pid may be
reused; a lock written by another host is always respected).
"""

from __future__ import annotations

import contextlib
import datetime
import os
import re
import socket
import time
from pathlib import Path
from types import TracebackType

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

from symnav.app.runs.run_folder import LOCK_NAME  # noqa: E402  (after the fcntl guard)

_HOLDER = re.compile(r"pid (?P<pid>\d+) host (?P<host>\S+) started (?P<since>\S+)")
_ATTEMPTS = 20  # lock files replaced under us (released and made anew) before giving up


class RunLockError(Exception):
    """The run folder cannot be locked: another process holds it, or the folder is not
    writable. The message is one line."""

    machine = False  # True: the machine refused (a full disk, a read-only folder), not a user


def _host() -> str:
    return socket.gethostname() or "unknown"


def _holder_prefix() -> str:
    """The start of this process's lock line: `pid N host HOST started `."""
    return f"pid {os.getpid()} host {_host()} started "


def _holder_line() -> str:
    since = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    return f"{_holder_prefix()}{since}\n"


class RunLock:
    """An exclusive lock on a run folder: `with RunLock(folder): ...`, or `acquire()` and
    `release()`."""

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> RunLock:
        """Take the lock, or raise RunLockError saying who holds it or why it cannot be
        taken. Taking a lock this object already holds does nothing."""
        if self._fd is None:
            self._fd = self._acquire_flock() if fcntl is not None else self._acquire_exclusive()
        return self

    def release(self) -> None:
        """Delete the lock file and let the lock go; does nothing if it is not held."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        if fcntl is None:  # Windows: an open file cannot be deleted, so close it first
            os.close(fd)
            with contextlib.suppress(OSError):
                if self.path.read_text(encoding="utf-8").startswith(_holder_prefix()):
                    os.unlink(self.path)  # still ours (not one made since by another)
            return
        try:
            if _same_file(fd, self.path):  # still ours: delete it while the flock is held
                with contextlib.suppress(OSError):
                    os.unlink(self.path)  # left behind, it is unlocked: the next one takes it
        finally:
            os.close(fd)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.release()

    def _cannot(self, exc: OSError) -> RunLockError:
        if isinstance(exc, IsADirectoryError):  # (bad input: the folder is not a run's)
            error = RunLockError(
                f"cannot lock {self.folder}: its lock file {self.path} is a folder"
            )
            error.machine = False
            return error
        error = RunLockError(f"cannot lock {self.folder}: {exc.strerror or exc}")
        error.machine = not isinstance(exc, (FileNotFoundError, NotADirectoryError))
        return error

    def _in_use(self, text: str) -> RunLockError:
        found = _HOLDER.search(text)
        if found is None:
            who = "another symnav process"
        elif int(found["pid"]) == os.getpid() and found["host"] == _host():
            return RunLockError(
                f"{self.folder} is already locked by this process (since {found['since']})"
            )
        else:
            who = (
                f"another symnav process (pid {found['pid']} on {found['host']}, "
                f"since {found['since']})"
            )
        return RunLockError(
            f"{self.folder} is in use by {who}; wait for it or choose another folder"
        )

    def _open(self, flags: int) -> int:
        if self.path.is_symlink():  # never write the lock line through a link to a user's file
            raise RunLockError(
                f"{self.path} is a symbolic link; a lock file must be a plain file (remove it)"
            )
        nofollow = getattr(os, "O_NOFOLLOW", 0)
        try:
            return os.open(self.path, flags | getattr(os, "O_CLOEXEC", 0) | nofollow, 0o644)
        except OSError as exc:
            raise self._cannot(exc) from None

    def _claim(self, fd: int) -> int:
        """Write this process's holder line into the lock file `fd` now held; returns it."""
        try:
            _write_holder(fd)
        except OSError as exc:
            os.close(fd)
            raise self._cannot(exc) from None
        return fd

    def _acquire_flock(self) -> int:
        for _ in range(_ATTEMPTS):
            fd = self._open(os.O_CREAT | os.O_RDWR)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                text = _read_holder(fd)
                os.close(fd)
                raise self._in_use(text) from None
            except OSError as exc:  # a file system without locks (ENOLCK), ...
                os.close(fd)
                raise self._cannot(exc) from None
            if not _same_file(fd, self.path):  # its holder released (deleted) it meanwhile
                os.close(fd)
                continue
            return self._claim(fd)
        raise RunLockError(f"cannot lock {self.folder}: its lock file keeps being replaced")

    def _acquire_exclusive(self) -> int:
        for _ in range(_ATTEMPTS):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o644)
            except FileExistsError:
                try:
                    text = self.path.read_text(encoding="utf-8", errors="replace")
                except FileNotFoundError:
                    continue  # released meanwhile
                except OSError as exc:
                    raise self._cannot(exc) from None
                found = _HOLDER.search(text)
                if found is None and time.time() - _mtime(self.path) < 2.0:
                    time.sleep(0.05)  # just created, its holder line not written yet
                    continue
                if found is not None and (
                    found["host"] != _host() or _pid_alive(int(found["pid"]))
                ):
                    raise self._in_use(text) from None
                try:  # stale: its process is gone
                    os.unlink(self.path)
                except FileNotFoundError:
                    pass
                except OSError as exc:
                    raise self._cannot(exc) from None
                continue
            except OSError as exc:
                raise self._cannot(exc) from None
            return self._claim(fd)
        raise RunLockError(f"cannot lock {self.folder}: its lock file keeps being replaced")


def _same_file(fd: int, path: Path) -> bool:
    """Whether `path` still names the file open as `fd`."""
    try:
        named = os.stat(path)
    except OSError:  # gone, or cannot be looked at: not to be trusted
        return False
    mine = os.fstat(fd)
    return (named.st_dev, named.st_ino) == (mine.st_dev, mine.st_ino)


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return 0.0


def _write_holder(fd: int) -> None:
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, _holder_line().encode("utf-8"))


def _read_holder(fd: int) -> str:
    """The holder's line; waits briefly for one written this very moment (the holder writes
    it right after taking the lock)."""
    text = ""
    for _ in range(20):
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 4096).decode("utf-8", "replace")
        if text.endswith("\n"):
            break
        time.sleep(0.025)
    return text


def _pid_alive(pid: int) -> bool:
    """Whether process `pid` runs on this machine (for the lock without fcntl)."""
    if pid == os.getpid():
        return True
    if os.name == "nt":  # os.kill(pid, 0) would terminate it there
        import ctypes

        kernel32 = ctypes.WinDLL("kernel32", use_last_error=True)
        handle = kernel32.OpenProcess(0x1000, False, pid)  # PROCESS_QUERY_LIMITED_INFORMATION
        if not handle:
            return ctypes.get_last_error() == 5  # ERROR_ACCESS_DENIED: it exists
        try:
            code = ctypes.c_ulong()
            kernel32.GetExitCodeProcess(handle, ctypes.byref(code))
            return code.value == 259  # STILL_ACTIVE
        finally:
            kernel32.CloseHandle(handle)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists, owned by another user
    return True
