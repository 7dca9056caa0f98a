"""The hierarchy of the paper (Algorithms 1–2) for a batch of environments.

The central agent picks a locomotive action or the dialog activation; a dialog activation runs
the dialog agent against the operator (Algorithm 2) and the operator's advised commands are
then executed deterministically before the central policy decides again (Eq. 3). The RBD
baselines replace the central agent's dialog decision by `RuleTrigger`'s rule. This module holds
the pieces, batched over N robots: pending-command queues, the batched trigger, dialog agents
(learned DQN or the rule script) and the `Coordinator` that combines them each step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.dqn import DQNAgent
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import DialogRewards, DialogSession
from gvdn.envs.batched import BatchedNavigation
from gvdn.world.house import N_VIEWS
from gvdn.world.navigation import MOVE_NAMES, N_MOVES

DIALOG = N_MOVES
_MOVE_INDEX = {name: i for i, name in enumerate(MOVE_NAMES)}


class CentralAgent(Protocol):
    """What the coordinator needs of a central agent (DQN or A2C adapter)."""

    def select(self, obs: NDArray[np.float32], explore: bool, progress: float) -> NDArray[np.int64]:
        """Actions for a batch of observations."""
        ...


class _ArrayState:
    """``state_dict`` / ``load_state_dict`` for state that is a few numpy arrays."""

    _state_fields: tuple[str, ...] = ()

    def state_dict(self) -> dict[str, Any]:
        """Copies of the state arrays."""
        return {name: getattr(self, name).copy() for name in self._state_fields}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the state arrays in place."""
        for name in self._state_fields:
            getattr(self, name)[:] = state[name]


class CommandQueues(_ArrayState):
    """Per robot, the operator's commands still to execute (at most ``capacity``)."""

    _state_fields = ("actions", "length", "head")

    def __init__(self, n_envs: int, capacity: int = 3) -> None:
        self.actions = np.zeros((n_envs, max(1, capacity)), dtype=np.int64)
        self.length = np.zeros(n_envs, dtype=np.int64)
        self.head = np.zeros(n_envs, dtype=np.int64)

    @property
    def pending(self) -> NDArray[np.bool_]:
        """Which robots have a command to execute."""
        return self.head < self.length

    def push(self, env: int, commands: tuple[str, ...]) -> None:
        """Queue a dialog's commands for one robot (replacing what was left)."""
        n = min(len(commands), self.actions.shape[1])
        self.actions[env, :n] = [_MOVE_INDEX[c] for c in commands[:n]]
        self.length[env], self.head[env] = n, 0

    def pop(self, mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        """The next command of each robot in ``mask`` (advancing their queues)."""
        idx = np.flatnonzero(mask)
        out = self.actions[idx, self.head[idx]]
        self.head[idx] += 1
        return out

    def clear(self, mask: NDArray[np.bool_]) -> None:
        """Forget the commands of robots whose episode ended."""
        self.length[mask] = 0
        self.head[mask] = 0



@dataclass(frozen=True)
class TriggerConfig:
    """The RBD trigger (SPEC §5; see `gvdn.dialog.rule_policy.RuleTrigger`)."""

    ask_first: bool = True
    """ask on the episode's first step (VNLA's ask_first)"""
    once_per_viewpoint: bool = True
    """ask at most once per viewpoint and episode (HANNA's already_asked)"""
    max_dialogs: int = 0
    """cap on dialogs per episode, 0 = none"""


class BatchedTrigger(_ArrayState):
    """`RuleTrigger` for N robots at once (a test checks the two agree)."""

    _state_fields = ("asked", "dialogs", "first")

    def __init__(self, n_envs: int, n_viewpoints: int, config: TriggerConfig) -> None:
        self.config = config
        self.asked = np.zeros((n_envs, n_viewpoints), dtype=bool)
        self.dialogs = np.zeros(n_envs, dtype=np.int64)
        self.first = np.ones(n_envs, dtype=bool)

    def fire(self, viewpoints: NDArray[np.int64], pending: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Which robots start a dialog now (call once per central decision)."""
        rows = np.arange(len(viewpoints))
        ask = ~pending & ~(self.first & (not self.config.ask_first))
        if self.config.once_per_viewpoint:
            ask &= ~self.asked[rows, viewpoints]
        if self.config.max_dialogs > 0:
            ask &= self.dialogs < self.config.max_dialogs
        self.asked[rows[ask], viewpoints[ask]] = True
        self.dialogs += ask
        self.first[:] = False
        return ask

    def reset(self, mask: NDArray[np.bool_]) -> None:
        """New episodes where ``mask`` is set."""
        self.asked[mask] = False
        self.dialogs[mask] = 0
        self.first[mask] = True



@dataclass
class DialogOutcome:
    """The result of the dialogs started in one step."""

    success: NDArray[np.bool_]
    """per robot (False where no dialog ran)"""
    commands: dict[int, tuple[str, ...]]
    turns: NDArray[np.int64]


class DialogAgent(Protocol):
    """What plays the robot's side of a batch of dialogs."""

    def choose(
        self, sessions: list[DialogSession], states: NDArray[np.float32], explore: bool
    ) -> NDArray[np.int64]:
        """One dialog action per active session."""
        ...

    def record(
        self,
        states: NDArray[np.float32],
        actions: NDArray[np.int64],
        rewards: NDArray[np.float64],
        next_states: NDArray[np.float32],
        done: NDArray[np.bool_],
    ) -> None:
        """Store the robot's dialog turns (s, a, r, s', done)."""
        ...

    def end_dialogs(self, n: int) -> None:
        """``n`` dialog episodes ended (target-network bookkeeping)."""
        ...


class RuleDialogAgent:
    """The RBD script as a dialog agent (learns nothing)."""

    def __init__(self, policy: RuleDialogPolicy | None = None) -> None:
        self.policy = policy or RuleDialogPolicy()

    def choose(
        self, sessions: list[DialogSession], states: NDArray[np.float32], explore: bool
    ) -> NDArray[np.int64]:
        """The script's next act for each session."""
        return np.array(
            [self.policy(states[i], s.info()) for i, s in enumerate(sessions)], dtype=np.int64
        )

    def record(self, *args: Any) -> None:
        """Nothing to learn."""

    def end_dialogs(self, n: int) -> None:
        """Nothing to count."""


@dataclass(frozen=True)
class DialogLearning:
    """How the dialog DQN explores and learns (values the paper omits: our choices)."""

    eps_start: float = 1.0
    """initial ε of the dialog agent (our choice)"""
    eps_end: float = 0.05
    """final ε (our choice)"""
    eps_decay_fraction: float = 0.3
    """fraction of the training budget over which ε decays (our choice)"""


class LearnedDialogAgent:
    """The dialog DQN (paper A.2) playing and storing dialogs."""

    def __init__(self, dqn: DQNAgent, learning: DialogLearning | None = None) -> None:
        self.dqn = dqn
        self.learning = learning or DialogLearning()
        self.progress = 0.0
        self.dialog_episodes = 0
        self.turns_since_update = 0
        self._since_sync = 0

    def epsilon(self) -> float:
        """Current ε."""
        c = self.learning
        t = min(1.0, self.progress / c.eps_decay_fraction) if c.eps_decay_fraction > 0 else 1.0
        return c.eps_start + t * (c.eps_end - c.eps_start)

    def choose(
        self, sessions: list[DialogSession], states: NDArray[np.float32], explore: bool
    ) -> NDArray[np.int64]:
        """ε-greedy (greedy when not exploring) actions from the dialog Q-network."""
        return self.dqn.act(states, self.epsilon() if explore else 0.0)

    def record(
        self,
        states: NDArray[np.float32],
        actions: NDArray[np.int64],
        rewards: NDArray[np.float64],
        next_states: NDArray[np.float32],
        done: NDArray[np.bool_],
    ) -> None:
        """Algorithm 2 line 6: add each turn to B^D."""
        self.dqn.buffer.add(states, actions, rewards, next_states, done)
        self.turns_since_update += len(actions)

    def update(self) -> dict[str, float]:
        """Train on B^D: ``steps_per_frame`` minibatch steps per turn collected since last time."""
        turns, self.turns_since_update = self.turns_since_update, 0
        return self.dqn.update(frames=turns) if turns else {}

    def end_dialogs(self, n: int) -> None:
        """Count dialog episodes; sync the target network every ``target_every_episodes``."""
        self.dialog_episodes += n
        self._since_sync += n
        if self._since_sync >= self.dqn.config.target_every_episodes:
            self.dqn.sync_target()
            self._since_sync = 0

    def state_dict(self) -> dict[str, Any]:
        """DQN state and counters."""
        return {
            "dqn": self.dqn.state_dict(),
            "dialog_episodes": self.dialog_episodes,
            "turns_since_update": self.turns_since_update,
            "since_sync": self._since_sync,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore."""
        self.dqn.load_state_dict(state["dqn"])
        self.dialog_episodes = int(state["dialog_episodes"])
        self.turns_since_update = int(state["turns_since_update"])
        self._since_sync = int(state["since_sync"])


def run_dialogs(
    envs: BatchedNavigation,
    robots: NDArray[np.int64],
    agent: DialogAgent,
    explore: bool,
    record: bool,
    operator: OperatorConfig | None = None,
    rewards: DialogRewards | None = None,
) -> DialogOutcome:
    """Algorithm 2 for several robots at once: dialogs run in lockstep, one batched decision
    per turn; each robot's (s, a, r, s') turns go to the dialog agent when ``record``."""
    n = envs.n_envs
    outcome = DialogOutcome(np.zeros(n, dtype=bool), {}, np.zeros(n, dtype=np.int64))
    if robots.size == 0:
        return outcome
    sessions = [
        DialogSession(
            envs.house,
            envs.targets[envs.target_index[r]],
            int(envs.poses[r]),
            operator,
            rewards,
            perception=envs.perception,
        )
        for r in robots
    ]
    states = np.stack([s.observation() for s in sessions])
    active = list(range(len(sessions)))
    while active:
        actions = agent.choose([sessions[i] for i in active], states[active], explore)
        turn_rewards = np.array(
            [sessions[i].step(int(a)) for i, a in zip(active, actions, strict=True)]
        )
        next_states = np.stack([sessions[i].observation() for i in active])
        done = np.array([sessions[i].done for i in active])
        if record:
            agent.record(states[active], actions, turn_rewards, next_states, done)
        states[active] = next_states
        active = [i for i, d in zip(active, done, strict=True) if not d]
    if record:
        agent.end_dialogs(len(sessions))
    for r, s in zip(robots, sessions, strict=True):
        result = s.result()
        outcome.success[r] = result.success
        outcome.turns[r] = result.turns
        if result.commands:
            outcome.commands[int(r)] = result.commands
    return outcome


@dataclass
class StepDecision:
    """What the coordinator decided for one batched step."""

    actions: NDArray[np.int64]
    """the actions to step: the policy's, with commands and triggered dialogs substituted"""
    stored: NDArray[np.bool_]
    """which transitions belong to the central agent's action space (to learn from)"""
    commanded: NDArray[np.bool_]
    """which robots executed an operator command instead of the policy's choice"""


class Coordinator:
    """Combines central policy, command queues, trigger and dialog agent for N robots."""

    def __init__(
        self,
        envs: BatchedNavigation,
        central: CentralAgent,
        dialog: DialogAgent | None,
        *,
        central_dialog_action: bool,
        trigger: TriggerConfig | None = None,
        operator: OperatorConfig | None = None,
        dialog_rewards: DialogRewards | None = None,
    ) -> None:
        self.envs = envs
        self.central = central
        self.dialog = dialog
        self.central_dialog_action = central_dialog_action
        self.operator = operator or OperatorConfig()
        self.dialog_rewards = dialog_rewards or DialogRewards()
        self.queues = CommandQueues(envs.n_envs, self.operator.max_commands)
        self.trigger = (
            BatchedTrigger(envs.n_envs, envs.house.n_viewpoints, trigger)
            if trigger is not None
            else None
        )

    def decide(self, obs: NDArray[np.float32], explore: bool, progress: float) -> StepDecision:
        """Eq. 3 plus the trigger: commands first, then the rule trigger, then the policy."""
        actions = self.central.select(obs, explore, progress).copy()
        pending = self.queues.pending
        if pending.any():
            actions[pending] = self.queues.pop(pending)
        stored = np.ones(len(actions), dtype=bool)
        if self.trigger is not None:
            ask = self.trigger.fire(self.envs.poses // N_VIEWS, pending)
            actions[ask] = DIALOG
            stored &= ~ask
        return StepDecision(actions, stored, pending)

    def talk(self, actions: NDArray[np.int64], explore: bool, record: bool) -> DialogOutcome:
        """Run the dialogs of the robots that asked and queue the operator's commands."""
        robots = np.flatnonzero(actions == DIALOG)
        if self.dialog is None:
            raise RuntimeError("a dialog was requested but the method has no dialog agent")
        outcome = run_dialogs(
            self.envs, robots, self.dialog, explore, record, self.operator, self.dialog_rewards
        )
        for r, commands in outcome.commands.items():
            self.queues.push(r, commands)
        return outcome

    def episodes_ended(self, done: NDArray[np.bool_]) -> None:
        """Forget commands and trigger memory of robots whose episode ended."""
        self.queues.clear(done)
        if self.trigger is not None:
            self.trigger.reset(done)

    def state_dict(self) -> dict[str, Any]:
        """Queues and trigger."""
        return {
            "queues": self.queues.state_dict(),
            "trigger": self.trigger.state_dict() if self.trigger is not None else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore queues and trigger."""
        self.queues.load_state_dict(state["queues"])
        if self.trigger is not None:
            self.trigger.load_state_dict(state["trigger"])
