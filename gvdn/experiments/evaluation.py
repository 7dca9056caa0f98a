"""The one evaluation path: greedy policies, action noise on, fixed (target, start) episodes.

The training loop's periodic evaluation, `gvdn evaluate` and `gvdn demo` all call
`run_episodes`. Every seed of a group plays the same episodes with its own copy of the
evaluation noise stream (seeded by ``eval_seed``), all robots stepped together; a step
recorder can watch every step (the demo narrates one episode with it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from gvdn.agents.base import Agent
from gvdn.agents.hierarchy import Coordinator, DialogOutcome, StepDecision
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.session import OperatorFactory
from gvdn.envs.batched import BatchedNavigation
from gvdn.envs.rules import World
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.houses import build_world
from gvdn.experiments.metrics import NAVIGATION_METRICS, batch_navigation_metrics, total_cost
from gvdn.experiments.streams import dialog_streams
from gvdn.world.house import N_VIEWS
from gvdn.world.navigation import N_MOVES, pose_index, pose_parts
from gvdn.world.task import draw_fixed_episodes


def _share(part: NDArray[np.int64], whole: NDArray[np.int64]) -> float:
    """``Σ part / Σ whole`` (NaN when nothing was counted or ``part`` was not kept)."""
    total = int(whole.sum())
    return float(part.sum()) / total if total and len(part) == len(whole) else float("nan")


@dataclass
class EvalResult:
    """Per-episode outcomes (rows: seed-major, the episodes of each seed in order)."""

    success: NDArray[np.bool_]
    reward: NDArray[np.float64]
    nav_steps: NDArray[np.int64]
    dialog_turns: NDArray[np.int64]
    dialogs: NDArray[np.int64]
    house: NDArray[np.int64] | None = None
    """each episode's house (index in the world's houses)"""
    navigation: dict[str, NDArray[Any]] = field(default_factory=dict)
    """the field's metrics per episode (`gvdn.experiments.metrics.NAVIGATION_METRICS`: SPL,
    navigation error, oracle success, path and shortest-path length in metres)"""
    paths: list[list[str]] = field(default_factory=list)
    """each episode's visited viewpoint ids, in order, the start included"""
    path_views: list[list[tuple[int, int]]] = field(default_factory=list)
    """beside each of ``paths``: the (heading index, elevation index) the robot arrived with
    (R2R's trajectory file records a pose per viewpoint, `gvdn.benchmark.trajectories`)"""
    targets: list[str] = field(default_factory=list)
    """each episode's target category"""
    starts: list[tuple[str, int, int]] = field(default_factory=list)
    """each episode's start pose (viewpoint id, heading index, elevation index)"""
    dialog_successes: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """each episode's dialogs that succeeded (the operator settled on the robot's room)"""
    misled_dialogs: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """each episode's dialogs that misled (the operator settled on another room)"""
    repeated_turns: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """each episode's robot dialog turns that repeat an act already said in their dialog"""
    noise_seeds: NDArray[np.int64] | None = None
    """each episode's own noise seed (the episodes of a file), None for drawn episodes"""
    settled_dialogs: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """each episode's dialogs after which the operator settled on a room (right or wrong)"""
    localization_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """each episode's summed localization error of its settled dialogs (metres, DialNav's)"""

    @classmethod
    def zeros(cls, n: int) -> EvalResult:
        """An empty result for ``n`` episodes."""
        counts = [np.zeros(n, dtype=np.int64) for _ in range(3)]
        return cls(np.zeros(n, dtype=bool), np.zeros(n), *counts,
                   dialog_successes=np.zeros(n, dtype=np.int64), misled_dialogs=np.zeros(n, dtype=np.int64),
                   repeated_turns=np.zeros(n, dtype=np.int64), settled_dialogs=np.zeros(n, dtype=np.int64),
                   localization_m=np.zeros(n))  # fmt: skip

    def dialog_summary(self) -> dict[str, float]:
        """Dialogs per episode, the share that succeeded and that misled, turns per dialog and
        the share of the robot's turns that repeat what it already said in the dialog (NaN
        shares when no dialog was held)."""
        n = int(self.dialogs.sum())
        nan = float("nan")
        return {"dialogs_per_episode": float(self.dialogs.mean()) if len(self.dialogs) else nan,
                "dialog_success": float(self.dialog_successes.sum()) / n if n else nan,
                "misled_share": float(self.misled_dialogs.sum()) / n if n else nan,
                "turns_per_dialog": float(self.dialog_turns.sum()) / n if n else nan,
                "repeated_share": _share(self.repeated_turns, self.dialog_turns),
                **self.dialog_measures()}  # fmt: skip

    def dialog_measures(self) -> dict[str, float]:
        """The field's dialog measures (issue 42): DialNav's localization error, the share of
        the dialogs that settled on a room whose room was wrong and the mean distance in metres
        from the robot to the guessed room (0 when right); dialog turns per episode; and
        Ask4Help's help share, dialog activations over all central steps."""
        nan = float("nan")
        settled = int(self.settled_dialogs.sum()) if len(self.settled_dialogs) == len(self.success) else 0
        steps = int(self.nav_steps.sum() + self.dialogs.sum())
        return {"wrong_room_share": float(self.misled_dialogs.sum()) / settled if settled else nan,
                "localization_error_m": float(self.localization_m.sum()) / settled if settled else nan,
                "dialog_turns_per_episode": float(self.dialog_turns.mean()) if len(self.dialog_turns) else nan,
                "help_share": float(self.dialogs.sum()) / steps if steps else nan}  # fmt: skip

    def mean(self, metric: str) -> float:
        """The mean of one navigation metric over the episodes (NaN if not measured)."""
        values = self.navigation.get(metric)
        return float(np.mean(values)) if values is not None and len(values) else float("nan")

    @property
    def success_rate(self) -> float:
        """Fraction of successful episodes."""
        return float(self.success.mean())

    def seed(self, i: int, n_seeds: int) -> EvalResult:
        """The rows of seed ``i`` of ``n_seeds``."""
        n = len(self.success) // n_seeds
        rows = slice(i * n, (i + 1) * n)
        house = None if self.house is None else self.house[rows]
        return EvalResult(self.success[rows], self.reward[rows], self.nav_steps[rows],
                          self.dialog_turns[rows], self.dialogs[rows], house,
                          {k: v[rows] for k, v in self.navigation.items()}, self.paths[rows],
                          self.path_views[rows], self.targets[rows], self.starts[rows],
                          self.dialog_successes[rows], self.misled_dialogs[rows], self.repeated_turns[rows],
                          None if self.noise_seeds is None else self.noise_seeds[rows],
                          self.settled_dialogs[rows], self.localization_m[rows])  # fmt: skip

    def per_house(self, names: list[str]) -> dict[str, float | None]:
        """Success rate in each house (None for a house without an episode)."""
        house = np.zeros(len(self.success), dtype=np.int64) if self.house is None else self.house
        return {n: float(self.success[house == i].mean()) if (house == i).any() else None
                for i, n in enumerate(names)}  # fmt: skip


@dataclass
class StepRecord:
    """One step of the evaluated robots, for a recorder."""

    number: int
    """1-based step of the episode"""
    decision: StepDecision
    actions: NDArray[np.int64]
    poses_before: NDArray[np.int64]
    poses_after: NDArray[np.int64]
    outcome: DialogOutcome | None
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    live: NDArray[np.bool_]
    """robots whose episode was still running at this step"""


Recorder = Callable[[StepRecord], None]


def evaluation_set(
    world: World, seed: int | np.random.Generator, n: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``n`` fixed episodes of ``world`` from ``seed`` (`gvdn.world.task.draw_fixed_episodes`)
    as global (target indices, start poses), for `run_episodes`."""
    names = [house.name for house in world.houses]
    drawn = draw_fixed_episodes(world.targets, names, np.random.default_rng(seed), n)
    first = np.concatenate([[0], np.cumsum([len(ts) for ts in world.targets])[:-1]])
    targets = np.array([first[h] + t for h, t, _ in drawn], dtype=np.int64)
    poses = np.array([world.pose_offset[h] + start for h, _, start in drawn], dtype=np.int64)
    return targets, poses


class EpisodeTable(NamedTuple):
    """Fixed episodes for `run_episodes`: global target indices and start poses, and, for the
    episodes of a file, each one's noise seed (its action noise is its own: docs/benchmark.md,
    "One evaluation")."""

    targets: NDArray[np.int64]
    poses: NDArray[np.int64]
    noise_seeds: NDArray[np.int64] | None = None


def world_episodes(world: World, sets: Sequence[Any]) -> EpisodeTable:
    """The episodes of ``sets`` (`gvdn.benchmark.EpisodeSet`, one per house of ``world``, in its
    order: a named set's committed files) as the batched evaluation's (global target indices,
    global start poses, noise seeds), for `run_episodes`; the world's targets must hold each
    episode's."""
    if len(sets) != len(world.houses):
        raise ConfigError(f"{len(sets)} episode files for {len(world.houses)} houses")
    first = np.concatenate([[0], np.cumsum([len(ts) for ts in world.targets])[:-1]])
    targets, poses, noise = [], [], []
    for h, (house, episode_set) in enumerate(zip(world.houses, sets, strict=True)):
        if episode_set.scan != house.scan:
            raise ConfigError(f"episode file of {episode_set.house} given for {house.name}")
        index = {t.category: i for i, t in enumerate(world.targets[h])}
        for e in episode_set.episodes:
            if e.target not in index:
                raise ConfigError(f"target {e.target!r} is not a target of {house.name}")
            v, heading, elevation = e.start_pose
            targets.append(int(first[h]) + index[e.target])
            poses.append(int(world.pose_offset[h]) + pose_index(house.viewpoint_index[v], heading, elevation))
            noise.append(int(e.noise_seed))
    return EpisodeTable(np.array(targets, dtype=np.int64), np.array(poses, dtype=np.int64),
                        np.array(noise, dtype=np.int64))  # fmt: skip


def evaluate_seeds(
    world: World,
    config: ExperimentConfig,
    central: Agent,
    dialog: Agent | None,
    episodes: tuple[NDArray[np.int64], NDArray[np.int64]],
    *,
    n_seeds: int,
    progress: float,
    vocabulary: tuple[str, ...],
    n_episodes: int | None = None,
    operator: OperatorFactory | None = None,
    help_rule: str | None = None,
) -> EvalResult:
    """A run's agents on its fixed evaluation set ``episodes`` (every seed; rows seed-major), as
    the training loop evaluates them; ``n_episodes`` other than the set's size draws a fresh set
    of that size (``eval_seed + 1``); ``operator`` replaces the simulated operator (e.g. logged
    people, `gvdn.dialog.replayed_operator`)."""
    if n_episodes is not None and n_episodes != len(episodes[0]):
        episodes = evaluation_set(world, config.eval_seed + 1, n_episodes)
    return run_episodes(world, config, central, dialog, episodes, n_seeds=n_seeds, progress=progress,
                        operator=operator, vocabulary=vocabulary, help_rule=help_rule)  # fmt: skip


def evaluate_on_houses(
    config: ExperimentConfig,
    central: Agent,
    dialog: Agent | None,
    houses: Sequence[str],
    *,
    n_seeds: int,
    progress: float,
    vocabulary: tuple[str, ...],
    feature_dim: int,
    n_episodes: int | None = None,
    episode_sets: Sequence[Any] | None = None,
) -> EvalResult:
    """A run's agents on other houses (docs/design.md §9: houses a run never saw), with the run's
    dialog vocabulary; the episodes are drawn as the run's are (its ``eval_seed``), or are those
    of ``episode_sets`` (`gvdn.benchmark.EpisodeSet`, one per house: a named set's files). The
    rule dialog is read per viewpoint of the new houses."""
    world = build_world(config, list(houses))
    if world.visuals[0].shape[1] != feature_dim:
        raise ConfigError(
            f"the run's visual features ({feature_dim}) differ in size from "
            f"{', '.join(houses)}'s ({world.visuals[0].shape[1]}): train with fixed-size features"
        )
    if config.spec.dialog == "rule":
        dialog = RuleDialogAgent(list(world.houses), n_seeds, config.rule_dialog, vocabulary=vocabulary,
                                 perception=config.task.perception)  # fmt: skip
    if episode_sets is not None:
        episodes: tuple[NDArray[np.int64], ...] = world_episodes(world, episode_sets)
    else:
        episodes = evaluation_set(world, config.eval_seed, n_episodes or config.eval_episodes)
    return run_episodes(world, config, central, dialog, episodes, n_seeds=n_seeds, progress=progress,
                        vocabulary=vocabulary)  # fmt: skip


def run_episodes(
    world: World,
    config: ExperimentConfig,
    central: Agent,
    dialog: Agent | None,
    episodes: tuple[NDArray[np.int64], ...],
    *,
    n_seeds: int = 1,
    noise_seed: int | None = None,
    progress: float = 1.0,
    recorder: Recorder | None = None,
    operator: OperatorFactory | None = None,
    vocabulary: tuple[str, ...] | None = None,
    help_rule: str | None = None,
) -> EvalResult:
    """Play the given (target, start) episodes greedily for every seed of the agents.

    Args:
        episodes: target indices and start poses (the same for every seed), and optionally
            each episode's noise seed (`EpisodeTable`: a file's episodes), which then draws
            that episode's action noise (and a script's random moves) instead of the seed's
            stream, so an episode plays the same alone or in any batch.
        n_seeds: seeds of the agents (each plays every episode).
        noise_seed: seed of each seed's action-noise stream (default: ``config.eval_seed``).
        progress: the training progress the agents are at (their ε is 0 anyway).
        recorder: called after every step with a `StepRecord` (dialog transcripts included).
        operator: builds each dialog's operator instead of the simulated one (dialogs are then
            played as `DialogSession` objects).
        vocabulary: the dialog vocabulary of the agents (default: the one house's own).
        help_rule: how a dialog's help is judged (`gvdn.dialog.visible`; default the config's
            ``trigger.help``; ``"oracle"``: the named upper references only).
    """
    target_index, poses = episodes[0], episodes[1]
    own_noise = episodes[2] if len(episodes) > 2 else None
    n = len(target_index)
    seed = config.eval_seed if noise_seed is None else noise_seed
    envs = BatchedNavigation(world, None, None, n, noise=config.task.noise,
                             rewards=config.rewards, max_steps=config.task.max_steps,
                             seed=[seed] * n_seeds, perception=config.task.perception)  # fmt: skip
    envs.set_episodes(np.tile(target_index, n_seeds), np.tile(poses, n_seeds))
    rows_noise = None if own_noise is None else np.tile(own_noise, n_seeds)
    envs.set_episode_noise(rows_noise)  # a file's episodes: each plays its own noise, whatever the batch
    per_episode = getattr(central, "per_episode", None)
    if per_episode is not None:  # a script's random moves, too
        per_episode(rows_noise, config.task.max_steps)
    hearing = None
    if config.operator.mishears:  # every seed hears with its own copy of one stream, as noise
        hearing = [np.random.default_rng(dialog_streams(seed)[0]) for _ in range(n_seeds)]
    coord = Coordinator(envs, central, dialog, trigger=config.trigger if config.spec.dialog == "rule" else None,
                        operator=config.operator, dialog_rewards=config.dialog_rewards,
                        record_dialogs=recorder is not None, operator_factory=operator,
                        vocabulary=vocabulary, hearing=hearing, memory=config.spec.memory,
                        help_rule=help_rule or config.trigger.help)  # fmt: skip
    done = np.zeros(envs.n_envs, dtype=bool)
    result = EvalResult.zeros(envs.n_envs)
    result.house = envs.house_index.copy()
    result.noise_seeds = rows_noise
    paths = np.full((envs.n_envs, config.task.max_steps + 1), -1, dtype=np.int64)
    paths[:, 0] = envs.poses // N_VIEWS  # global viewpoints
    views = np.full_like(paths, -1)
    views[:, 0] = envs.poses % N_VIEWS  # the view each viewpoint was reached with
    result.targets = [envs.targets[t].category for t in envs.target_index.tolist()]
    result.starts = _pose_names(envs, envs.poses)
    lengths = np.ones(envs.n_envs, dtype=np.int64)
    for number in range(1, config.task.max_steps + 1):
        live = ~done
        step = coord.step(coord.observation(envs.observations()), explore=False, progress=progress, learn=False, live=live)
        decision, actions, asked, outcome = step.decision, step.actions, step.asked, step.outcome
        rewards, terminated, truncated, before = step.rewards, step.terminated, step.truncated, step.poses_before
        result.reward += np.where(live, rewards, 0.0)
        result.nav_steps += live & (actions < N_MOVES)
        if outcome is not None:
            result.dialog_turns += np.where(live, outcome.turns, 0)
            result.dialogs += live & asked
            result.dialog_successes += live & asked & outcome.success
            result.misled_dialogs += live & asked & outcome.misled
            result.repeated_turns += np.where(live, outcome.repeats, 0)
            settled = live & asked & np.isfinite(outcome.localization_m)
            result.settled_dialogs += settled
            result.localization_m += np.where(settled, outcome.localization_m, 0.0)
        result.success |= live & terminated
        viewpoint = envs.poses // N_VIEWS
        moved = live & (viewpoint != paths[np.arange(envs.n_envs), lengths - 1])
        paths[moved, lengths[moved]] = viewpoint[moved]
        views[moved, lengths[moved]] = envs.poses[moved] % N_VIEWS
        lengths += moved
        if recorder is not None:
            recorder(StepRecord(number, decision, actions, before, envs.poses.copy(), outcome,
                                terminated, truncated, live))  # fmt: skip
        done |= terminated | truncated
        if done.all():
            break
    _navigation_metrics(result, envs, paths, lengths)
    result.path_views = [[pose_parts(v)[1:] for v in views[r, : lengths[r]].tolist()] for r in range(len(lengths))]
    return result


def _pose_names(envs: BatchedNavigation, poses: NDArray[np.int64]) -> list[tuple[str, int, int]]:
    """Global poses as (viewpoint id, heading index, elevation index)."""
    ids = [vp.id for house in envs.houses for vp in house.viewpoints]
    out = []
    for p in poses.tolist():
        _, h, e = pose_parts(p % N_VIEWS)
        out.append((ids[p // N_VIEWS], h, e))
    return out


def _navigation_metrics(result: EvalResult, envs: BatchedNavigation, paths: NDArray[np.int64],
                        lengths: NDArray[np.int64]) -> None:  # fmt: skip
    """Fill ``result.navigation`` and ``result.paths`` from each robot's visited viewpoints."""
    n = len(lengths)
    out = {k: np.zeros(n, dtype=bool if k == "oracle_success" else np.float64) for k in NAVIGATION_METRICS}
    offsets = envs.rules.viewpoint_offset()
    for h, house in enumerate(envs.houses):
        for t in np.unique(envs.target_index[envs.house_index == h]).tolist():
            rows = np.flatnonzero((envs.house_index == h) & (envs.target_index == t))
            local = np.where(paths[rows] >= 0, paths[rows] - offsets[h], -1)
            part = batch_navigation_metrics(house, envs.targets[t], local, lengths[rows], result.success[rows])
            for k, v in part.items():
                out[k][rows] = v
    result.navigation = out
    ids = [vp.id for house in envs.houses for vp in house.viewpoints]
    result.paths = [[ids[v] for v in paths[r, : lengths[r]].tolist()] for r in range(n)]


def episode_records(result: EvalResult) -> list[dict[str, Any]]:
    """One record per episode of an `EvalResult`, with the fields of
    `gvdn.benchmark.EpisodeRecord` (``noise_seed`` None for drawn episodes), so the batched
    engine and the benchmark's records are one format."""
    r = result
    cost = total_cost(r.nav_steps, r.dialog_turns)
    nav = r.navigation
    seeds = [None] * len(r.success) if r.noise_seeds is None else r.noise_seeds.tolist()
    return [
        {"target": r.targets[i], "start_pose": list(r.starts[i]), "noise_seed": seeds[i],
         "success": bool(r.success[i]),
         "spl": float(nav["spl"][i]), "navigation_error_m": float(nav["navigation_error_m"][i]),
         "oracle_success": bool(nav["oracle_success"][i]), "path_length_m": float(nav["path_length_m"][i]),
         "shortest_path_m": float(nav["shortest_path_m"][i]), "nav_steps": int(r.nav_steps[i]),
         "dialog_turns": int(r.dialog_turns[i]), "cost": int(cost[i]), "path": r.paths[i],
         "path_views": [list(v) for v in r.path_views[i]] if r.path_views else []}
        for i in range(len(r.success))
    ]  # fmt: skip
