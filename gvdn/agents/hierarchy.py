"""The hierarchy of the paper (Algorithms 1–2) for a batch of robots.

The central agent picks a locomotive action or the dialog activation; a dialog activation runs
the dialog agent against the operator (Algorithm 2), and the operator's advised commands are
then executed deterministically before the central policy decides again (Eq. 3). The RBD
baselines replace the central agent's dialog decision by `RuleTrigger`'s rule. `Coordinator`
combines these for every robot of a `BatchedNavigation` (all seeds of a group at once): the
precedence is commands, then the trigger, then the policy. The queues and the trigger are the
classes the one-robot wrappers use (`FollowCommands`, `AskByRule`), and the dialogs are played
by `DialogBatch`, with the operator's rules of `gvdn.dialog.operator`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import Agent, Transitions
from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.memory import DialogMemory
from gvdn.dialog.batch import DialogBatch, play_lockstep
from gvdn.dialog.operator import OperatorConfig, localization_error_m
from gvdn.dialog.rule_policy import RuleTrigger, TriggerConfig
from gvdn.dialog.session import DialogResult, DialogRewards, OperatorFactory, misled
from gvdn.dialog.session_batch import SessionBatch
from gvdn.dialog.visible import DialogHelp
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.commands import CommandQueues, decide
from gvdn.errors import ConfigError
from gvdn.world.house import N_VIEWS
from gvdn.world.navigation import DIALOG_ACTION

DIALOG = DIALOG_ACTION
"""the central action that starts a dialog (`gvdn.world.navigation.DIALOG_ACTION`)"""


@dataclass
class StepDecision:
    """What the coordinator decided for one batched step."""

    actions: NDArray[np.int64]
    """the actions to step: the policy's, with commands and triggered dialogs substituted"""
    learn: NDArray[np.bool_]
    """rows the central agent is accountable for (not a dialog forced by the trigger)"""
    commanded: NDArray[np.bool_]
    """which robots executed an operator command instead of the policy's choice"""
    triggered: NDArray[np.bool_]
    """which robots' dialog was started by the RBD trigger"""


@dataclass
class DialogOutcome:
    """The dialogs started in one step."""

    asked: NDArray[np.bool_]
    """which robots talked"""
    success: NDArray[np.bool_]
    """per robot (False where no dialog ran)"""
    turns: NDArray[np.int64]
    per_seed: NDArray[np.int64]
    """dialogs per seed"""
    misled: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """per robot: the operator settled on a room that is not the robot's (its commands mislead)"""
    repeats: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """per robot: its turns that repeat an act it already said in the dialog"""
    localization_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """per robot: how far the operator's room guess is from it (`localization_error_m`; NaN:
    no guess). Scoring only: it reads the truth"""
    n_commands: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """per robot: the commands the operator gave (what the robot hears; `gvdn.dialog.visible`)"""
    results: dict[int, DialogResult] = field(default_factory=dict)
    """robot → its dialog, with the transcript (only when the coordinator records)"""


@dataclass
class HierarchyStep:
    """What one `Coordinator.step` did."""

    decision: StepDecision
    actions: NDArray[np.int64]
    """the actions stepped"""
    asked: NDArray[np.bool_]
    outcome: DialogOutcome | None
    """the dialogs, None when nobody asked"""
    poses_before: NDArray[np.int64]
    rewards: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]


class Coordinator:
    """Combines central policy, command queues, trigger and dialog agent for every robot."""

    def __init__(
        self,
        envs: BatchedNavigation,
        central: Agent,
        dialog: Agent | None,
        *,
        trigger: TriggerConfig | None = None,
        operator: OperatorConfig | None = None,
        dialog_rewards: DialogRewards | None = None,
        record_dialogs: bool = False,
        operator_factory: OperatorFactory | None = None,
        vocabulary: tuple[str, ...] | None = None,
        hearing: list[np.random.Generator] | None = None,
        memory: bool = False,
        help_rule: str | None = None,
    ) -> None:
        """``hearing``: one generator per seed for what the operator mishears (needed when the
        operator config's NLU errors are on, `gvdn.dialog.hearing`); ``memory``: keep each
        robot's `DialogMemory` and append it to the central agent's observation
        (`observation`; the ``+memory`` methods); ``help_rule``: how the trigger and the memory
        judge a dialog's help (`gvdn.dialog.visible`; default the trigger config's ``help``,
        ``"oracle"`` only for the named upper references)."""
        self.envs = envs
        self.central = central
        self.dialog = dialog
        self.operator = operator or OperatorConfig()
        self.seeds = envs.stream
        self.n_seeds = len(envs.rngs)
        self.queues = CommandQueues(envs.n_envs, self.operator.max_commands)
        self.trigger = (
            RuleTrigger(envs.n_envs, envs.world.n_viewpoints, trigger) if trigger is not None else None
        )
        self.dialog_rewards = dialog_rewards or DialogRewards()
        self.operator_factory = operator_factory
        if operator_factory is not None and (len(envs.houses) > 1 or vocabulary not in (None, dialog_vocabulary(envs.house, self.operator.vocabulary))):
            raise ConfigError("other operators (logged people) play dialogs of one house in its own vocabulary")
        self.pose_offset = envs.rules.pose_offset
        offsets = envs.rules.viewpoint_offset()
        if self.operator.mishears and hearing is None:
            raise ConfigError("the operator mishears (slot_error/intent_error > 0): give one generator per seed")
        self.hearing = hearing
        self.dialog_batches: list[DialogBatch] | list[SessionBatch]
        if operator_factory is None:
            self.dialog_batches = [
                DialogBatch(h, envs.targets, envs.n_envs, self.operator, self.dialog_rewards,
                            record=record_dialogs, vocabulary=vocabulary, viewpoint_offset=int(offsets[i]),
                            perception=envs.perception)
                for i, h in enumerate(envs.houses)
            ]  # fmt: skip
            for batch in self.dialog_batches:
                batch.objs_by_size = reads_size_rank(dialog)
                batch.hearing.rngs = list(hearing or [])
        else:  # operators that are objects (logged people): one session per dialog, same loop
            self.dialog_batches = [
                SessionBatch(envs.house, envs.targets, envs.n_envs, self.operator, self.dialog_rewards,
                             operator_factory, perception=envs.perception, objs_by_size=reads_size_rank(dialog),
                             hearing=hearing or [])
            ]  # fmt: skip
        self.dialogs = self.dialog_batches[0]
        self.memory = DialogMemory(envs.n_envs, envs.world.n_viewpoints, envs.max_steps) if memory else None
        self.help = DialogHelp(envs.n_envs, help_rule or (trigger or TriggerConfig()).help)
        """what the robot can tell of its dialogs: the trigger and the memory read only this"""

    def observation(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """What the central agent sees of the envs' observations ``obs``: as they are, or with
        the dialog memory appended (``memory``)."""
        if self.memory is None:
            return obs
        return self.memory.augment(obs, self.envs.poses // N_VIEWS)

    def decide(self, obs: NDArray[np.float32], explore: bool, progress: float) -> StepDecision:
        """Eq. 3 plus the trigger: commands first, then the rule trigger, then the policy
        (`gvdn.envs.commands.decide`, the wrappers' and the web episode's rule too)."""
        policy = self.central.act(obs, self.seeds, explore, progress)
        actions, pending, triggered = decide(policy, self.queues, self.trigger, self.envs.poses // N_VIEWS)
        return StepDecision(actions, ~triggered, pending, triggered)

    def step(
        self,
        obs: NDArray[np.float32],
        explore: bool,
        progress: float,
        learn: bool,
        live: NDArray[np.bool_] | None = None,
    ) -> HierarchyStep:
        """The one hierarchy step (docs/design.md §14) of every robot: pending commands →
        trigger → policy (`decide`) → dialogs (`talk`, with ``learn`` the dialog agent observes
        their turns) → move (`BatchedNavigation.step`: noise, success, truncation, rewards).
        Robots outside ``live`` (an evaluation's finished episodes) step ``left`` and talk not.
        Training and evaluation call it; it does not reset ended episodes."""
        decision = self.decide(obs, explore=explore, progress=progress)
        actions = decision.actions if live is None else np.where(live, decision.actions, 0)
        asked = actions == DIALOG
        outcome = self.talk(actions, explore, progress, learn=learn) if asked.any() else None
        before = self.envs.poses.copy()
        viewpoints = before // N_VIEWS
        helped = np.zeros(len(asked), dtype=bool)
        if outcome is not None:  # what the robot can tell: commands, not the true success
            helped = self.help.after_dialog(asked, outcome.n_commands, viewpoints, outcome.success)
            if self.trigger is not None:
                self.trigger.helped(helped, viewpoints)
        # the reward may read the truth: it trains, it does not act
        rewards, terminated, truncated = self.envs.step(actions, outcome.success if outcome else None)
        failed_rows, failed_at = self.help.after_move(decision.commanded & ~asked, before, self.envs.poses)
        if self.trigger is not None:
            self.trigger.failed(failed_rows, failed_at)
        if self.memory is not None:
            self.memory.record(viewpoints, self.envs.poses // N_VIEWS, asked, helped)
            self.memory.mark_failed(failed_rows, failed_at)
        return HierarchyStep(decision, actions, asked, outcome, before, rewards, terminated, truncated)

    def talk(self, actions: NDArray[np.int64], explore: bool, progress: float, learn: bool) -> DialogOutcome:
        """Algorithm 2 for every robot that asked: the dialogs run in lockstep, one batched
        decision per turn; with ``learn`` each turn goes to the dialog agent. The operator's
        commands are queued."""
        n = self.envs.n_envs
        asked = actions == DIALOG
        robots = np.flatnonzero(asked)
        outcome = DialogOutcome(asked, np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64),
                                np.bincount(self.seeds[robots], minlength=self.n_seeds),
                                np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64),
                                np.full(n, np.nan), np.zeros(n, dtype=np.int64))  # fmt: skip
        if robots.size == 0:
            return outcome
        if self.dialog is None:
            raise RuntimeError("a dialog was requested but the method has no dialog agent")
        self._play(robots, outcome, explore, progress, learn)
        return outcome

    def _play(self, robots: NDArray[np.int64], outcome: DialogOutcome, explore: bool, progress: float,
              learn: bool) -> None:  # fmt: skip
        """The dialogs of ``robots``, every house's at once (`play_lockstep`: one decision of
        the dialog agent per turn over all houses)."""
        envs = self.envs
        houses = envs.house_index[robots]
        parts = []
        for h in np.unique(houses).tolist():
            mine = robots[houses == h]
            batch = self.dialog_batches[h]
            batch.start(mine, envs.poses[mine] - int(self.pose_offset[h]), envs.target_index[mine], self.seeds[mine])
            parts.append((batch, mine, self.seeds))
        dialog = self.dialog
        assert dialog is not None
        played = play_lockstep(parts, lambda states, seeds, context: dialog.act(states, seeds, explore, progress, context))
        if learn and played:  # every turn of the step at once, in the order played
            rows = np.concatenate([t.rows for t in played])
            ones = np.ones(len(rows), dtype=bool)
            dialog.observe(Transitions(
                seeds=self.seeds[rows], obs=np.concatenate([t.states for t in played]),
                actions=np.concatenate([t.actions for t in played]),
                rewards=np.concatenate([t.rewards for t in played]),
                next_obs=np.concatenate([t.next_states for t in played]),
                terminated=np.concatenate([t.done for t in played]), truncated=~ones, learn=ones, chosen=ones,
            ))  # fmt: skip
        for batch, mine, _ in parts:
            outcome.success[mine] = batch.success[mine]
            outcome.turns[mine] = batch.turn[mine]
            outcome.misled[mine] = misled(batch.believed[mine], batch.true_room[mine])
            outcome.repeats[mine] = batch.repeats[mine]
            outcome.n_commands[mine] = batch.n_commands[mine]
            outcome.localization_m[mine] = localization_error_m(batch.house, batch.believed[mine],
                                                                batch.true_room[mine], batch.viewpoints[mine])  # fmt: skip
            for r in mine.tolist():
                if batch.n_commands[r]:
                    self.queues.push(r, batch.commands[r, : batch.n_commands[r]])
                if batch.record:
                    outcome.results[r] = batch.result(r)

    def episodes_ended(self, done: NDArray[np.bool_]) -> None:
        """Forget the commands and trigger memory of robots whose episode ended."""
        self.queues.clear(done)
        if self.trigger is not None:
            self.trigger.reset(done)
        if self.memory is not None:
            self.memory.reset(done)
        self.help.reset(done)

    def state_dict(self, stream: int) -> dict[str, Any]:
        """One seed's queues and trigger memory."""
        rows = self.seeds == stream
        state: dict[str, Any] = {k: v[rows] for k, v in self.queues.state_dict().items()}
        if self.trigger is not None:
            state["trigger"] = {k: v[rows] for k, v in self.trigger.state_dict().items()}
        if self.memory is not None:
            state["memory"] = self.memory.state_dict(rows)
        state["help"] = self.help.state_dict(rows)
        return state

    def load_state_dict(self, stream: int, state: dict[str, Any]) -> None:
        """Restore one seed's queues and trigger memory."""
        rows = self.seeds == stream
        for name in CommandQueues._state_fields:
            getattr(self.queues, name)[rows] = np.asarray(state[name])
        if self.trigger is not None:
            for name, value in state["trigger"].items():
                getattr(self.trigger, name)[rows] = np.asarray(value)
        if self.memory is not None:
            self.memory.load_state_dict(rows, state["memory"])
        self.help.load_state_dict(rows, state.get("help", {}))
