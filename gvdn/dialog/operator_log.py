"""The human-operator log (docs/design.md §10): one JSON line per dialog, appended atomically, read back.

Every dialog a person plays as the operator (`gvdn operator`) becomes one line holding the
house, the target, the robot's true pose and room, both sides' acts and words turn by turn,
the commands, the outcome and who played each side. `docs/operator.md` lists every field.

Appending is atomic: the whole line is one ``os.write`` on a file descriptor opened with
``O_APPEND``, under a process-wide lock and an exclusive ``flock`` (so several server processes
sharing one file never interleave either). Lines are ASCII JSON (``\u2028`` and the like
escaped), and `read_log` splits the file on ``\n`` only, so no character a client sends can
break a line in two. `read_log` reads the file back as `LoggedDialog`s — the data set that
`gvdn.dialog.replayed_operator` replays as the operator of an evaluation.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gvdn.errors import DataError
from gvdn.world.files import LOG_LIMIT, check_structure, read_text

log = logging.getLogger(__name__)

LOG_VERSION = 1
REQUIRED_FIELDS = (
    "house",
    "scan",
    "target",
    "true_pose",
    "true_room",
    "turns",
    "commands",
    "success",
    "ended_by",
    "robot",
    "operator",
)


@dataclass(frozen=True)
class LoggedTurn:
    """One turn: the robot's act and the operator's answer (None if the dialog was cut off)."""

    robot_act: str
    """the act's short name, e.g. ``inform(sofa)``"""
    robot_text: str
    answer: str | int | None
    """the operator's answer: an act name (``request``, ``closing``, ...) or a room id"""
    operator_text: str | None


@dataclass(frozen=True)
class LoggedDialog:
    """One line of the log, with the fields a replay needs at hand and the rest in ``record``."""

    house: str
    scan: str
    target: str
    turns: tuple[LoggedTurn, ...]
    success: bool
    ended_by: str
    record: Mapping[str, Any]
    """the whole JSON object of the line"""

    @property
    def answered_turns(self) -> tuple[LoggedTurn, ...]:
        """The turns that the operator answered."""
        return tuple(t for t in self.turns if t.answer is not None)


MAX_LOG_BYTES = 64 * 1024 * 1024
"""the log's size limit: an append that would pass it first rotates the file (``log.jsonl`` →
``log.jsonl.1`` → ``log.jsonl.2`` …)"""
LOG_BACKUPS = 9
"""rotated files kept besides the current one (so at most 640 MiB of dialogs on disk)"""
MAX_PENDING = 1000
"""dialogs kept in memory while the log cannot be written (retried with every append); older
ones beyond this are dropped, and counted"""
LOG_MODE = 0o600
"""dialogs are a person's words: the log is readable by its owner only"""
MAX_CLIENT_TEXT = 512


def client_text(text: str | None, limit: int = MAX_CLIENT_TEXT) -> str | None:
    """Text a client sent (a User-Agent) as the log keeps it: control characters (C0, DEL,
    C1, U+2028/U+2029) written visibly as ``\\xNN`` / ``\\uNNNN``, at most ``limit``
    characters (cut with "…"), so a client can neither forge terminal output nor fill the log."""
    if text is None:
        return None
    out = []
    for ch in text[: limit * 2]:
        code = ord(ch)
        if code < 0x20 or 0x7F <= code < 0xA0:
            out.append(f"\\x{code:02x}")
        elif code in (0x2028, 0x2029):
            out.append(f"\\u{code:04x}")
        else:
            out.append(ch)
    line = "".join(out)
    return line if len(line) <= limit else line[: limit - 1] + "…"


class LogWriter:
    """Appends records to a JSONL file, one atomic write per record, rotated at a size limit.

    A record that cannot be written (a full disk, no file descriptor left) is kept and retried
    before the next one, so one transient failure loses nothing and does not stop the server.
    """

    def __init__(self, path: str | Path, max_bytes: int = MAX_LOG_BYTES,
                 backups: int = LOG_BACKUPS) -> None:  # fmt: skip
        self.path = Path(path)
        self.max_bytes = max_bytes
        self.backups = backups
        self.error: str | None = None
        """why the last write failed (None once one succeeds): the server takes no new
        episodes meanwhile, unless a `retry` succeeds"""
        self.dropped = 0
        """records given up because more than `MAX_PENDING` were waiting"""
        self._pending: list[bytes] = []
        self._lock = threading.Lock()

    @property
    def pending(self) -> int:
        """Records not written yet (kept in memory, retried with the next append)."""
        return len(self._pending)

    def check(self) -> None:
        """Create the file if needed, or say in one line why it cannot be appended to."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            os.close(os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, LOG_MODE))
        except OSError as exc:
            raise DataError(
                f"{self.path}: cannot append to the operator log ({exc.strerror})"
            ) from None

    def append(self, record: Mapping[str, Any]) -> None:
        """Write the records still pending, then ``record``, each as one line.

        Raises:
            OSError: a write failed; that record and the ones after it stay pending.
        """
        # ASCII: U+2028, U+0085 and friends escaped, never raw line separators in the file
        line = (json.dumps(record, separators=(",", ":")) + "\n").encode("ascii")
        with self._lock:
            self._pending.append(line)
            if len(self._pending) > MAX_PENDING:
                del self._pending[0]
                self.dropped += 1
            self._flush()

    def retry(self) -> bool:
        """Write the pending records now; True if none is left (the log works again)."""
        with self._lock:
            try:
                self._flush()
            except OSError:
                return False
            return True

    def _flush(self) -> None:
        """Write the pending records in order (under the lock), recording the error."""
        try:
            while self._pending:
                self._write(self._pending[0])
                del self._pending[0]
        except OSError as exc:
            self.error = f"{self.path}: {exc.strerror or exc}"
            raise
        self.error = None

    def _write(self, line: bytes) -> None:
        """One line, whole or not at all: under an exclusive ``flock``, rotate if the line
        would pass the size limit, start a new line if the file ends in a torn one, write,
        fsync; on any failure cut the file back to its size before."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = self._open_locked()
        try:
            size = os.fstat(fd).st_size
            if size and size + len(line) > self.max_bytes:
                self._rotate()
                os.close(fd)
                fd = self._open_locked()
                size = os.fstat(fd).st_size
            if size and os.pread(fd, 1, size - 1) != b"\n":  # a torn line left by a crash
                line = b"\n" + line
            try:
                view = memoryview(line)
                while view:  # one write for a regular file; the loop only guards a short write
                    view = view[os.write(fd, view) :]
                os.fsync(fd)
            except OSError:
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, size)  # not half a record: the reader would choke
                raise
        finally:
            os.close(fd)  # also releases the flock

    def _open_locked(self) -> int:
        """The log's file descriptor (O_APPEND), flocked, and still the file at ``path``
        (another process may have rotated it while we waited for the lock)."""
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, LOG_MODE)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                    return fd
            except FileNotFoundError:
                pass
            except BaseException:
                os.close(fd)
                raise
            os.close(fd)

    def _rotate(self) -> None:
        """``log`` → ``log.1`` → … → ``log.<backups>`` (the oldest dropped), under the flock."""
        for n in range(self.backups, 0, -1):
            older = self.path.with_name(f"{self.path.name}.{n}")
            newer = self.path.with_name(f"{self.path.name}.{n - 1}") if n > 1 else self.path
            if newer.exists():
                os.replace(newer, older)
        if self.backups == 0:
            self.path.unlink()


def read_log(path: str | Path) -> list[LoggedDialog]:
    """Every dialog of a log file, in order; a malformed line is an error naming it, but a
    torn line (a record cut short by a crash or a full disk) is skipped with a warning."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such operator log")
    text = read_text(path, LOG_LIMIT, "operator log")
    out = []
    # "\n" only: str.splitlines() also splits at U+2028, U+0085..., which older logs hold raw
    for number, line in enumerate(text.split("\n"), start=1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        check_structure(where, line, "log line")  # no RecursionError from json.loads
        if _torn(line):
            log.warning("%s: a torn line (a record cut short, %d characters), skipped",
                        where, len(line))  # fmt: skip
            continue
        out.append(_parse(line, where))
    return out


def _torn(line: str) -> bool:
    """Whether a line is the start of a JSON object cut short (its parse fails at its end)."""
    if not line.startswith("{"):
        return False
    try:
        json.loads(line)
    except json.JSONDecodeError as exc:
        return exc.pos >= len(line.rstrip()) - 1 or "Unterminated string" in exc.msg
    return False


def _parse(line: str, where: str) -> LoggedDialog:
    try:
        record = json.loads(line)
    except json.JSONDecodeError as exc:
        raise DataError(f"{where}: not a JSON line ({exc.msg})") from None
    if not isinstance(record, dict):
        raise DataError(f"{where}: a log line must be a JSON object")
    missing = [f for f in REQUIRED_FIELDS if f not in record]
    if missing:
        raise DataError(f"{where}: missing field(s) {', '.join(missing)}")
    try:
        turns = tuple(_turns(record["turns"]))
        return LoggedDialog(
            house=str(record["house"]),
            scan=str(record["scan"]),
            target=str(record["target"]),
            turns=turns,
            success=bool(record["success"]),
            ended_by=str(record["ended_by"]),
            record=record,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{where}: malformed turns ({exc})") from None


def _turns(messages: list[dict[str, Any]]) -> list[LoggedTurn]:
    """Pair each robot message with the operator message after it."""
    turns: list[LoggedTurn] = []
    robot: dict[str, Any] | None = None
    for m in messages:
        if m["speaker"] == "robot":
            if robot is not None:
                turns.append(LoggedTurn(robot["act"], robot["text"], None, None))
            robot = m
        elif m["speaker"] == "operator":
            if robot is None:
                raise ValueError("an operator message without a robot message before it")
            answer = m["answer"]
            if not isinstance(answer, str | int) or isinstance(answer, bool):
                raise ValueError(f"answer must be an act name or a room id, got {_shown(answer)}")
            if isinstance(answer, int) and answer < 0:  # a house's rooms count from 0
                raise ValueError(f"a room answer must be a room id >= 0, got {_shown(answer)}")
            turns.append(LoggedTurn(robot["act"], robot["text"], answer, m["text"]))
            robot = None
        else:
            raise ValueError(f"unknown speaker {m['speaker']!r}")
    if robot is not None:
        turns.append(LoggedTurn(robot["act"], robot["text"], None, None))
    return turns


def _shown(value: object, limit: int = 40) -> str:
    """A logged value in an error, cut to ``limit`` characters (a 4,000-digit room is not echoed)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"
