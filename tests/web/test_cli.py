"""`gvdn operator` as a user starts it, and the robots it can be given (run, terminal)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from gvdn.cli import main
from gvdn.cli.terminal_robot import TerminalRobot
from gvdn.dialog.operator_log import LogWriter, read_log
from gvdn.dialog.session import DialogSession
from gvdn.web.app import ServerState
from gvdn.web.client import OperatorClient, narrowing_operator, play
from gvdn.web.robots import RuleRobot
from gvdn.web.run_robot import RunRobot
from gvdn.world.task import choose_targets

from ..conftest import DATA_DIR, requires_data
from .conftest import answer, start_server, stop_server

pytestmark = requires_data


def _gvdn(*args: str, **kw: object) -> subprocess.Popen:
    env = {**os.environ, "GVDN_DATA_DIR": str(DATA_DIR)}
    return subprocess.Popen([sys.executable, "-m", "gvdn", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)  # fmt: skip


def test_gvdn_operator_prints_its_url_serves_and_stops_cleanly(tmp_path: Path) -> None:
    log = tmp_path / "dialogs.jsonl"
    proc = _gvdn("operator", "--port", "0", "--log", str(log), "--step-delay", "0")
    try:
        line = proc.stdout.readline()
        assert line.startswith("gvdn operator: open http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split()[3]
        with httpx.Client(base_url=url, timeout=30) as c:
            assert "GVDN operator" in c.get("/").text
            assert c.get("/static/app.js").status_code == 200
            info = c.get("/api/info").json()
            assert info["default_robot"] == "rule" and info["houses"] == ["house-I"]
            view = c.post("/api/episodes", json={"house": "house-I", "seed": 0}).json()
            assert view["status"] == "waiting_for_operator"  # a dialog is open...
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    (d,) = read_log(log)  # ... and logged when the server stops
    assert d.ended_by == "server_stopped" and d.record["episode"] == view["id"]


@pytest.mark.parametrize(
    ("args", "words"),
    [(["--robot", "/no/such/run"], "not a run directory"),
     (["--target", "sofa"], "not a target in house-I"),
     (["--house", "house-X"], "house-X"),
     (["--log", "/proc/no/log.jsonl"], "cannot append to the operator log")],
)  # fmt: skip
def test_bad_options_are_one_line_errors(args: list[str], words: str, capsys) -> None:
    assert main(["operator", "--port", "0", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err


def test_a_run_without_dialog_cannot_be_the_robot(nav_run: Path, capsys) -> None:
    assert main(["operator", "--port", "0", "--robot", str(nav_run)]) == 2
    err = capsys.readouterr().err.strip()
    assert "nav-dqn run: its robot cannot ask" in err and "\n" not in err


def test_a_port_in_use_is_a_one_line_error(capsys) -> None:
    from gvdn.web.server import bind

    sock = bind("127.0.0.1", 0)
    try:
        assert main(["operator", "--port", str(sock.getsockname()[1])]) == 2
        assert "cannot listen on 127.0.0.1" in capsys.readouterr().err
    finally:
        sock.close()


def test_a_nav_rbd_run_plays_episodes_through_the_api(house_i, rbd_run: Path, tmp_path) -> None:
    robot = RunRobot(rbd_run)
    log = tmp_path / "log.jsonl"
    state = ServerState(
        robot.house, {robot.name: robot, "rule": RuleRobot()}, robot.name, LogWriter(log)
    )
    server, thread, url = start_server(state)
    try:
        oc = OperatorClient(url)
        views = [
            play(oc, "house-I", narrowing_operator(oc.plan("house-I")), seed=s) for s in range(3)
        ]
    finally:
        stop_server(server, thread)
    assert all(v["messages"][0]["act"] == "greeting" for v in views)  # the RBD trigger asks first
    lines = read_log(log)
    assert len(lines) == sum(v["dialogs"] for v in views)
    assert {d.record["robot"]["method"] for d in lines} == {"nav-rbd-dqn"}
    assert all(s["source"] == "command" for v in views for s in v["outcome"]["steps_taken"][1:2]
               if v["outcome"]["dialog_results"][0]["commands"])  # fmt: skip


def test_a_gvdn_runs_dialog_dqn_talks(house_i, gvdn_run: Path) -> None:
    import asyncio

    robot = RunRobot(gvdn_run)
    target = robot.targets(house_i)[0]
    pose = int(target.start_poses[0])
    player = robot.player(house_i, target, pose, 0)
    session = DialogSession(robot.house, target, pose)
    act = asyncio.run(player.say(session))
    assert 0 <= act < len(session.actions)
    assert 0 <= asyncio.run(player.decide(pose)) <= 5
    assert robot.describe()["dialog"] == "learned dialog DQN (greedy)"


def test_a_person_at_the_terminal_plays_the_robot(house_i, tmp_path: Path) -> None:
    read_fd, write_fd = os.pipe()
    out = tmp_path / "terminal.txt"
    with os.fdopen(read_fd) as inp, out.open("w") as terminal, os.fdopen(write_fd, "w") as typing:
        robot = TerminalRobot(inp, terminal)
        state = ServerState(
            house_i, {"terminal": robot}, "terminal", LogWriter(tmp_path / "l.jsonl")
        )
        server, thread, url = start_server(state)

        def wait(episode_id: str, status: str) -> dict:
            for _ in range(200):
                view = c.get(f"/api/episodes/{episode_id}").json()
                if view["status"] == status:
                    return view
                time.sleep(0.02)
            raise AssertionError(f"never {status}: {view}")

        try:
            with httpx.Client(base_url=url, timeout=30) as c:
                target = choose_targets(house_i)[1].category
                view = c.post(
                    "/api/episodes", json={"house": "house-I", "seed": 1, "target": target}
                ).json()
                assert view["status"] == "robot_moving"  # the person has not typed yet
                busy = c.post("/api/episodes", json={"house": "house-I"})
                assert (
                    busy.status_code == 409 and "terminal robot is playing" in busy.json()["error"]
                )
                typing.write("nonsense\nask\ngreeting\n")
                typing.flush()
                view = wait(view["id"], "waiting_for_operator")
                assert view["messages"][-1]["act"] == "greeting"
                e = state.episodes[view["id"]]
                room = e.house.viewpoints[e.pose // 36].region
                answer(c, view, room=room)
                typing.close()  # the person leaves
                view = wait(view["id"], "finished")
        finally:
            stop_server(server, thread)
    text = out.read_text()
    assert f"find the {target}" in text and "type left, right, up, down, forward" in text
    assert "Operator: I think you are" in text and "executing the operator's command" in text
    assert view["outcome"]["reason"] == "the robot left: the terminal's input ended"
    assert e.dialogs[0].success


def test_the_default_log_is_in_the_user_data_folder_whoever_plays_the_robot(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Never the current directory nor the run directory (a published run's is inside the
    checkout), where people's dialogs would land in a checkout."""
    from gvdn.cli.operator_cmd import LOG_NAME, default_log

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.chdir(tmp_path)
    assert default_log("rule") == tmp_path / "data" / "gvdn" / LOG_NAME
    assert default_log("terminal") == tmp_path / "data" / "gvdn" / LOG_NAME
    run = tmp_path / "runs" / "gvdn-d__house-I__0"
    run.mkdir(parents=True)
    assert default_log(str(run)) == tmp_path / "data" / "gvdn" / LOG_NAME


@pytest.mark.parametrize(
    ("args", "words"),
    [(["--idle-timeout", "nan"], "--idle-timeout"),
     (["--idle-timeout", "inf"], "--idle-timeout"),
     (["--idle-timeout", "1e9"], "--idle-timeout"),
     (["--step-delay", "nan"], "--step-delay"),
     (["--step-delay", "inf"], "--step-delay"),
     (["--step-delay", "1e6"], "--step-delay"),
     (["--step-delay", "-1"], "--step-delay"),
     (["--port", "-1"], "--port"),
     (["--port", "70000"], "--port")],
)  # fmt: skip
def test_non_finite_or_out_of_range_numbers_are_refused(args: list[str], words: str,
                                                        capsys) -> None:  # fmt: skip
    with pytest.raises(SystemExit) as exc:
        main(["operator", *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert words in err and ("finite" in err or "between" in err or "port" in err), err


def test_a_memory_run_plays_through_the_api_with_its_dialog_memory(house_ii, tmp_path: Path) -> None:
    """A ``+memory`` run's central agent sees the episode's dialog memory on the page too: the
    published GVDN-A+memory policy of house-II (docs/results/person-dialog/) plays episodes
    with a narrowing operator, and its player's memory holds each dialog where it was held."""
    import asyncio

    run = (Path(__file__).resolve().parents[2] / "docs/results/person-dialog/runs/"
           "line-of-sight_scene_person-dialog/gvdn-a+memory__house-II__0")  # fmt: skip
    robot = RunRobot(run)
    assert robot.memory and robot.describe()["method"] == "gvdn-a+memory"
    target = robot.targets(house_ii)[0]
    pose = int(target.start_poses[0])
    player = robot.player(house_ii, target, pose, 0)
    first = asyncio.run(player.decide(pose))
    player.hear({"event": "moved", "before": pose, "after": pose, "dialog": True, "commands": 0, "commanded": False})
    assert player.memory is not None
    v = pose // 36
    assert player.memory.asked[0, v] and player.memory.failed[0, v] and player.memory.count[0] == 1
    assert 0 <= first <= 5 and 0 <= asyncio.run(player.decide(pose)) <= 5
    log = tmp_path / "log.jsonl"
    state = ServerState(robot.house, {robot.name: robot, "rule": RuleRobot()}, robot.name, LogWriter(log))
    server, thread, url = start_server(state)
    try:
        oc = OperatorClient(url)
        views = [play(oc, "house-II", narrowing_operator(oc.plan("house-II")), seed=s) for s in range(3)]
    finally:
        stop_server(server, thread)
    assert all(v["status"] == "finished" for v in views)
    lines = read_log(log)
    assert len(lines) == sum(v["dialogs"] for v in views) > 0
    assert sum(v["outcome"]["success"] for v in views) >= 2  # measured: 3 of 3
    assert {d.record["robot"]["method"] for d in lines} == {"gvdn-a+memory"}
