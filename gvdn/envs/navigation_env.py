"""`gvdn/Navigation-v0`: find a target object in a Matterport3D house, optionally asking."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gvdn.dialog.nlg import render_transcript
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import DialogPolicy, DialogResult, DialogRewards, run_dialog
from gvdn.envs.rewards import NavigationRewards
from gvdn.envs.rules import DIALOG_FAILED, DIALOG_OK, MOVED, EpisodeRules
from gvdn.envs.setup import resolve_house, resolve_start_pose
from gvdn.errors import ConfigError
from gvdn.world.features import feature_table
from gvdn.world.house import House
from gvdn.world.navigation import (
    ACTION_NOISE,
    DIALOG_ACTION,
    MOVE_NAMES,
    N_MOVES,
    Float32Uniforms,
    elevation_deg,
    heading_deg,
    pose_parts,
    step_poses,
)
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import MAX_START_DISTANCE, MAX_STEPS, Target, choose_targets, make_target

DIALOG_MODES = ("none", "rule", "learned")
OBS_WORD_BOUND = 10.0
"""bound of the observation space where the visual features stay below it (GloVe's
components lie within ±6.3, the scene and semantic features within ±3)"""


def play_dialog(
    env: NavigationEnv, target: int, pose: int, policy: DialogPolicy | None, rng: np.random.Generator
) -> DialogResult:
    """A dialog step of a robot of ``env`` (the single env, or a robot of the vector env with
    its generator ``rng``): the whole dialog with ``policy`` (None: uniformly random acts drawn
    from ``rng``), the operator mishearing from ``rng`` when its NLU errors are on."""

    def uniform(state: NDArray[np.float32], info: dict[str, Any]) -> int:
        return int(rng.integers(len(info["action_names"])))

    return run_dialog(env.house, env.targets[target], pose, policy or uniform,
                      config=env.operator_config, rewards=env.dialog_rewards,
                      perception=env.perception, rng=rng)  # fmt: skip


class NavigationEnv(gym.Env[NDArray[np.float32], np.int64]):
    """Find a target object in a Matterport3D house, optionally asking a remote operator.

    ## Description
    MatterSim's discrete views on a real house graph (or a procedural one). The robot is given
    a target category (one word token, e.g. ``fireplace``) and must come to stand in front of
    and face that object. With ``dialog="rule"`` or ``"learned"`` it may start a dialog with a
    remote operator who knows the map but not where the robot is.

    ## Action Space
    ``Discrete(5)``: left, right, up, down, forward; ``Discrete(6)`` with a dialog mode, action
    5 = ``dialog`` (one central step that runs a whole dialog). Names:
    ``env.unwrapped.action_names``. An action outside the space raises ``ValueError``.

    ## Observation Space
    ``Box(dim,)`` float32: the visual feature of the current view ⊕ GloVe(target) (paper
    Eq. 2). ``dim`` = visual dim + 50 (scene features, the default: 144 in every house, so
    194; semantic: 50 + vocabulary + 64).

    ## Starting State
    A target drawn uniformly from the house's targets, then a pose drawn uniformly among those
    1..15 optimal actions away (`EpisodeRules.draw_episodes`, the batched simulator's draw) (``reset(options={"target": ..., "start_pose": ...})`` fixes
    either; any pose is a valid start pose).

    ## Rewards
    ``step`` (−0.01) per locomotive step, ``success`` (+10) on reaching a target pose,
    ``failure`` (−5) when the episode is truncated without success, and for a dialog step
    ``dialog_ok`` (0.2) if the dialog succeeded else ``dialog_fail`` (0.05). See
    `NavigationRewards` for the reward-hacking risk of positive dialog rewards.

    ## Episode End
    Termination: a target pose is reached (success is judged after every step).
    Truncation: 50 central steps (locomotive steps, executed commands and dialogs alike).

    ## Information
    ``pose`` (viewpoint_id, heading_index, elevation_index), ``target``, ``success``,
    ``is_success``, ``nav_steps``, ``steps``, ``optimal_distance``, ``dialog_turns``,
    ``dialog_success``; after a dialog step also ``commands`` (the operator's advised
    locomotive actions, empty when it gave none), ``believed_room``, ``true_room``,
    ``transcript`` (natural-language lines) and ``dialog`` (the `DialogResult`).

    ## Arguments
    ``house`` (name, scan id or `House`), ``dialog`` (none | rule | learned), ``dialog_policy``
    (callable ``(state, info) -> dialog action``; default for ``learned``: uniformly random),
    ``visual`` (scene | semantic | scene:no-appearance | resnet-tsv[:PATH]), ``perception`` (line-of-sight |
    annotated | a `Perception`: what the features and the dialog's visible objects see),
    ``noise`` (0.1), ``targets`` (categories),
    ``rewards``, ``max_steps`` (50), ``max_start_distance`` (15), ``data_dir``, ``seed``.

    ## Version History
    v0: initial release. The env is the one-robot case of `BatchedNavigation`: its episodes and
    action noise are drawn as a batch of one robot draws them (one float32 uniform per step,
    dialogs included), so the same seed gives the same episode as ``gvdn.envs.vector``'s robot
    seeded alike (docs/navigation.md); before that change the same seed drew other episodes.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        house: str | House = "house-I",
        *,
        dialog: str = "none",
        dialog_policy: DialogPolicy | None = None,
        visual: str | None = None,
        perception: str | Perception | None = None,
        noise: float = ACTION_NOISE,
        targets: Sequence[str] | None = None,
        rewards: NavigationRewards | None = None,
        dialog_rewards: DialogRewards | None = None,
        operator: OperatorConfig | None = None,
        max_steps: int = MAX_STEPS,
        max_start_distance: int = MAX_START_DISTANCE,
        data_dir: str | Path | None = None,
        render_mode: str | None = None,
        seed: int | None = None,
    ) -> None:
        if dialog not in DIALOG_MODES:
            raise ConfigError(f"dialog must be one of {', '.join(DIALOG_MODES)}, got {dialog!r}")
        if not 0.0 <= noise < 1.0:
            raise ConfigError(f"noise must be in [0, 1), got {noise}")
        if max_steps < 1:
            raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
        self.house = resolve_house(house, data_dir)
        self.perception = make_perception(perception)
        self.dialog_mode = dialog
        self.dialog_policy = dialog_policy or (RuleDialogPolicy() if dialog == "rule" else None)
        self.noise = float(noise)
        self._rewards = rewards or NavigationRewards()
        self.dialog_rewards = dialog_rewards or DialogRewards()
        self.operator_config = operator or OperatorConfig()
        self.max_steps = max_steps
        self.max_start_distance = max_start_distance
        self.render_mode = render_mode
        self._initial_seed = seed
        self.targets: list[Target] = list(
            choose_targets(self.house, max_distance=max_start_distance, categories=targets)
        )
        self._visual = feature_table(self.house, visual, self.perception)
        self.rules = EpisodeRules(self.house, self.targets, self._visual, self._rewards, max_steps)
        self.targets = self.rules.targets
        self._pose_tuples = [self._pose_tuple(p) for p in range(self.house.n_poses)]
        self._next_flat = self.rules.next_pose_array.reshape(-1).tolist()
        self.action_names: tuple[str, ...] = MOVE_NAMES + (("dialog",) if dialog != "none" else ())
        self.action_space = spaces.Discrete(len(self.action_names))
        dim = self.rules.obs_dim
        bound = float(np.ceil(max(np.abs(self._visual).max(), OBS_WORD_BOUND)))
        self.observation_space = spaces.Box(-bound, bound, shape=(dim,), dtype=np.float32)
        self._target_index = 0
        self._pose = 0
        self._steps = 0
        self._nav_steps = 0
        self._dialogs = 0
        self._dialog_turns = 0
        self._success = False
        self._episode_policy: DialogPolicy | None = None
        self._uniforms: Float32Uniforms = None  # type: ignore[assignment]  # set by reset
        """the noise's uniforms, drawn from ``np_random`` in blocks (`Float32Uniforms`)"""

    # -- set-up -----------------------------------------------------------------------------

    def _pose_tuple(self, pose: int) -> tuple[str, int, int]:
        v, h, e = pose_parts(pose)
        return (self.house.viewpoints[v].id, h, e)

    def _target_named(self, category: str) -> int:
        for i, t in enumerate(self.targets):
            if t.category == category:
                return i
        return self.rules.add_target(make_target(self.house, category, self.max_start_distance))

    # -- Gymnasium API ----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode; ``options`` may fix ``target``, ``start_pose``, ``dialog_policy``."""
        if seed is None and self._initial_seed is not None:
            seed, self._initial_seed = self._initial_seed, None
        super().reset(seed=seed)
        if self._uniforms is None or self._uniforms.rng is not self._np_random:
            self._uniforms = Float32Uniforms(self.np_random)
        options = options or {}
        fixed = None
        if "target" in options:
            fixed = np.array([self._target_named(str(options["target"]))])
        start = options.get("start_pose")
        if start is None and fixed is not None and self.targets[int(fixed[0])].start_poses.size == 0:
            category = self.targets[int(fixed[0])].category
            raise ConfigError(f"target {category!r} has no start pose in {self.house.name}")
        if start is None:  # the batched simulator's draw for one robot
            targets, poses = self.rules.draw_episodes(self.np_random, 1, fixed)
            self._target_index, self._pose = int(targets[0]), int(poses[0])
        else:
            self._pose = resolve_start_pose(self.house, start)
            drawn = self.rules.draw_targets(self.np_random, 1) if fixed is None else fixed
            self._target_index = int(drawn[0])
        self._episode_policy = options.get("dialog_policy", self.dialog_policy)
        self._steps = self._nav_steps = self._dialogs = self._dialog_turns = 0
        self._success = False
        return self.rules.obs[self._target_index][self._pose].copy(), self._info()

    def step(
        self, action: int | np.integer
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One central decision: a locomotive action or (action 5) a whole dialog."""
        a = int(action)
        result: DialogResult | None = None
        if 0 <= a < N_MOVES:
            kind = MOVED
            self._nav_steps += 1
        elif a == DIALOG_ACTION and self.dialog_mode != "none":
            result = self._dialog()
            kind = DIALOG_OK if result.success else DIALOG_FAILED
        else:
            raise ValueError(f"expected an action in [0, {self.action_space.n}), got {action!r}")
        # the batched simulator's step of one robot: one noise draw per step, dialogs included
        self._pose = step_poses(self._next_flat, self._pose, a, self._uniforms, self.noise, kind == MOVED)
        self._steps += 1
        reward, terminated, truncated = self.rules.outcome(
            kind, self._target_index, self._pose, self._steps
        )
        self._success = terminated
        info = self._info()
        if result is not None:
            self._dialog_info(info, result)
        obs = self.rules.obs[self._target_index][self._pose].copy()
        return obs, reward, terminated, truncated, info

    def _sync(self) -> None:
        """Before another draw from ``np_random``: the generator as single noise draws leave it."""
        if self._uniforms is not None:
            self._uniforms.sync()

    @property
    def np_random(self) -> np.random.Generator:
        """The env's generator (Gymnasium's), left where the single draws of the noise would
        leave it, so that whatever draws from it next draws what the batched robot would."""
        self._sync()
        return super().np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        gym.Env.np_random.fset(self, value)  # type: ignore[attr-defined]
        self._uniforms = Float32Uniforms(value)

    def _dialog(self) -> DialogResult:
        result = play_dialog(self, self._target_index, self._pose, self._episode_policy, self.np_random)
        self._dialogs += 1
        self._dialog_turns += result.turns
        return result

    def _info(self) -> dict[str, Any]:
        return {
            "pose": self._pose_tuples[self._pose],
            "target": self.targets[self._target_index].category,
            "success": self._success,
            "is_success": self._success,
            "nav_steps": self._nav_steps,
            "steps": self._steps,
            "optimal_distance": self.rules.distance_lists[self._target_index][self._pose],
            "dialog_turns": 0,
            "dialog_success": False,
            "dialogs": self._dialogs,
        }

    def _dialog_info(self, info: dict[str, Any], result: DialogResult) -> None:
        info.update(
            commands=list(result.commands),
            dialog_turns=result.turns,
            dialog_success=result.success,
            believed_room=result.believed_room,
            true_room=result.true_room,
            transcript=render_transcript(result.transcript).splitlines(),
            dialog=result,
        )

    def render(self) -> str | None:
        """ANSI text: where the robot is, what it faces, the target."""
        if self.render_mode != "ansi":
            return None
        vp, h, e = self._pose_tuples[self._pose]
        room = self.house.room_of(vp)
        target = self.targets[self._target_index]
        return (
            f"{self.house.name} | {room.name} | viewpoint {vp[:8]} heading {heading_deg(h)}° "
            f"elevation {elevation_deg(e):+d}° | target {target.category} "
            f"({self.rules.distance_lists[self._target_index][self._pose]} actions away)"
        )

    # -- helpers for wrappers and agents ----------------------------------------------------

    @property
    def rewards(self) -> NavigationRewards:
        """The rewards (`NavigationRewards`); assign a new one to change them."""
        return self.rules.rewards

    @rewards.setter
    def rewards(self, value: NavigationRewards) -> None:
        self.rules.rewards = value

    @property
    def pose(self) -> int:
        """The current pose integer."""
        return self._pose

    @property
    def target(self) -> Target:
        """The current episode's target."""
        return self.targets[self._target_index]
