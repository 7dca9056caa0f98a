"""`gvdn/Dialog-v0`, checked against a second operator written from docs/design.md §5 alone, and the
navigation env's dialog activation."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gvdn.dialog import visible_categories
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.envs import DIALOG_ACTION, DialogEnv, NavigationEnv
from gvdn.errors import ConfigError
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import transitions
from gvdn.world.task import choose_targets

MOVES = ("left", "right", "up", "down", "forward")

# -- a second operator, from docs/design.md §5's text only ----------------------------------------------


class SpecOperator:
    """docs/design.md §5: candidate rooms start as all rooms; inform(object) deletes the rooms holding
    no such object (an object's room is its region); one room left → shortest path to the
    target from the true pose if it is the robot's room, else from that room's representative
    pose (docs/dialog.md: its connected viewpoint nearest the room centroid, heading 0, level),
    first ≤ 3 actions (ties: lowest action number), dialog over; closing ends it; 20 turns.
    Success: the true room identified and commands given."""

    def __init__(self, house: House, target_poses: set[int], pose: int) -> None:
        self.house, self.pose = house, pose
        self.true_room = house.viewpoints[pose // N_VIEWS].region
        self.rooms = set(range(len(house.rooms)))
        self.holds = {r: set() for r in self.rooms}
        for obj in house.objects:
            self.holds[obj.region].add(obj.category)
        self.dist = self._bfs(target_poses)
        self.believed: int | None = None
        self.commands: list[str] = []
        self.over = False
        self.turns = 0

    def _bfs(self, goals: set[int]) -> dict[int, int]:
        table = transitions(self.house).next_pose.tolist()
        back: dict[int, list[int]] = {}
        for p, row in enumerate(table):
            for q in row:
                back.setdefault(q, []).append(p)
        dist = dict.fromkeys(goals, 0)
        todo = list(goals)
        for q in todo:  # grows while iterating: breadth-first
            for p in back.get(q, []):
                if p not in dist:
                    dist[p] = dist[q] + 1
                    todo.append(p)
        self.table = table
        return dist

    def _representative(self, room: int) -> int | None:
        members = [
            (i, vp)
            for i, vp in enumerate(self.house.viewpoints)
            if vp.region == room and vp.neighbors
        ]
        if not members:
            return None
        centre = [sum(vp.position[k] for _, vp in members) / len(members) for k in range(3)]
        i = min(members, key=lambda m: math.dist(m[1].position, centre))[0]
        return i * N_VIEWS + 12 * 1 + 0

    def _plan(self, start: int | None) -> list[str]:
        out: list[str] = []
        if start is None or start not in self.dist:
            return out
        pose = start
        while self.dist[pose] > 0 and len(out) < 3:
            a = next(
                a for a in range(5) if self.dist.get(self.table[pose][a], -1) == self.dist[pose] - 1
            )
            out.append(MOVES[a])
            pose = self.table[pose][a]
        return out

    def hear(self, name: str) -> None:
        self.turns += 1
        if name.startswith("inform("):
            category = name[len("inform(") : -1]
            self.rooms = {r for r in self.rooms if category in self.holds[r]}
            if len(self.rooms) == 1:
                (self.believed,) = self.rooms
                start = (
                    self.pose
                    if self.believed == self.true_room
                    else self._representative(self.believed)
                )
                self.commands = self._plan(start)
                self.over = True
        elif name == "closing":
            self.over = True
        if self.turns >= 20:
            self.over = True

    @property
    def success(self) -> bool:
        return self.believed == self.true_room and bool(self.commands)


def sayable_seen(house: House, v: int, perception: str) -> list[str]:
    """What the robot sees at ``v`` that its vocabulary can say (objects a person can place)."""
    sayable = set(dialog_vocabulary(house))
    return [c for c in visible_categories(house, v, perception) if c in sayable]


def scripts(house: House, v: int, rng: np.random.Generator, perception: str) -> list[list[str]]:
    """Scripted dialogs: RBD-like, every category in order, visible ones smallest first, random."""
    from gvdn.dialog import action_names

    names = action_names(dialog_vocabulary(house))
    seen = sayable_seen(house, v, perception)
    return [
        ["greeting", *[f"inform({c})" for c in seen], "request_next_act", "thanks", "closing"],
        [f"inform({c})" for c in dialog_vocabulary(house)] + ["ok"] * 20,
        [f"inform({c})" for c in reversed(seen)] + ["you_just_said", "not_clear", "closing"],
        [names[i] for i in rng.integers(len(names), size=20)],
    ]


@pytest.mark.parametrize("perception", ["annotated", "line-of-sight"])
@pytest.mark.parametrize("which", ["house_i", "house_ii"])
def test_dialog_env_agrees_with_an_operator_written_from_the_spec(
    which: str, perception: str, request: pytest.FixtureRequest
) -> None:
    house: House = request.getfixturevalue(which)
    env = gym.make("gvdn/Dialog-v0", house=house, perception=perception)
    rng = np.random.default_rng(7)
    compared = misled = succeeded = 0
    for target in choose_targets(house):
        goals = {int(p) for p in target.poses}
        for v, vp in enumerate(house.viewpoints):
            view = int(rng.integers(N_VIEWS))
            for script in scripts(house, v, rng, perception):
                _, info = env.reset(
                    options={
                        "start_pose": (vp.id, view % 12, view // 12),
                        "target": target.category,
                    }
                )
                spec = SpecOperator(house, goals, v * N_VIEWS + view)
                for name in script:
                    _, _, terminated, truncated, info = env.step(
                        env.unwrapped.action_names.index(name)
                    )
                    spec.hear(name)
                    assert (terminated or truncated) == spec.over
                    if spec.over:
                        break
                assert info["commands"] == spec.commands
                assert info["success"] == spec.success
                assert info["believed_room"] == spec.believed
                assert info["true_room"] == spec.true_room
                assert info["visible"] == sayable_seen(house, v, perception)
                compared += 1
                misled += spec.believed not in (None, spec.true_room)
                succeeded += spec.success
    assert compared == 4 * 4 * house.n_viewpoints
    assert misled > 0 and succeeded > 0  # both kinds of ending were compared


def test_check_env(house_i: House) -> None:
    check_env(DialogEnv(house_i), skip_render_check=True)


def test_spaces_per_house(house_i: House, house_ii: House) -> None:
    for house, n, dim in ((house_i, 43, 110), (house_ii, 44, 112)):  # objects rule: one label fewer each
        env = DialogEnv(house)
        assert env.action_space.n == len(env.action_names) == n
        assert env.observation_space.shape == (dim,)


def test_reset_options_fix_pose_and_target(house_i: House) -> None:
    env = DialogEnv(house_i)
    vp = house_i.viewpoints[3]
    obs, info = env.reset(options={"start_pose": (vp.id, 2, 1), "target": "fireplace"})
    assert env.observation_space.contains(obs)
    assert info["true_room"] == vp.region and info["believed_room"] is None
    assert info["commands"] == [] and info["success"] is False and info["transcript"] == []
    assert env._session.operator.robot_pose == 3 * N_VIEWS + 12 + 2
    assert env._session.operator.target.category == "fireplace"
    env.reset(options={"start_pose": 5, "target": "fireplace"})
    assert env._session.operator.robot_pose == 5


def test_random_reset_draws_a_start_pose_of_a_target(house_ii: House) -> None:
    env = DialogEnv(house_ii)
    for seed in range(20):
        env.reset(seed=seed)
        op = env._session.operator
        assert op.target.category in {t.category for t in env.targets}
        assert op.robot_pose in set(op.target.start_poses.tolist())


def test_bad_options_raise_config_errors(house_i: House) -> None:
    env = DialogEnv(house_i)
    with pytest.raises(ConfigError):
        env.reset(options={"target": "unicorn"})
    with pytest.raises(ConfigError):
        env.reset(options={"start_pose": ("nope", 0, 1)})
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(env.action_space.n)


def test_info_through_a_dialog(house_i: House) -> None:
    env = DialogEnv(house_i, render_mode="ansi")
    v = house_i.viewpoint_index["c9e8dc09263e4d0da77d16de0ecddd39"]
    env.reset(options={"start_pose": v * N_VIEWS + 12 + 3, "target": "fireplace"})
    names = env.action_names
    _, r, terminated, truncated, info = env.step(names.index("greeting"))
    assert (r, terminated, truncated) == (-1.0, False, False)
    assert info["believed_room"] is None and info["commands"] == []
    _, r, terminated, truncated, info = env.step(
        names.index("inform(light)")
    )  # light: several rooms
    assert info["believed_room"] is None and not terminated
    _, r, terminated, truncated, info = env.step(names.index("inform(armchair)"))
    assert terminated and not truncated and r == 39.0
    assert info["commands"] == ["right", "right", "right"]
    assert info["success"] is True and info["believed_room"] == info["true_room"] == 4
    assert len(info["transcript"]) == 6 and info["transcript"][-1].startswith(
        "Operator: I think you are in the lounge"
    )
    assert info["utterances"] == info["transcript"][-2:]
    assert env.render().splitlines() == info["transcript"]
    with pytest.raises(RuntimeError):
        env.step(0)


def test_twenty_turns_truncate(house_i: House) -> None:
    env = DialogEnv(house_i)
    env.reset(seed=1)
    total, ended = 0.0, False
    for _ in range(20):
        assert not ended
        _, r, terminated, truncated, info = env.step(env.action_names.index("ok"))
        total += r
        ended = terminated or truncated
    assert truncated and not terminated and total == -40.0 and info["turn"] == 20


def test_closing_terminates(house_i: House) -> None:
    env = DialogEnv(house_i)
    env.reset(seed=2)
    _, r, terminated, truncated, info = env.step(env.action_names.index("closing"))
    assert terminated and not truncated and r == -21.0 and not info["success"]


# -- dialog activation in gvdn/Navigation-v0 -------------------------------------------------


def _lounge_start(house: House) -> tuple[str, int, int]:
    return ("c9e8dc09263e4d0da77d16de0ecddd39", 3, 1)


def test_navigation_rule_dialog_step(house_i: House) -> None:
    env = NavigationEnv(house_i, dialog="rule", noise=0.0)
    assert env.action_space.n == 6 and env.action_names[DIALOG_ACTION] == "dialog"
    _, info = env.reset(options={"target": "fireplace", "start_pose": _lounge_start(house_i)})
    _, reward, terminated, _, info = env.step(DIALOG_ACTION)
    assert info["commands"] == ["right", "right", "right"] and info["dialog_success"]
    assert info["dialog_turns"] == 2 and info["believed_room"] == info["true_room"] == 4
    assert info["transcript"][0] == "Robot: Hello! I am lost, could you help me?"
    assert reward == pytest.approx(env.rewards.dialog_ok) and not terminated
    assert info["pose"] == _lounge_start(house_i)  # a dialog does not move the robot


def test_navigation_dialog_policy_from_reset_option(house_i: House) -> None:
    calls: list[int] = []

    def closing_policy(state: np.ndarray, info: dict) -> int:
        calls.append(len(state))
        return info["action_names"].index("closing")

    env = NavigationEnv(house_i, dialog="learned", noise=0.0)
    env.reset(
        options={
            "target": "fireplace",
            "start_pose": _lounge_start(house_i),
            "dialog_policy": closing_policy,
        }
    )
    _, reward, _, _, info = env.step(DIALOG_ACTION)
    assert calls == [110] and info["dialog_turns"] == 1 and not info["dialog_success"]
    assert info["commands"] == [] and reward == pytest.approx(env.rewards.dialog_fail)


def test_navigation_without_dialog_has_no_dialog_action(house_i: House) -> None:
    env = NavigationEnv(house_i)
    env.reset(seed=0)
    assert env.action_space.n == 5
    with pytest.raises(ValueError):
        env.step(DIALOG_ACTION)


def test_navigation_keeps_misleading_commands(door_house_env: Callable[[], NavigationEnv]) -> None:
    env = door_house_env()
    env.reset(options={"target": "clock", "start_pose": ("door-nav-vp001", 0, 1)})
    _, reward, _, _, info = env.step(DIALOG_ACTION)
    assert info["believed_room"] == 1 != info["true_room"] == 0
    assert info["commands"] == ["right", "right", "forward"] and not info["dialog_success"]
    assert reward == pytest.approx(env.rewards.dialog_fail)


@pytest.fixture
def door_house_env() -> Callable[[], NavigationEnv]:
    """A navigation env on a two-room house whose kitchen sees the living room's lamp."""
    from gvdn.dialog import RuleDialogPolicy
    from gvdn.world.procedural import PlacedObject, build_house

    z = 1.5
    house = build_house(
        "door-nav",
        [(1.0, 2.5, z), (3.0, 2.5, z), (5.5, 2.5, z), (7.5, 2.5, z), (6.5, 1.0, z)],
        [0, 0, 1, 1, 1],
        [(0, 1), (1, 2), (2, 3), (2, 4), (3, 4)],
        ["kitchen", "living room"],
        [
            PlacedObject("lamp", 1, (4.6, 2.5, 1.5), 0.3),
            PlacedObject("clock", 1, (8.5, 2.5, 1.5), 0.3),
        ],
        {(0, 1), (1, 0)},
    )
    return lambda: NavigationEnv(
        house, dialog="rule", dialog_policy=RuleDialogPolicy(), noise=0.0, targets=["clock"]
    )
