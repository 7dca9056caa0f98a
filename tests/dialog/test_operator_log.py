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
