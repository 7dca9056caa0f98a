"""``gvdn dialog``: one rule-based dialog printed, errors, and the interactive mode driven by a
program through a pipe and through a pseudo-terminal, as a person would use it."""

from __future__ import annotations

import io
import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gvdn.cli import main
from gvdn.cli.dialog_cmd import interactive, parse_action
from gvdn.dialog import action_names
from gvdn.provenance import source_commit
from gvdn.world.house import House
from gvdn.world.task import make_target
from gvdn.dialog.vocabulary import dialog_vocabulary

LOUNGE_VP = "c9e8dc09263e4d0da77d16de0ecddd39"


def gvdn(data_dir: Path, *args: str, stdin: str = "") -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "GVDN_DATA_DIR": str(data_dir)}
    return subprocess.run(
        [sys.executable, "-m", "gvdn", "dialog", *args],
        input=stdin, capture_output=True, text=True, env=env, timeout=60,
    )  # fmt: skip


def test_plays_one_rule_based_dialog(data_dir: Path) -> None:
    out = gvdn(
        data_dir, "--house", "house-I", "--pose", f"{LOUNGE_VP},3,1", "--target", "fireplace"
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "Robot: Hello! I am lost, could you help me?" in lines
    assert "Robot: I can see an armchair." in lines
    assert "Operator: I think you are in the lounge. Turn right three times." in lines
    assert "commands:      right, right, right" in lines
    assert "success:       yes" in lines
    assert (
        "believed room: lounge (region 4)" in lines and "true room:     lounge (region 4)" in lines
    )


def test_prefix_of_a_viewpoint_and_a_failing_dialog(
    data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [
        "dialog",
        "--data-dir",
        str(data_dir),
        "--pose",
        "286b0c2d,0,1",
        "--target",
        "fireplace",
    ]
    code = main([*args, "--perception", "annotated"])
    out = capsys.readouterr().out
    assert code == 0
    assert "robot sees (annotated; all around, largest first): nothing" in out
    assert "success:       no" in out and "believed room: none" in out
    assert "true room:     workout/gym/exercise (region 0)" in out
    # by line of sight (the default) the gym viewpoint sees the gym's things and more
    assert main(args) == 0
    out = capsys.readouterr().out
    listed = out.split("robot sees (line-of-sight; all around, largest first): ")[1].split("\n")[0]
    assert listed != "nothing" and len(listed.split(", ")) >= 3


def test_without_a_pose_the_start_is_drawn_printed_and_replayable(
    data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """No dead end: leaving out --pose (and --target) draws a start and says how to name it."""
    assert main(["dialog", "--data-dir", str(data_dir), "--seed", "3"]) == 0
    first = capsys.readouterr().out
    drawn = first.splitlines()[0]
    assert drawn.startswith("drawn (seed 3): --target ") and "--viewpoints" in drawn
    target = drawn.split("--target '")[1].split("'")[0]
    pose = drawn.split("--pose ")[1].split()[0]
    assert main(["dialog", "--data-dir", str(data_dir), "--target", target, "--pose", pose]) == 0
    assert capsys.readouterr().out == first.split("\n", 1)[1]  # the same dialog, named


def test_houses_lists_the_viewpoints_a_pose_can_name(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["houses", "--house", "house-I", "--viewpoints", "--data-dir", str(data_dir), "--json"]) == 0
    [listing] = json.loads(capsys.readouterr().out)["houses"]
    rows = listing["viewpoints"]
    assert listing["house"] == "house-I" and len(rows) == 20
    assert {r["floor"] for r in rows} == {1, 2}  # floors from 1, as the operator's page numbers them
    assert all(r["room"] and r["room"] != "(no label)" for r in rows)
    assert main(["dialog", "--data-dir", str(data_dir), "--pose", rows[0]["pose"], "--target", "fireplace"]) == 0
    assert main(["houses", "--house", "house-I", "--viewpoints", "--data-dir", str(data_dir)]) == 0
    assert rows[0]["id"] in capsys.readouterr().out
    assert main(["houses", "--all", "--viewpoints", "--data-dir", str(data_dir)]) == 2


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--pose", "nowhere,3,1", "--target", "fireplace"],
            "viewpoint 'nowhere' is not in house-I",
        ),
        (["--pose", f"{LOUNGE_VP},12,1", "--target", "fireplace"], "heading must be 0..11"),
        (
            ["--pose", f"{LOUNGE_VP},3", "--target", "fireplace"],
            "must be VIEWPOINT,HEADING,ELEVATION",
        ),
        (["--pose", f"{LOUNGE_VP},a,1", "--target", "fireplace"], "whole numbers"),
        (["--pose", f"{LOUNGE_VP},3,1", "--target", "unicorn"], "no object of category 'unicorn'"),
        (["--pose", f"{LOUNGE_VP},3,1", "--target", "chair"], "has 5 objects"),
    ],
)
def test_bad_pose_or_target_is_a_one_line_error(
    data_dir: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    assert main(["dialog", "--data-dir", str(data_dir), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gvdn dialog: error: ") and message in err
    assert err.count("\n") == 1


def test_error_from_a_process_has_no_traceback(data_dir: Path) -> None:
    out = gvdn(data_dir, "--pose", "x,1,1", "--target", "fireplace")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_parse_action(house_i: House) -> None:
    names = action_names(dialog_vocabulary(house_i))
    assert parse_action("0", names) == 0
    assert parse_action(" greeting ", names) == 0
    assert parse_action("inform(fireplace)", names) == names.index("inform(fireplace)")
    assert parse_action("inform  kitchen   counter", names) == names.index(
        "inform(kitchen counter)"
    )
    assert parse_action("Fireplace", names) == names.index("inform(fireplace)")
    assert parse_action(str(len(names)), names) is None
    assert parse_action("dance", names) is None


def test_interactive_through_a_pipe(data_dir: Path) -> None:
    typed = "menu\n0\ndance\n99\ninform light\n1\n7\n"  # 7 = inform(armchair)
    out = gvdn(
        data_dir,
        "--interactive",
        "--pose",
        f"{LOUNGE_VP},3,1",
        "--target",
        "fireplace",
        stdin=typed,
    )
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert text.count(" 7 inform(armchair)") == 2  # the menu at the start and on "menu"
    assert "Operator: Hello! Which objects can you see around you?" in text
    assert "unknown dialog act 'dance'" in text and "unknown dialog act '99'" in text
    assert "Robot: I can see a light." in text and "Robot: What should I do next?" in text
    assert "Operator: I think you are in the lounge. Turn right three times." in text
    assert "turn 4/20 robot> " in text and "turn 5/20" not in text
    assert text.rstrip().endswith("turns:         4, dialog reward +36")


@pytest.mark.parametrize("typed", ["", "0\n", "0\nquit\nthis line is never read\n"])
def test_interactive_eof_or_quit_exits_cleanly(data_dir: Path, typed: str) -> None:
    out = gvdn(data_dir, "--interactive", "--seed", "3", stdin=typed)
    assert out.returncode == 0 and out.stderr == ""
    assert "bye: dialog stopped before it ended" in out.stdout


def test_interactive_random_start_is_seeded(house_i: House, data_dir: Path) -> None:
    first = gvdn(data_dir, "--interactive", "--seed", "5").stdout.splitlines()[:3]
    again = gvdn(data_dir, "--interactive", "--seed", "5").stdout.splitlines()[:3]
    assert first == again and first[0].startswith("house-I: target ")


def test_interactive_until_twenty_turns(house_i: House) -> None:
    target = make_target(house_i, "fireplace")
    out = io.StringIO()
    assert interactive(house_i, target, 0, io.StringIO("ok\n" * 25), out) == 0
    text = out.getvalue()
    assert "turn 20/20 robot> " in text and "turn 21" not in text
    assert "dialog over" in text and "turns:         20, dialog reward -40" in text


def _read_until(fd: int, needle: str, timeout: float = 20.0) -> str:
    """Read a pseudo-terminal until ``needle`` appears (fails after ``timeout``)."""
    seen, end = "", time.monotonic() + timeout
    while needle not in seen:
        ready, _, _ = select.select([fd], [], [], max(0.0, end - time.monotonic()))
        assert ready, f"timed out waiting for {needle!r}; got {seen[-300:]!r}"
        try:
            chunk = os.read(fd, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        seen += chunk.decode(errors="replace")
    assert needle in seen, seen[-300:]
    return seen


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")
def test_interactive_through_a_terminal(data_dir: Path) -> None:
    master, slave = os.openpty()
    env = {**os.environ, "GVDN_DATA_DIR": str(data_dir), "TERM": "dumb"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gvdn", "dialog", "--interactive", "--pose", f"{LOUNGE_VP},3,1",
         "--target", "fireplace"],
        stdin=slave, stdout=slave, stderr=slave, env=env, close_fds=True,
    )  # fmt: skip
    os.close(slave)
    try:
        _read_until(master, "turn 1/20 robot> ")
        os.write(master, b"greeting\n")
        assert "Operator: Hello!" in _read_until(master, "turn 2/20 robot> ")
        os.write(master, b"inform armchair\n")
        screen = _read_until(master, "dialog reward")
        assert "I think you are in the lounge" in screen and "success:       yes" in screen
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)


# -- gvdn perception -------------------------------------------------------------------------


def test_perception_table_shows_both_modes(
    data_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["perception", "--house", "house-II", "--data-dir", str(data_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("house-II (scan JF19kD82Mey): 50 viewpoints, 95 named objects")
    assert lines[1].split() == ["line-of-sight", "annotated"]
    rows = {line[:40].strip(): line[40:].split() for line in lines[2:]}
    assert rows["named objects seen"] == ["95", "64"]
    assert rows["(viewpoint, object) pairs"] == ["506", "89"]
    assert rows["pairs whose object is in another room"] == ["194", "0"]
    assert rows["viewpoints that see nothing"] == ["0", "19"]
    assert rows["rule-based dialog: names a wrong room"][1] == "0.0%"
    # the probe of every viewpoint with neighbours: the script beside the best dialog possible
    assert rows["probe: script succeeds"] == ["33", "of", "49", "19", "of", "49"]
    assert rows["probe: script misleads"] == ["8", "of", "49", "0", "of", "49"]
    assert rows["probe: best dialog possible succeeds"] == ["38", "of", "49", "19", "of", "49"]


@pytest.mark.parametrize("mode", ["line-of-sight", "annotated"])
def test_perception_json_is_every_sighting(
    data_dir: Path, house_i: House, mode: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from gvdn.world.perception import sightings

    args = ["perception", "--house", "house-I", "--data-dir", str(data_dir), "--json"]
    assert main([*args, "--perception", mode]) == 0
    document = json.loads(capsys.readouterr().out)
    assert list(document) == ["house", "scan", "perception", "range_m", "sightings", "ceiling"]
    assert (document["house"], document["scan"], document["perception"]) == (
        "house-I", "8194nk5LbLH", mode,
    )  # fmt: skip
    assert document["range_m"] == (8.0 if mode == "line-of-sight" else None)
    records = document["sightings"]
    assert len(records) == len(sightings(house_i, mode))
    keys = ["viewpoint", "view", "object", "category", "box", "distance_m", "source"]
    assert all(list(r) == keys for r in records)
    assert {r["source"] for r in records} == (
        {"annotated", "line-of-sight"} if mode == "line-of-sight" else {"annotated"}
    )
    first = records[0]
    v = house_i.viewpoint_index[first["viewpoint"]]
    (match,) = [s for s in sightings(house_i, mode).at(v * 36 + first["view"])
                if s.object_id == first["object"]]  # fmt: skip
    assert first["box"] == list(match.box) and first["category"] == match.category


def test_interactive_lists_what_the_perception_sees(house_i: House) -> None:
    from gvdn.dialog.state import visible_categories

    target = make_target(house_i, "fireplace")
    v = house_i.viewpoint_index["286b0c2d9a46408ba80b6ccebb21e582"]  # the gym: no REVERIE box
    lines = {}
    for mode in ("annotated", "line-of-sight"):
        out = io.StringIO()
        assert interactive(house_i, target, v * 36 + 12, io.StringIO("quit\n"), out, mode) == 0
        (line,) = [x for x in out.getvalue().splitlines() if x.startswith("robot sees")]
        lines[mode] = line.split(": ", 1)[1]
        assert line.startswith(f"robot sees ({mode}; ")
        seen = visible_categories(house_i, v, mode)
        assert lines[mode] == (", ".join(seen) if seen else "nothing")
    assert lines["annotated"] == "nothing" and lines["line-of-sight"] != "nothing"


def test_dialog_train_alone_prints_the_probe_beside_script_and_ceiling(
    capsys: pytest.CaptureFixture[str], data_dir: Path
) -> None:
    """gvdn dialog --train: the dialog DQN on gvdn/Dialog-v0 alone, probed at every viewpoint
    with neighbours; the same seed gives the same numbers."""
    args = ["dialog", "--train", "--house", "house-II", "--turns", "3000", "--seed", "3",
            "--set", "dialog_dqn.warm_start_dialogs=200", "--json", "--data-dir", str(data_dir)]  # fmt: skip
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    required = {"house", "turns", "seed", "viewpoints", "success", "misled", "script", "ceiling"}
    assert required <= set(first)
    assert (first["house"], first["turns"], first["seed"], first["viewpoints"]) == ("house-II", 3000, 3, 49)
    assert first["script"] == {"success": 33, "misled": 8} and first["ceiling"] == {"success": 38}
    assert 0 <= first["success"] <= 49 and first["success"] + first["misled"] <= 49
    assert first["warm_start"]["dialogs"] == 200 and first["dialogs"] > 0
    assert first["commit"] == source_commit()
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out) == first
    assert main([*args[:-3], "--config", str(data_dir / "missing.toml")]) == 2
