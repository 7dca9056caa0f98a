"""Logged people replayed as the operator (gvdn.dialog.replayed_operator, `gvdn evaluate --operator-log`)."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import pytest

from gvdn.cli import main
from gvdn.dialog.nlg import render
from gvdn.dialog.operator import plan_commands, representative_pose
from gvdn.dialog.operator_log import read_log
from gvdn.dialog.replayed_operator import ReplayOperators
from gvdn.dialog.session import run_dialog
from gvdn.web.client import OperatorClient, narrowing_operator, play
from gvdn.world.house import N_VIEWS
from gvdn.world.navigation import pose_index
from gvdn.world.task import choose_targets

from ..conftest import requires_data
from .conftest import LiveServer

pytestmark = requires_data


def _stubborn(wrong_room: int):
    """A person who greets, asks twice, then names a room (right or wrong, whatever was said)."""

    def answer(dialog: list[dict]) -> dict:
        robot_turns = sum(m["speaker"] == "robot" for m in dialog)
        return (
            {"act": ["greeting", "request", "request"][robot_turns - 1]}
            if robot_turns <= 3
            else {"room": wrong_room}
        )

    return answer


def _scripted(acts: list[str]):
    """A robot policy that says ``acts`` in order."""
    it = iter(acts)
    return lambda state, info: info["action_names"].index(next(it))


def _one_logged_dialog(client: httpx.Client, live: LiveServer, room: int) -> dict:
    oc = OperatorClient(live.url)
    view = oc.new_episode("house-I", seed=5, target="fireplace")
    strategy = _stubborn(room)
    while live.episode(view["id"]).dialogs[0].ended_by is None:
        view = oc.answer(view, strategy([m for m in view["messages"] if m["dialog"] == 1]))
    return read_log(live.log)[0].record


def test_replay_answers_as_the_logged_person_did(client, live: LiveServer) -> None:
    house = live.state.house
    rec = _one_logged_dialog(client, live, room=2)  # the stairs: a wrong room
    acts = [m["act"] for m in rec["turns"] if m["speaker"] == "robot"]
    target = next(t for t in choose_targets(house) if t.category == "fireplace")
    replay = ReplayOperators(read_log(live.log))
    result = run_dialog(house, target, rec["true_pose"]["pose"], _scripted(acts), operator=replay)
    assert [render(s, a) for s, a in result.transcript] == [m["text"] for m in rec["turns"]]
    assert result.believed_room == rec["believed_room"]["id"] == 2
    assert list(result.commands) == rec["commands"] and result.success == rec["success"]
    assert replay.stats.replayed_turns == result.turns == len(acts)
    assert replay.stats.fallback_turns == 0


def test_a_replayed_room_is_planned_for_the_evaluated_pose(client, live: LiveServer) -> None:
    house = live.state.house
    lounge = next(r.id for r in house.rooms if r.name == "lounge")
    rec = _one_logged_dialog(client, live, room=lounge)
    acts = [m["act"] for m in rec["turns"] if m["speaker"] == "robot"]
    target = next(t for t in choose_targets(house) if t.category == "fireplace")
    in_lounge = [i for i, vp in enumerate(house.viewpoints) if vp.region == lounge and vp.neighbors]
    elsewhere = next(
        i for i, vp in enumerate(house.viewpoints) if vp.region != lounge and vp.neighbors
    )
    for v, start in ((in_lounge[-1], None), (elsewhere, representative_pose(house, lounge))):
        pose = pose_index(v, 6, 1)
        replay = ReplayOperators(read_log(live.log))
        result = run_dialog(house, target, pose, _scripted(acts), operator=replay)
        expected = plan_commands(house, target, pose if start is None else start, 3)
        assert list(result.commands) == expected and result.believed_room == lounge
        assert result.success == (start is None and bool(expected))


def test_what_no_person_was_asked_falls_back_to_the_simulated_operator(client, live) -> None:
    house = live.state.house
    _one_logged_dialog(client, live, room=2)
    target = next(t for t in choose_targets(house) if t.category == "fireplace")
    acts = ["ok", "inform(fireplace)", "closing"]
    pose = int(target.start_poses[0])
    simulated = run_dialog(house, target, pose, _scripted(acts))
    replay = ReplayOperators(read_log(live.log))
    replayed = run_dialog(house, target, pose, _scripted(acts), operator=replay)
    assert replayed.transcript == simulated.transcript
    expected = {"dialogs": 1, "dialogs_with_fallback": 1, "replayed_turns": 0}
    assert replay.stats.as_dict() == {**expected, "fallback_turns": simulated.turns}


def test_gvdn_evaluate_replays_an_operator_log(live: LiveServer, rbd_run: Path, nav_run: Path,
                                               tmp_path: Path, capsys) -> None:  # fmt: skip
    oc = OperatorClient(live.url)
    strategy = narrowing_operator(oc.plan("house-I"))
    for seed in range(12):
        play(oc, "house-I", strategy, seed=seed)
    args = ["evaluate", str(rbd_run), "--operator-log", str(live.log), "--episodes", "10", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    replay = first["summary"]["replay"]
    assert len(first["episodes"]) == 10 and {"spl", "path", "navigation_error_m"} <= set(first["episodes"][0])
    assert replay["dialogs"] > 0 and replay["replayed_turns"] > 0
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out) == first  # seeded: the same numbers again
    other = tmp_path / "house-ii.jsonl"
    other.write_text(json.dumps({**read_log(live.log)[0].record, "scan": "JF19kD82Mey"}) + "\n")
    assert main(["evaluate", str(rbd_run), "--operator-log", str(other)]) == 2
    assert "holds no answered dialog of house-I" in capsys.readouterr().err
    assert main(["evaluate", str(nav_run), "--operator-log", str(live.log)]) == 2
    assert "never asks" in capsys.readouterr().err


def test_true_pose_in_the_log_is_the_robots(client, live) -> None:
    rec = _one_logged_dialog(client, live, room=2)
    e = next(iter(live.state.episodes.values()))
    assert rec["true_pose"]["pose"] == e.dialogs[0].pose
    assert rec["true_room"]["id"] == e.house.viewpoints[e.dialogs[0].pose // N_VIEWS].region


@pytest.mark.parametrize("bad", ["nope.jsonl"])
def test_a_missing_operator_log_is_a_one_line_error(rbd_run: Path, tmp_path, capsys, bad) -> None:
    assert main(["evaluate", str(rbd_run), "--operator-log", str(tmp_path / bad)]) == 2
    assert "no such operator log" in capsys.readouterr().err
