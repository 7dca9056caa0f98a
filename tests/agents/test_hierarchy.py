"""The coordinator's precedence (commands, then the RBD trigger, then the policy) and its
dialogs, and the command queues the FollowCommands wrapper shares."""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.agents.base import Logs, Transitions
from gvdn.agents.hierarchy import DIALOG, Coordinator
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.rule_policy import TriggerConfig
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.commands import CommandQueues
from gvdn.world.features import feature_table
from gvdn.world.house import N_VIEWS, House
from gvdn.world.task import choose_targets

UP = 2


class Always:
    """A central policy that always says ``action``."""

    n_seeds = 1

    def __init__(self, action: int) -> None:
        self.action = action

    def act(self, obs: np.ndarray, seeds: np.ndarray, explore: bool, progress: float,
            context: Any = None) -> np.ndarray:  # fmt: skip
        return np.full(len(obs), self.action, dtype=np.int64)

    def observe(self, step: Transitions) -> None: ...
    def end_episodes(self, navigation: np.ndarray, dialogs: np.ndarray) -> None: ...
    def update(self) -> Logs:
        return {}
    def state_dict(self) -> list[dict[str, Any]]:
        return [{}]
    def load_state_dict(self, states: list[dict[str, Any]]) -> None: ...


def _coordinator(house: House, trigger: TriggerConfig | None) -> Coordinator:
    envs = BatchedNavigation(house, choose_targets(house), feature_table(house), 3, noise=0.0)
    return Coordinator(envs, Always(UP), RuleDialogAgent(house, 1), trigger=trigger)


def test_commands_then_trigger_then_policy(small_house: House) -> None:
    coord = _coordinator(small_house, TriggerConfig())
    envs = coord.envs
    envs.set_episodes(np.zeros(3, dtype=np.int64), np.array([0, N_VIEWS, 2 * N_VIEWS]))
    coord.trigger.asked[2, 2] = True  # robot 2 has asked at its viewpoint already
    coord.trigger.first[:] = False
    coord.queues.push(0, ("left", "forward"))  # robot 0 has the operator's commands
    decision = coord.decide(envs.observations(), explore=False, progress=0.0)
    assert decision.actions.tolist() == [0, DIALOG, UP]  # command, trigger, policy
    assert decision.commanded.tolist() == [True, False, False]
    assert decision.triggered.tolist() == [False, True, False]
    assert decision.learn.tolist() == [True, False, True]
    # a pending command also keeps the trigger quiet at a new viewpoint
    coord.trigger.reset()
    decision = coord.decide(envs.observations(), explore=False, progress=0.0)
    assert decision.actions.tolist() == [4, DIALOG, DIALOG]


def test_without_trigger_the_policy_decides(small_house: House) -> None:
    coord = _coordinator(small_house, None)
    decision = coord.decide(coord.envs.observations(), explore=False, progress=0.0)
    assert decision.actions.tolist() == [UP] * 3 and not decision.triggered.any()


def test_talk_queues_the_operators_commands(small_house: House) -> None:
    coord = _coordinator(small_house, TriggerConfig())
    actions = np.array([DIALOG, UP, DIALOG])
    outcome = coord.talk(actions, explore=False, progress=0.0, learn=False)
    assert outcome.asked.tolist() == [True, False, True] and outcome.per_seed.tolist() == [2]
    batch = coord.dialogs
    for r in (0, 2):
        assert outcome.turns[r] == batch.turn[r] > 0
        assert coord.queues.remaining(r) == batch.n_commands[r]
    assert outcome.turns[1] == 0 and coord.queues.remaining(1) == 0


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


class CountingScript(RuleDialogAgent):
    """The rule dialog, counting its act calls and the houses of each call's rows."""

    calls: list[int]

    def act(self, obs: np.ndarray, seeds: np.ndarray, explore: bool, progress: float,
            context: Any = None) -> np.ndarray:  # fmt: skip
        self.calls.append(len(obs))
        return super().act(obs, seeds, explore, progress, context)


def test_the_dialogs_of_every_house_go_to_the_dialog_agent_as_one_batch_per_turn() -> None:
    """Robots of three houses ask in one step: each turn is one act call over all of them (not
    one per house), and every dialog ends as the one-house batch plays it."""
    from gvdn.dialog.vocabulary import dialog_vocabulary
    from gvdn.envs.rules import World
    from gvdn.world.procedural import generate_house

    houses = [generate_house(s) for s in (11, 12, 14)]
    targets = [tuple(choose_targets(h)) for h in houses]
    world = World(tuple(houses), tuple(targets), tuple(feature_table(h) for h in houses))
    vocabulary = dialog_vocabulary(houses)
    envs = BatchedNavigation(world, None, None, 6, noise=0.0)
    first = np.concatenate([[0], np.cumsum([len(t) for t in targets])[:-1]])
    robots_house = np.array([0, 1, 2, 0, 1, 2])
    envs.set_episodes(first[robots_house], world.pose_offset[robots_house] + N_VIEWS * np.arange(6) // 2)
    script = CountingScript(houses, 1, vocabulary=vocabulary)
    script.calls = []
    coord = Coordinator(envs, Always(DIALOG), script, vocabulary=vocabulary)
    outcome = coord.talk(np.full(6, DIALOG), explore=False, progress=0.0, learn=False)
    assert script.calls[0] == 6 and len(script.calls) == int(outcome.turns.max())
    for h in range(3):  # the same dialogs as each house's robots alone
        alone = BatchedNavigation(World((houses[h],), (targets[h],), (feature_table(houses[h]),)), None, None, 2,
                                  noise=0.0)  # fmt: skip
        alone.set_episodes(np.zeros(2, dtype=np.int64), (envs.poses[robots_house == h] - world.pose_offset[h]))
        single = Coordinator(alone, Always(DIALOG), RuleDialogAgent(houses[h], 1, vocabulary=vocabulary),
                             vocabulary=vocabulary)  # fmt: skip
        mine = single.talk(np.full(2, DIALOG), explore=False, progress=0.0, learn=False)
        assert mine.turns.tolist() == outcome.turns[robots_house == h].tolist()
        assert mine.success.tolist() == outcome.success[robots_house == h].tolist()
