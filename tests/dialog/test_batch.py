"""`DialogBatch` plays exactly the dialogs `DialogSession` plays: replies, states, rewards, ends.

Every (target, viewpoint) of both real houses, with the scripts of the hand-written operator test
(RBD-like, every category, the visible ones backwards, random acts), run as one batch of
dialogs in lockstep and one session at a time.
"""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.dialog.acts import action_names
from gvdn.dialog.batch import DialogBatch
from gvdn.dialog.operator import OperatorConfig, plan_commands, representative_pose
from gvdn.dialog.session import DialogSession
from gvdn.dialog.state import visible_categories
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import choose_targets, make_target
from gvdn.dialog.vocabulary import dialog_vocabulary


def _scripts(house: House, v: int, rng: np.random.Generator, perception: str) -> list[list[str]]:
    names = action_names(dialog_vocabulary(house))
    seen = [c for c in visible_categories(house, v, perception) if c in dialog_vocabulary(house)]
    return [
        ["greeting", *[f"inform({c})" for c in seen], "request_next_act", "thanks", "closing"],
        [f"inform({c})" for c in dialog_vocabulary(house)] + ["ok"] * 20,
        ["you_just_said", "not_clear", *[f"inform({c})" for c in reversed(seen)], "closing"],
        [names[i] for i in rng.integers(len(names), size=20)],
        ["thanks", "ok", "request_next_act", "you_just_said"] * 5,
    ]


def _compare(house: House, config: OperatorConfig | None = None, perception: str = "line-of-sight") -> int:
    names = action_names(dialog_vocabulary(house))
    rng = np.random.default_rng(3)
    targets = choose_targets(house)
    cases = []
    for t, target in enumerate(targets):
        for v in range(house.n_viewpoints):
            pose = v * N_VIEWS + int(rng.integers(N_VIEWS))
            cases += [(t, pose, [names.index(a) for a in s]) for s in _scripts(house, v, rng, perception)]
    batch = DialogBatch(house, targets, len(cases), config, record=True, perception=perception)
    rows = np.arange(len(cases))
    batch.start(rows, np.array([c[1] for c in cases]), np.array([c[0] for c in cases]))
    sessions = [DialogSession(house, targets[t], pose, config, perception=perception) for t, pose, _ in cases]
    for turn in range(max(len(c[2]) for c in cases)):
        live = [r for r in range(len(cases)) if not batch.done[r] and turn < len(cases[r][2])]
        if not live:
            break
        acts = np.array([cases[r][2][turn] for r in live])
        rewards = batch.step(np.array(live), acts)
        for r, a, reward in zip(live, acts.tolist(), rewards.tolist(), strict=True):
            s = sessions[r]
            assert s.step(a) == reward
            np.testing.assert_array_equal(batch.vectors[r], s.observation(), err_msg=f"case {r}")
            assert batch.done[r] == s.done
    for r, s in enumerate(sessions):
        assert batch.result(r) == s.result(), f"case {r}: {cases[r]}"
        assert batch.history[r] == s.history
    return len(cases)


def test_batch_equals_sessions_in_the_door_house(door_house: House) -> None:
    assert _compare(door_house) == 5 * len(choose_targets(door_house)) * door_house.n_viewpoints


@pytest.mark.parametrize(("max_commands", "perception"), [(3, "line-of-sight"), (1, "annotated")])
def test_batch_equals_sessions_in_the_real_houses(real_house: House, max_commands: int,
                                                   perception: str) -> None:  # fmt: skip
    config = OperatorConfig(max_commands=max_commands, max_turns=12 if max_commands == 1 else 20)
    assert _compare(real_house, config, perception) == 5 * 4 * real_house.n_viewpoints


def test_commands_table_is_the_operators_plan(real_house: House) -> None:
    """`plan_commands` (from the table) walks a shortest path: each command brings the target
    one action closer, from true poses and representative poses alike."""
    from gvdn.world.navigation import transitions

    table = transitions(real_house).next_pose
    for target in choose_targets(real_house):
        starts = [*range(0, real_house.n_poses, 7)]
        starts += [p for r in range(len(real_house.rooms)) if (p := representative_pose(real_house, r))]
        for start in starts:
            commands = plan_commands(real_house, target, start, 3)
            d = int(target.distance[start])
            assert len(commands) == (min(d, 3) if d < 32767 else 0)
            pose = start
            for name in commands:
                nxt = int(table[pose, ["left", "right", "up", "down", "forward"].index(name)])
                assert target.distance[nxt] == target.distance[pose] - 1
                pose = nxt


def test_reused_rows_start_fresh(door_house: House) -> None:
    target = make_target(door_house, "clock")
    batch = DialogBatch(door_house, [target], 1, perception="annotated")
    names = action_names(dialog_vocabulary(door_house))
    batch.start(np.array([0]), np.array([N_VIEWS]), np.array([0]))
    batch.step(np.array([0]), np.array([names.index("inform(sink)")]))
    assert batch.done[0] and batch.success[0]
    batch.start(np.array([0]), np.array([N_VIEWS]), np.array([0]))
    fresh = DialogSession(door_house, target, N_VIEWS, perception="annotated")
    np.testing.assert_array_equal(batch.vectors[0], fresh.observation())
    assert not batch.done[0] and batch.result(0).turns == 0
