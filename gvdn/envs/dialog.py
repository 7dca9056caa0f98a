"""`gvdn/Dialog-v0`: one dialog with the remote operator from a given robot pose."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gvdn.dialog.acts import action_names
from gvdn.dialog.nlg import render, render_transcript
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogRewards, DialogSession
from gvdn.dialog.state import state_dim
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.envs.setup import resolve_house, resolve_start_pose
from gvdn.world.house import House
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import MAX_START_DISTANCE, choose_targets, draw_fixed_episode, make_target


class DialogEnv(gym.Env[NDArray[np.float32], np.int64]):
    """One dialog between the robot and a remote operator who knows the map, not the pose.

    ## Description
    The robot stands at a pose and wants directions to a target. Each step it says one dialog
    act; the operator (rule-based, paper A.2) narrows its candidate rooms with every
    ``inform(object)`` and, once one room is left, gives up to 3 locomotive commands.

    ## Action Space
    ``Discrete(n)``: greeting, request_next_act, thanks, ok, not_clear, closing,
    you_just_said, then ``inform(<category>)`` for each category of the house vocabulary
    (``env.unwrapped.action_names``).

    ## Observation Space
    ``Box(state_dim,)`` float32, the TC-Bot-like dialog state (`gvdn.dialog.state`).

    ## Starting State
    ``reset(options={"start_pose": (viewpoint_id, heading, elevation), "target": category})``;
    a random target and one of its start poses where absent.

    ## Rewards
    −1 per turn; on the last turn +40 if the operator found the robot's room and gave
    commands, else −20 (TC-Bot with max_turn 20).

    ## Episode End
    Termination: the operator gave commands (or none could be planned), or the robot said
    ``closing``. Truncation: 20 turns.

    ## Information
    ``commands`` (locomotive action names, empty when none; when the operator settled on a
    wrong room they are planned from that room and mislead — paper A.2), ``success``,
    ``believed_room`` (None until one room is left) and ``true_room`` (Matterport region
    indices),
    ``transcript`` (natural-language lines), ``utterances`` of the last turn, ``visible``,
    ``informed``, ``history``, ``operator_act``, ``turn``, ``action_names``.

    ## Arguments
    ``house``, ``targets``, ``perception`` (line-of-sight | annotated | a `Perception`: what
    the robot sees, hence ``visible`` and the state's Objs), ``operator`` (`OperatorConfig`),
    ``rewards`` (`DialogRewards`), ``objs_by_size`` (Objs graded by size rank, for a dialog
    agent with ``largest_informs``: `gvdn.dialog.state.DialogState`), ``data_dir``.

    ## Version History
    v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        house: str | House = "house-I",
        *,
        targets: list[str] | None = None,
        perception: str | Perception | None = None,
        operator: OperatorConfig | None = None,
        rewards: DialogRewards | None = None,
        max_start_distance: int = MAX_START_DISTANCE,
        objs_by_size: bool = False,
        data_dir: str | Path | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.house = resolve_house(house, data_dir)
        self.objs_by_size = objs_by_size
        self.perception = make_perception(perception)
        self.targets = list(
            choose_targets(self.house, max_distance=max_start_distance, categories=targets)
        )
        self.max_start_distance = max_start_distance
        self.operator_config = operator or OperatorConfig()
        self.rewards = rewards or DialogRewards()
        self.render_mode = render_mode
        self.vocabulary = dialog_vocabulary(self.house, self.operator_config.vocabulary)
        """what the robot can say (`gvdn.dialog.vocabulary`: the config's rule over the house)"""
        self.action_names = action_names(self.vocabulary)
        self.action_space = spaces.Discrete(len(self.action_names))
        dim = state_dim(len(self.vocabulary), self.operator_config.max_turns)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(dim,), dtype=np.float32)
        self._session: DialogSession | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start a dialog; ``options`` may fix ``start_pose`` and ``target``."""
        super().reset(seed=seed)
        options = options or {}
        target = None
        if "target" in options:
            category = str(options["target"])
            target = next((t for t in self.targets if t.category == category), None)
            target = target or make_target(self.house, category, self.max_start_distance)
        start = options.get("start_pose")
        start = None if start is None else resolve_start_pose(self.house, start)
        rng = self.np_random
        target, pose = draw_fixed_episode(self.targets, self.house.name, rng, target, start)
        self._session = DialogSession(
            self.house, target, pose, self.operator_config, self.rewards, perception=self.perception,
            rng=self.np_random, objs_by_size=self.objs_by_size,
        )
        return self._session.observation(), self._info([])

    def step(
        self, action: int | np.integer
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Say one dialog act and hear the operator's reply."""
        session = self._session
        if session is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not 0 <= a < len(self.action_names):
            raise ValueError(f"expected an action in [0, {len(self.action_names)}), got {action!r}")
        reward = session.step(a)
        turn = session.transcript[-2:]
        ended = session.operator.done
        truncated = session.done and not ended
        return session.observation(), reward, ended, truncated, self._info(turn)

    def _info(self, turn: list[Any]) -> dict[str, Any]:
        session = self._session
        assert session is not None
        result = session.result()
        info = session.info()
        info.update(
            commands=list(result.commands),
            success=result.success,
            is_success=result.success,
            believed_room=result.believed_room,
            true_room=result.true_room,
            transcript=render_transcript(result.transcript).splitlines(),
            utterances=[f"{speaker.capitalize()}: {render(speaker, act)}" for speaker, act in turn],
        )
        return info

    def render(self) -> str | None:
        """The transcript so far as text."""
        if self.render_mode != "ansi" or self._session is None:
            return None
        return render_transcript(self._session.transcript)
