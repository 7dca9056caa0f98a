"""The operator log: whole lines from concurrent writers (threads and processes), read back."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from gvdn.dialog.operator_log import LogWriter, read_log
from gvdn.errors import DataError


def _record(writer: str, i: int, size: int) -> dict:
    turns = [{"speaker": "robot", "act": "greeting", "text": "x" * size, "dialog": 1},
             {"speaker": "operator", "act": "request(object)", "text": "y", "dialog": 1,
              "answer": "request"}]  # fmt: skip
    return {"house": "h", "scan": "s", "target": "t", "true_pose": {}, "true_room": {},
            "turns": turns, "commands": [], "success": False, "ended_by": "max_turns",
            "robot": {"kind": "rule"}, "operator": {"name": f"{writer}-{i}"}}  # fmt: skip


def _check(path: Path, expected: set[str]) -> None:
    dialogs = read_log(path)
    names = [d.record["operator"]["name"] for d in dialogs]
    assert sorted(names) == sorted(expected)  # nothing lost, nothing twice, nothing torn


def test_threads_never_interleave_lines(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    writer = LogWriter(path)

    def write(t: int) -> None:
        for i in range(40):
            writer.append(_record(f"t{t}", i, 20_000 + t))

    threads = [threading.Thread(target=write, args=(t,)) for t in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    _check(path, {f"t{t}-{i}" for t in range(8) for i in range(40)})


def test_processes_sharing_one_file_never_interleave_lines(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    code = (
        "import sys, json; from gvdn.dialog.operator_log import LogWriter\n"
        "w = LogWriter(sys.argv[1]); name = sys.argv[2]\n"
        "for i in range(150):\n"
        "    w.append(json.loads(sys.argv[3].replace('NAME', f'{name}-{i}')))\n"
    )
    template = json.dumps(_record("NAME", 0, 100_000)).replace("NAME-0", "NAME")
    procs = [
        subprocess.Popen([sys.executable, "-c", code, str(path), f"p{k}", template])
        for k in range(3)
    ]
    assert all(p.wait(timeout=120) == 0 for p in procs)
    _check(path, {f"p{k}-{i}" for k in range(3) for i in range(150)})


def test_turns_pair_robot_acts_with_answers(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    rec = _record("a", 0, 3)
    rec["turns"].append({"speaker": "robot", "act": "thanks", "text": "Thank you!", "dialog": 1})
    LogWriter(path).append(rec)
    (d,) = read_log(path)
    assert [(t.robot_act, t.answer) for t in d.turns] == [("greeting", "request"), ("thanks", None)]
    assert [(t.robot_act, t.answer) for t in d.answered_turns] == [("greeting", "request")]


ORPHAN = [{"speaker": "operator", "answer": "x", "text": ""}]
"""an operator message without a robot message before it"""


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("{oops", "not a JSON line"),
        ("[1]", "JSON object"),
        ('{"house": "h"}', "missing field"),
        (json.dumps({**_record("a", 0, 1), "turns": ORPHAN}), "malformed turns"),
    ],
)
def test_a_malformed_line_is_an_error_naming_it(tmp_path: Path, line: str, words: str) -> None:
    path = tmp_path / "log.jsonl"
    path.write_text(json.dumps(_record("a", 0, 1)) + "\n\n" + line + "\n")
    with pytest.raises(DataError, match=f"log.jsonl:3: .*{words}"):
        read_log(path)


def test_a_missing_log_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="no such operator log"):
        read_log(tmp_path / "nope.jsonl")


LINE_BREAKERS = "\u2028\u2029\x85\x1c\x1d\x1e\x0b\x0c\r"
"""what str.splitlines() splits at besides \\n"""


def test_line_separators_in_a_record_never_split_its_line(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    writer = LogWriter(path)
    record = _record("a", 0, 10)
    record["operator"] = {"name": f"x{LINE_BREAKERS}y", "user_agent": "Mozilla\x85/5.0"}
    writer.append(record)
    writer.append(_record("b", 1, 10))
    raw = path.read_bytes()
    assert raw.isascii() and raw.count(b"\n") == 2  # escaped JSON, one line per record
    first, second = read_log(path)
    assert first.record["operator"]["name"] == f"x{LINE_BREAKERS}y"
    assert second.record["operator"]["name"] == "b-1"


def test_an_older_log_with_raw_separators_reads_back(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    record = _record("a", 0, 10)
    record["operator"]["name"] = "x\u2028y\x85z"
    path.write_text(json.dumps(record, ensure_ascii=False) + "\n", encoding="utf-8")
    (d,) = read_log(path)
    assert d.record["operator"]["name"] == "x\u2028y\x85z"


# -- faults (issue 30) ----------------------------------------------------------------------------

import errno  # noqa: E402
import logging  # noqa: E402
import os  # noqa: E402
import stat  # noqa: E402

from gvdn.dialog import operator_log  # noqa: E402


def _full_after(monkeypatch, nbytes: int, times: int = 1) -> None:
    """os.write in the log module fails with ENOSPC ``times`` times; with ``nbytes`` the
    first call is a short write of that many bytes (the disk filled mid-line) instead."""
    real = os.write
    state = {"left": times, "short": nbytes}

    def write(fd: int, data) -> int:
        if state["short"]:
            n, state["short"] = state["short"], 0
            return real(fd, bytes(data[:n]))
        if state["left"] <= 0:
            return real(fd, data)
        state["left"] -= 1
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(operator_log.os, "write", write)


def test_a_full_disk_never_leaves_a_torn_line(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "log.jsonl"
    writer = LogWriter(path)
    writer.append(_record("a", 0, 10))
    _full_after(monkeypatch, 100, times=1)  # 100 bytes, then no space left
    with pytest.raises(OSError):
        writer.append(_record("b", 1, 1000))
    assert path.read_bytes().endswith(b"\n")  # the half-written record was cut off again
    assert [d.record["operator"]["name"] for d in read_log(path)] == ["a-0"]


def test_a_torn_last_line_is_skipped_with_a_warning_and_the_next_append_starts_a_line(
    tmp_path: Path, caplog
) -> None:
    path = tmp_path / "log.jsonl"
    whole = json.dumps(_record("a", 0, 10)) + "\n"
    path.write_text(whole + json.dumps(_record("b", 1, 10))[:50])  # killed mid-line
    with caplog.at_level(logging.WARNING):
        assert [d.record["operator"]["name"] for d in read_log(path)] == ["a-0"]
    assert "log.jsonl:2" in caplog.text and "torn" in caplog.text
    LogWriter(path).append(_record("c", 2, 10))
    with caplog.at_level(logging.WARNING):
        names = [d.record["operator"]["name"] for d in read_log(path)]
    assert names == ["a-0", "c-2"]  # not glued onto the torn line


def test_a_failed_append_is_retried_with_the_next_one(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "log.jsonl"
    writer = LogWriter(path)
    _full_after(monkeypatch, 0, times=1)  # EMFILE or ENOSPC, once
    with pytest.raises(OSError):
        writer.append(_record("a", 0, 10))
    assert writer.error is not None and writer.pending == 1
    writer.append(_record("b", 1, 10))
    assert writer.error is None and writer.pending == 0
    assert [d.record["operator"]["name"] for d in read_log(path)] == ["a-0", "b-1"]


def test_retry_clears_the_error_once_the_disk_has_room(tmp_path: Path, monkeypatch) -> None:
    writer = LogWriter(tmp_path / "log.jsonl")
    _full_after(monkeypatch, 0, times=2)
    with pytest.raises(OSError):
        writer.append(_record("a", 0, 10))
    assert not writer.retry() and writer.error  # still full
    assert writer.retry() and writer.error is None  # room again: the dialog is written
    assert len(read_log(writer.path)) == 1


def test_the_log_is_created_0600_and_rotated_at_its_size_limit(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    writer = LogWriter(path, max_bytes=10_000, backups=2)
    writer.check()
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    for i in range(12):
        writer.append(_record("a", i, 2000))  # about 2.3 kB a line
    assert os.path.getsize(path) <= 10_000
    kept = [path, path.with_name("log.jsonl.1"), path.with_name("log.jsonl.2")]
    assert all(p.exists() for p in kept) and not path.with_name("log.jsonl.3").exists()
    assert all(stat.S_IMODE(os.stat(p).st_mode) == 0o600 for p in kept)
    names = [d.record["operator"]["name"] for p in reversed(kept) for d in read_log(p)]
    assert names == [f"a-{i}" for i in range(12 - len(names), 12)]  # whole lines, in order


def test_client_text_is_escaped_and_length_limited() -> None:
    from gvdn.dialog.operator_log import client_text

    assert client_text("Mozilla\x85/5.0\x1b[31m\u2028") == "Mozilla\\x85/5.0\\x1b[31m\\u2028"
    long = client_text("x" * 10_000)
    assert len(long) <= 512 and long.endswith("…")
    assert client_text(None) is None


def _room_record(room: object) -> dict:
    rec = _record("a", 0, 1)
    rec["turns"][1]["answer"] = room
    return rec


@pytest.mark.parametrize("room", [-1, -(10**30)])
def test_a_negative_room_answer_is_an_error_naming_the_line(room: int, tmp_path: Path) -> None:
    """Issue 46, row 15: a room id is >= 0."""
    path = tmp_path / "log.jsonl"
    path.write_text(json.dumps(_room_record(room)) + "\n")
    with pytest.raises(DataError, match=r"log.jsonl:1: .*a room answer must be a room id >= 0"):
        read_log(path)


@pytest.mark.parametrize("room", [999, 10**30])
def test_a_room_answer_the_house_lacks_is_refused_by_the_replay(room: int, tmp_path: Path,
                                                                door_house) -> None:  # fmt: skip
    """Issue 46, row 15: it was dropped from the replay, which then simulated every answer."""
    from gvdn.dialog.replayed_operator import ReplayOperators

    rec = _room_record(room)
    rec["scan"] = door_house.scan
    path = tmp_path / "log.jsonl"
    path.write_text(json.dumps(rec) + "\n")
    replay = ReplayOperators(read_log(path))
    with pytest.raises(DataError, match=f"names room {str(room)[:19]}.*which it does not have"):
        replay.check_rooms(door_house)
