"""The human-operator log (docs/design.md §10): one JSON line per dialog, appended atomically, read back.

Every dialog a person plays as the operator (`gvdn operator`) becomes one line holding the
house, the target, the robot's true pose and room, both sides' acts and words turn by turn,
the commands, the outcome and who played each side. `docs/operator.md` lists every field.

Appending is atomic: the whole line is one ``os.write`` on a file descriptor opened with
``O_APPEND``, under a process-wide lock and an exclusive ``flock`` (so several server processes
sharing one file never interleave either). Lines are ASCII JSON (``\u2028`` and the like
escaped), and `read_log` splits the file on ``\n`` only, so no character a client sends can
break a line in two. `read_log` reads the file back as `LoggedDialog`s — the data set that
`gvdn.dialog.replay` replays as the operator of an evaluation.
"""

from __future__ import annotations

import fcntl
import json
import os
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gvdn.errors import DataError
from gvdn.world.files import LOG_LIMIT, read_text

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


class LogWriter:
    """Appends records to a JSONL file, one atomic write per record."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.error: str | None = None
        """why the last append failed (None once one succeeds): the server takes no new
        episodes meanwhile"""
        self._lock = threading.Lock()

    def check(self) -> None:
        """Create the file if needed, or say in one line why it cannot be appended to."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            os.close(os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644))
        except OSError as exc:
            raise DataError(
                f"{self.path}: cannot append to the operator log ({exc.strerror})"
            ) from None

    def append(self, record: Mapping[str, Any]) -> None:
        """Write ``record`` as one line: one ``os.write`` under the lock and ``flock``."""
        # ASCII: U+2028, U+0085 and friends escaped, never raw line separators in the file
        line = (json.dumps(record, separators=(",", ":")) + "\n").encode("ascii")
        with self._lock:
            try:
                self._write(line)
            except OSError as exc:
                self.error = f"{self.path}: {exc.strerror or exc}"
                raise
            self.error = None

    def _write(self, line: bytes) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            view = memoryview(line)
            while view:  # one write for a regular file; the loop only guards a short write
                view = view[os.write(fd, view) :]
            os.fsync(fd)
        finally:
            os.close(fd)  # also releases the flock


def read_log(path: str | Path) -> list[LoggedDialog]:
    """Every dialog of a log file, in order; a malformed line is an error naming it."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such operator log")
    text = read_text(path, LOG_LIMIT, "operator log")
    out = []
    # "\n" only: str.splitlines() also splits at U+2028, U+0085..., which older logs hold raw
    for number, line in enumerate(text.split("\n"), start=1):
        if line.strip():
            out.append(_parse(line, f"{path}:{number}"))
    return out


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
                raise ValueError(f"answer must be an act name or a room id, got {answer!r}")
            turns.append(LoggedTurn(robot["act"], robot["text"], answer, m["text"]))
            robot = None
        else:
            raise ValueError(f"unknown speaker {m['speaker']!r}")
    if robot is not None:
        turns.append(LoggedTurn(robot["act"], robot["text"], None, None))
    return turns
