"""The operator's JSON API on a real server: shapes, planning, hidden pose, errors, events."""

from __future__ import annotations

import json

import httpx
import pytest

from gvdn.dialog.operator import plan_commands, representative_pose
from gvdn.dialog.operator_log import read_log
from gvdn.web.app import ServerState
from gvdn.web.robots import RuleRobot
from gvdn.world.house import N_VIEWS

from ..conftest import requires_data
from .conftest import LiveServer, answer, play_true_room, start_server, stop_server

pytestmark = requires_data
STATUSES = {"waiting_for_operator", "robot_moving", "finished"}


def _new(client: httpx.Client, **body: object) -> dict:
    r = client.post("/api/episodes", json={"house": "house-I", **body})
    assert r.status_code == 201, r.text
    return r.json()


def test_episode_has_the_documented_shape(client: httpx.Client) -> None:
    view = _new(client, seed=3, target="fireplace")
    assert {"id", "house", "target", "status"} <= set(view)
    assert (view["house"], view["target"]) == ("house-I", "fireplace")
    got = client.get(f"/api/episodes/{view['id']}").json()
    assert got["status"] in STATUSES and "outcome" not in got
    assert got["messages"] and all(m["speaker"] in ("robot", "operator") for m in got["messages"])
    first = got["messages"][0]
    assert (first["speaker"], first["act"]) == ("robot", "greeting")  # the RBD trigger asks first
    assert first["text"] == "Hello! I am lost, could you help me?"


def test_the_true_room_gets_the_simulated_operators_commands(client, live: LiveServer) -> None:
    view = _new(client, seed=5, target="fireplace")
    e = live.episode(view["id"])
    pose, room = e.pose, live.true_room(view["id"])
    after = answer(client, view, room=room).json()
    reply = next(m for m in after["messages"] if m["speaker"] == "operator")
    expected = plan_commands(e.house, e.target, pose, 3)
    assert expected and reply["frame"]["inform_slots"]["commands"] == expected
    assert reply["text"].startswith(f"I think you are in the {e.house.rooms[room].name}")
    assert e.dialogs[0].success


def test_a_wrong_room_plans_from_that_rooms_representative_pose(client, live) -> None:
    view = _new(client, seed=5, target="fireplace")
    e = live.episode(view["id"])
    true = live.true_room(view["id"])
    wrong = next(r.id for r in e.house.rooms if r.id != true and r.all_viewpoints)
    pose = e.pose
    after = answer(client, view, room=wrong).json()
    reply = next(m for m in after["messages"] if m["speaker"] == "operator")
    expected = plan_commands(e.house, e.target, representative_pose(e.house, wrong), 3)
    assert reply["frame"]["inform_slots"]["commands"] == expected
    assert not e.dialogs[0].success
    if expected:  # the misleading commands are executed next
        assert [s["action"] for s in e.path[1 : 1 + len(expected)]] == expected
    assert e.path[0]["action"] == "dialog" and e.spec.start_pose == pose


def test_the_pose_is_never_shown_before_the_episode_ends(client, live) -> None:
    ids = [vp.id for vp in live.state.house.viewpoints]
    views = play_true_room(client, live, _new(client, seed=11, target="kitchen counter"))
    for v in views[:-1]:
        text = json.dumps(v)
        assert not any(i in text for i in ids) and "outcome" not in v and "success" not in text
    end = views[-1]["outcome"]
    e = live.episode(views[-1]["id"])
    assert end["start"]["pose"] == e.spec.start_pose and end["end"]["pose"] == e.pose
    assert (
        end["path"][0] == ids[e.spec.start_pose // N_VIEWS] and len(end["path"]) == end["steps"] + 1
    )
    assert end["success"] == bool(e.target.distance[e.pose] == 0)


def test_operator_closing_ends_the_dialog_without_commands(client, live) -> None:
    view = _new(client, seed=2, target="fireplace")
    after = answer(client, view, act="closing").json()
    e = live.episode(view["id"])
    d = e.dialogs[0]
    assert d.ended_by == "operator_closing" and d.commands == () and not d.success
    assert after["messages"][1]["text"] == "Goodbye, good luck!"
    assert after["status"] in STATUSES  # the robot goes on by itself


BAD = [
    ("post", "/api/episodes", b"{not json", 400, "not valid JSON"),
    ("post", "/api/episodes", b"[1, 2]", 400, "JSON object"),
    ("post", "/api/episodes", b"", 400, "body is required"),
    ("post", "/api/episodes", {"target": "fireplace"}, 400, "house"),
    ("post", "/api/episodes", {"house": "house-II"}, 404, "not served"),
    ("post", "/api/episodes", {"house": "house-I", "target": "sofa"}, 400, "unknown target"),
    ("post", "/api/episodes", {"house": "house-I", "seed": -3}, 400, "seed"),
    ("post", "/api/episodes", {"house": "house-I", "seed": "x"}, 400, "seed"),
    ("post", "/api/episodes", {"house": "house-I", "robot": "r2d2"}, 400, "unknown robot"),
    ("post", "/api/episodes", {"house": "house-I", "colour": 1}, 400, "colour"),
    ("get", "/api/episodes/doesnotexist", None, 404, "no episode"),
    ("post", "/api/episodes/doesnotexist/operator", {"act": "request", "turn": 1}, 404,
     "no episode"),
    ("get", "/api/houses/house-II/plan", None, 404, "not served"),
    ("get", "/api/nothing-here", None, 404, "not found"),
    ("delete", "/api/episodes", None, 405, ""),
]


@pytest.mark.parametrize(("method", "path", "body", "status", "words"), BAD)
def test_bad_requests_get_a_4xx_json_error(client, method, path, body, status, words) -> None:
    json_bytes = {"content": body, "headers": {"Content-Type": "application/json"}}
    kw = json_bytes if isinstance(body, bytes) else {} if body is None else {"json": body}
    r = client.request(method.upper(), path, **kw)
    assert r.status_code == status, r.text
    error = r.json()["error"]
    assert isinstance(error, str) and words in error and "\n" not in error


@pytest.mark.parametrize(
    ("body", "words"),
    [({"act": "hello"}, "act"), ({"room": 99}, "does not exist"), ({"room": "3"}, "room"),
     ({"act": "request", "room": 1}, "exactly one"), ({}, "exactly one"),
     ({"room": True}, "room")],
)  # fmt: skip
def test_bad_answers_get_400_and_leave_the_turn_open(client, live, body, words) -> None:
    view = _new(client, seed=1)
    r = answer(client, view, **body)
    assert r.status_code == 400 and words in r.json()["error"], r.text
    assert client.get(f"/api/episodes/{view['id']}").json()["status"] == "waiting_for_operator"
    ok = answer(client, view, act="request")
    assert ok.status_code == 200


def test_an_answer_out_of_turn_gets_409(client, live) -> None:
    views = play_true_room(client, live, _new(client, seed=11, target="kitchen counter"))
    r = answer(client, views[-1], act="request")
    assert r.status_code == 409 and "not the operator's turn" in r.json()["error"]


def test_events_stream_the_episode_until_it_ends(client, live) -> None:
    view = _new(client, seed=4)
    with client.stream("GET", f"/api/episodes/{view['id']}/events") as stream:
        data = next(line for line in stream.iter_lines() if line.startswith("data:"))
    first = json.loads(data.removeprefix("data:").strip())
    assert first["id"] == view["id"] and first["status"] == "waiting_for_operator"
    answer(client, view, act="closing")
    views = play_true_room(client, live, client.get(f"/api/episodes/{view['id']}").json())
    with client.stream("GET", f"/api/episodes/{view['id']}/events") as stream:  # ends by itself
        events = [json.loads(x[5:]) for x in stream.iter_lines() if x.startswith("data:")]
    assert events[-1]["status"] == "finished" and events[-1] == views[-1]


def test_plan_has_rooms_objects_and_targets(client) -> None:
    plan = client.get("/api/houses/house-I/plan").json()
    drawn = [r for r in plan["rooms"] if r["cells"]]
    assert {r["name"] for r in drawn} >= {"kitchen", "lounge"}
    assert all(r["outline"] for r in drawn)
    assert any(o["category"] == "fireplace" and o["target"] for o in plan["objects"])
    assert {t["category"] for t in plan["targets"]} == {
        "kitchen counter",
        "fireplace",
        "kitchen island",
        "countertop",
    }


def test_every_dialog_is_one_log_line_matching_the_messages(client, live) -> None:
    views = play_true_room(client, live, _new(client, seed=11, target="kitchen counter"))
    end = views[-1]
    lines = read_log(live.log)
    assert len(lines) == end["dialogs"] >= 1
    for d in lines:
        rec = d.record
        assert (
            rec["episode"] == end["id"]
            and rec["house"] == "house-I"
            and rec["scan"] == "8194nk5LbLH"
        )
        said = [m for m in end["messages"] if m["dialog"] == rec["dialog"]]
        assert rec["turns"] == said
        assert rec["robot"]["kind"] == "rule" and rec["operator"]["client"] == "api"
        assert rec["success"] and rec["ended_by"] == "room_chosen"
        assert rec["true_room"] == rec["believed_room"]


class _Broken(RuleRobot):
    name = "broken"

    def player(self, house, target, start_pose, seed):
        player = super().player(house, target, start_pose, seed)

        async def say(session):
            raise RuntimeError("a bug in a robot")

        player.say = say  # type: ignore[method-assign]
        return player


def test_a_failing_robot_ends_its_episode_not_the_server(house_i, tmp_path) -> None:
    from gvdn.dialog.operator_log import LogWriter

    state = ServerState(house_i, {"broken": _Broken(), "rule": RuleRobot()}, "broken",
                        LogWriter(tmp_path / "log.jsonl"))  # fmt: skip
    server, thread, url = start_server(state)
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            view = c.post("/api/episodes", json={"house": "house-I", "seed": 0}).json()
            assert view["status"] == "finished" and "RuntimeError" in view["outcome"]["error"]
            ok = c.post("/api/episodes", json={"house": "house-I", "robot": "rule", "seed": 0})
            assert ok.status_code == 201 and ok.json()["status"] == "waiting_for_operator"
    finally:
        stop_server(server, thread)


def test_a_silent_operator_abandons_the_episode_and_its_dialog_is_logged(house_i, tmp_path) -> None:
    from gvdn.dialog.operator_log import LogWriter

    log = tmp_path / "log.jsonl"
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", LogWriter(log), idle_timeout=0.3)
    server, thread, url = start_server(state)
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            view = c.post("/api/episodes", json={"house": "house-I", "seed": 0}).json()
            assert view["status"] == "waiting_for_operator"
            import time

            time.sleep(1.0)
            view = c.get(f"/api/episodes/{view['id']}").json()
    finally:
        stop_server(server, thread)
    assert view["status"] == "finished" and view["outcome"]["reason"].startswith("abandoned")
    (d,) = read_log(log)
    assert d.ended_by == "abandoned" and len(d.turns) == 1 and d.turns[0].answer is None


def test_too_many_live_episodes_get_503(house_i) -> None:
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", None, max_live=2)
    server, thread, url = start_server(state)
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            for _ in range(2):
                assert c.post("/api/episodes", json={"house": "house-I"}).status_code == 201
            r = c.post("/api/episodes", json={"house": "house-I"})
            assert r.status_code == 503 and "in progress" in r.json()["error"]
    finally:
        stop_server(server, thread)


def test_the_path_follows_the_transition_table_with_noise(client, live) -> None:
    from gvdn.world.navigation import MOVE_NAMES, N_MOVES, pose_index, transitions

    house = live.state.house
    table = transitions(house).flat
    noisy = 0
    for seed in range(6):
        end = play_true_room(client, live, _new(client, seed=seed))[-1]["outcome"]
        pose = end["start"]["pose"]
        for s in end["steps_taken"]:
            after = pose_index(house.viewpoint_index[s["viewpoint"]], s["heading"], s["elevation"])
            if s["action"] == "dialog" or s["noise"]:
                assert after == pose
            else:
                assert after == table[pose * N_MOVES + MOVE_NAMES.index(s["action"])]
            noisy += s["noise"]
            pose = after
        assert pose == end["end"]["pose"]
    assert noisy > 0  # action noise 0.1 shows up over these episodes
