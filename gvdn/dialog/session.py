"""One dialog between the robot and the operator, turn by turn, with TC-Bot's rewards.

`DialogSession` is what both `gvdn/Dialog-v0` and the navigation env's dialog activation run;
`run_dialog` plays a whole dialog with a policy and can record the robot's (s, a, r, s')
turns for a learner (paper Algorithm 2).

A robot policy is any callable ``policy(state_vector, info) -> action index``; ``info`` holds
``action_names``, ``visible`` (Objs, largest box first), ``informed``, ``history`` (the robot's
acts so far), ``operator_act`` and ``turn`` — the same keys `gvdn/Dialog-v0` returns.
What the robot sees (Objs) comes from the ``perception`` (`gvdn.world.perception`; default
line-of-sight); a run passes its own so that dialogs and features see the same.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import DialogAct, house_actions
from gvdn.dialog.hearing import hear_act
from gvdn.dialog.operator import Operator, OperatorConfig, dialog_over, operator_class
from gvdn.dialog.state import DialogState
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.errors import check_ranges
from gvdn.world.house import House
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target

DialogPolicy = Callable[[NDArray[np.float32], dict[str, Any]], int]
OperatorFactory = Callable[[House, Target, int, OperatorConfig], Operator]
"""builds a dialog's operator from (house, target, robot pose, config): `Operator` by default;
`gvdn evaluate --operator-log` passes `gvdn.dialog.replayed_operator.ReplayOperators` (logged people)"""


@dataclass(frozen=True)
class DialogRewards:
    """TC-Bot's dialog rewards with max_turn = 20 (paper A.2)."""

    success: float = 40.0
    """2 · max_turn when the operator found the robot's room and gave commands"""
    failure: float = -20.0
    """−max_turn otherwise"""
    per_turn: float = -1.0
    """every turn, "to encourage shorter dialogs\""""

    def __post_init__(self) -> None:
        check_ranges(self, success="finite", failure="finite", per_turn="finite")


def turn_reward(rewards: DialogRewards, over: Any, success: Any) -> Any:
    """A turn's reward: ``per_turn``, plus the success or failure bonus on a dialog's last turn
    (bools or numpy arrays alike: `DialogSession` and `DialogBatch` both score with it)."""
    return rewards.per_turn + np.where(over, np.where(success, rewards.success, rewards.failure), 0.0)


def misled(believed: Any, true_room: Any) -> Any:
    """The one rule for a misleading dialog: the operator settled on a room (a room index;
    None or −1: on none) that is not the robot's. Scalars or arrays of rooms."""
    settled = np.asarray(-1 if believed is None else believed)
    return (settled >= 0) & (settled != np.asarray(true_room))


@dataclass(frozen=True)
class DialogResult:
    """How a dialog ended."""

    commands: tuple[str, ...]
    """the operator's locomotive commands (misleading ones too), empty if none were given"""
    success: bool
    believed_room: int | None
    true_room: int
    turns: int
    transcript: tuple[tuple[str, DialogAct], ...]
    """(speaker, act) pairs, speaker ``robot`` or ``operator``"""
    total_reward: float
    candidate_rooms: tuple[int, ...] = ()
    """the operator's candidate rooms at the end (empty: what the robot said fits no room)"""

    @property
    def misled(self) -> bool:
        """The operator settled on another room than the robot's (`misled`)."""
        return bool(misled(self.believed_room, self.true_room))

    @property
    def repeated_turns(self) -> int:
        """The robot's turns that repeat an act it already said in this dialog."""
        said = [act.name for speaker, act in self.transcript if speaker == "robot"]
        return len(said) - len(set(said))


@dataclass(frozen=True)
class Turn:
    """One of the robot's dialog transitions (s, a, r, s', done)."""

    state: NDArray[np.float32]
    action: int
    reward: float
    next_state: NDArray[np.float32]
    done: bool


class DialogSession:
    """A dialog from a robot pose: `step` plays one robot act and the operator's reply."""

    def __init__(
        self,
        house: House,
        target: Target,
        robot_pose: int,
        config: OperatorConfig | None = None,
        rewards: DialogRewards | None = None,
        operator: OperatorFactory | None = None,
        *,
        perception: str | Perception | None = None,
        rng: np.random.Generator | None = None,
        objs_by_size: bool = False,
    ) -> None:
        """``objs_by_size``: the state's Objs graded by size rank, for a dialog agent that
        reads it (`gvdn.agents.dqn.reads_size_rank`)."""
        self.house = house
        self.config = config or OperatorConfig()
        self.rewards = rewards or DialogRewards()
        self.perception = make_perception(perception)
        self.vocabulary = dialog_vocabulary(house, self.config.vocabulary)
        self.actions, self.action_names = house_actions(house, self.vocabulary)
        self.operator = (operator or operator_class(self.config))(house, target, robot_pose, self.config)
        self.state = DialogState(house, robot_pose, self.perception, self.config.max_turns, self.vocabulary,
                                 objs_by_size)  # fmt: skip
        self.transcript: list[tuple[str, DialogAct]] = []
        self.history: list[str] = []
        self.total_reward = 0.0
        self.done = False
        if self.config.mishears and rng is None:
            raise ValueError("the operator mishears (slot_error/intent_error > 0): give the session an rng")
        self.rng = rng
        """draws what the operator mishears (`gvdn.dialog.hearing`); unused when errors are off"""
        self.heard: list[DialogAct] = []
        """what the operator heard of each robot act (the act itself without NLU errors)"""

    def step(self, action: int) -> float:
        """Play one turn; return its reward (the end bonus arrives on the last turn)."""
        if self.done:
            raise RuntimeError("the dialog is over; start a new session")
        robot_act = self.actions[action]
        heard = robot_act
        if self.rng is not None and self.config.mishears:  # __init__: no rng, no errors
            heard = hear_act(robot_act, self.vocabulary, self.config, self.rng)
        self.heard.append(heard)
        answer = self.operator.reply(heard)
        self.state.update(robot_act, answer)
        self.transcript += [("robot", robot_act), ("operator", answer)]
        self.history.append(robot_act.name)
        self.done = bool(dialog_over(self.operator.done, self.state.turn, self.config.max_turns))
        reward = float(turn_reward(self.rewards, self.done, self.done and self.operator.success))
        self.total_reward += reward
        return reward

    def observation(self) -> NDArray[np.float32]:
        """The current dialog state vector."""
        return self.state.vector()

    def info(self) -> dict[str, Any]:
        """What a robot policy may look at besides the vector (see the module docstring)."""
        last = self.state.operator_act
        return {
            "action_names": self.action_names,
            "visible": list(self.state.visible),
            "informed": list(self.state.informed),
            "history": list(self.history),
            "operator_act": last.name if last else None,
            "turn": self.state.turn,
        }

    def result(self) -> DialogResult:
        """The dialog's outcome so far."""
        op = self.operator
        return DialogResult(
            commands=tuple(op.commands),
            success=op.success,
            believed_room=op.believed_room,
            true_room=op.true_room,
            turns=self.state.turn,
            transcript=tuple(self.transcript),
            total_reward=self.total_reward,
            candidate_rooms=tuple(op.candidate_rooms),
        )


def run_dialog(
    house: House,
    target: Target,
    robot_pose: int,
    policy: DialogPolicy,
    *,
    config: OperatorConfig | None = None,
    rewards: DialogRewards | None = None,
    record: list[Turn] | None = None,
    operator: OperatorFactory | None = None,
    perception: str | Perception | None = None,
    rng: np.random.Generator | None = None,
) -> DialogResult:
    """Play a whole dialog with a robot policy; append its turns to ``record`` if given;
    ``operator`` builds the operator (default: the simulated `Operator`); ``rng`` draws what
    the operator mishears when the config's NLU errors are on."""
    session = DialogSession(house, target, robot_pose, config, rewards, operator,
                            perception=perception, rng=rng)  # fmt: skip
    state = session.observation()
    while not session.done:
        action = int(policy(state, session.info()))
        reward = session.step(action)
        next_state = session.observation()
        if record is not None:
            record.append(Turn(state, action, reward, next_state, session.done))
        state = next_state
    return session.result()
