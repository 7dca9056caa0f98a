"""The hierarchy's batched pieces agree with their one-robot definitions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gvdn.agents.hierarchy import BatchedTrigger, CommandQueues, TriggerConfig
from gvdn.dialog.rule_policy import RuleTrigger


@settings(max_examples=60, deadline=None)
@given(
    viewpoints=st.lists(st.integers(0, 3), min_size=1, max_size=25),
    pending=st.lists(st.booleans(), min_size=25, max_size=25),
    ask_first=st.booleans(),
    once=st.booleans(),
    cap=st.integers(0, 3),
)
def test_batched_trigger_matches_rule_trigger(
    viewpoints: list[int], pending: list[bool], ask_first: bool, once: bool, cap: int
) -> None:
    config = TriggerConfig(ask_first=ask_first, once_per_viewpoint=once, max_dialogs=cap)
    batched = BatchedTrigger(1, 4, config)
    single = RuleTrigger(ask_first=ask_first, once_per_viewpoint=once, max_dialogs=cap or None)
    for vp, busy in zip(viewpoints, pending, strict=False):
        fired = batched.fire(np.array([vp]), np.array([busy]))[0]
        assert fired == single.should_ask(str(vp), busy)


def test_trigger_reset_forgets_only_finished_robots() -> None:
    trigger = BatchedTrigger(2, 3, TriggerConfig())
    assert trigger.fire(np.array([0, 0]), np.zeros(2, dtype=bool)).tolist() == [True, True]
    trigger.reset(np.array([True, False]))
    assert trigger.fire(np.array([0, 0]), np.zeros(2, dtype=bool)).tolist() == [True, False]


def test_command_queues_pop_in_order_and_clear() -> None:
    queues = CommandQueues(3)
    queues.push(1, ("left", "forward", "forward"))
    assert queues.pending.tolist() == [False, True, False]
    out = [queues.pop(queues.pending).tolist() for _ in range(3)]
    assert out == [[0], [4], [4]]
    assert not queues.pending.any()
    queues.push(2, ("up",))
    queues.clear(np.array([False, False, True]))
    assert not queues.pending.any()
