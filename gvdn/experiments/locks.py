"""Exclusive locks on run directories, so two processes never train into (or publish to) one.

Two ``gvdn train`` into one ``--out`` would each remove the other's temporary files, rename
checkpoints under each other and interleave metrics.csv rewrites. `directory_lock` takes an
``flock`` on ``<dir>/.gvdn.lock`` for as long as the work runs; a second process is refused at
once with a `LockedError` naming the PID written in the file. The kernel drops the lock when its
process dies (even by ``kill -9``), so a stale lock file never blocks anyone: the file stays,
only the ``flock`` matters. Re-entrant within one process (a worker's `train_group` inside
its `run_group`). The lock file is opened with ``O_NOFOLLOW`` and must be a regular file: a
symbolic link, FIFO or device put there is refused in one line, never followed, written or
truncated (a link to a user's file would otherwise receive our PID).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import stat
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from gvdn.errors import ConfigError

LOCK_FILE = ".gvdn.lock"

_held: dict[str, tuple[int, int]] = {}
"""resolved directory → (file descriptor, depth) of the locks this process holds"""
_guard = threading.Lock()


class LockedError(ConfigError):
    """Another process holds the lock of a directory."""


@contextlib.contextmanager
def directory_lock(directory: Path, what: str = "a run") -> Iterator[None]:
    """Hold ``directory``'s exclusive lock (creating the directory) while the block runs.

    Raises:
        LockedError: another process holds it; the message names its PID.
    """
    key = str(Path(directory).resolve())
    with _guard:
        if key in _held:
            fd, depth = _held[key]
            _held[key] = (fd, depth + 1)
        else:
            _held[key] = (_acquire(Path(directory), what), 1)
    try:
        yield
    finally:
        with _guard:
            fd, depth = _held[key]
            if depth == 1:
                del _held[key]
                os.close(fd)  # releases the flock
            else:
                _held[key] = (fd, depth - 1)


@contextlib.contextmanager
def directory_locks(directories: Sequence[Path], what: str = "a run") -> Iterator[None]:
    """`directory_lock` on every directory, taken in sorted order (no deadlock between two
    processes locking overlapping sets)."""
    with contextlib.ExitStack() as stack:
        for d in sorted({Path(d).resolve() for d in directories}):
            stack.enter_context(directory_lock(d, what))
        yield


def _acquire(directory: Path, what: str) -> int:
    """Open and ``flock`` the lock file without waiting; write our PID into it."""
    path = directory / LOCK_FILE
    try:
        directory.mkdir(parents=True, exist_ok=True)
        _refuse_special(path, os.lstat(path).st_mode)  # before opening: a device is never opened
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise ConfigError(f"{directory}: cannot lock it ({exc.strerror or exc})") from None
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if os.path.islink(path):  # ELOOP: a link put there after the check above
            _refuse_special(path, stat.S_IFLNK)
        raise ConfigError(f"{directory}: cannot lock it ({exc.strerror or exc})") from None
    try:
        _refuse_special(path, os.fstat(fd).st_mode)  # what was opened, whatever raced the check
    except ConfigError:
        os.close(fd)
        raise
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pid = _holder(fd)
        os.close(fd)
        raise LockedError(
            f"{directory}: {what} is already in progress there (process {pid} holds "
            f"{directory / LOCK_FILE}); wait for it or use another directory"
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def _refuse_special(path: Path, mode: int) -> None:
    """A lock file must be a regular file: refuse a link, FIFO, device or socket, naming it."""
    if stat.S_ISREG(mode):
        return
    kinds = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"),
             (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
             (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a directory"))  # fmt: skip
    kind = next((name for test, name in kinds if test(mode)), "not a regular file")
    raise ConfigError(f"{path}: refusing to use it as a lock file: it is {kind}, not a regular "
                      "file (it is never followed nor written; remove it)")  # fmt: skip


def _holder(fd: int) -> str:
    """The PID the holder wrote in the lock file ("unknown" if it has not yet)."""
    text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    return f"PID {text}" if text.isdigit() else "with an unknown PID"
