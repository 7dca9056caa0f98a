"""A benchmark anyone can run: fixed public episodes and the field's metrics for any policy.

An *episode file* lists, per house and split, episodes as ``(target, start pose, noise seed)``
(`write_episodes`, ``gvdn episodes``). The committed files (``gvdn/benchmark/episodes/``:
house-I and house-II, ``val`` and ``test``, 500 episodes each) are drawn as the training's
evaluation set is drawn (a target, then one of its start poses) from the evaluation seed 20240
(``val``) and 20241 (``test``, never seen during training or model selection): the published
curves are evaluated on ``val``'s seed. Each episode's action noise comes from its own seed,
so an episode plays the same whatever else is evaluated with it. Reading the files (`Episode`,
`EpisodeSet`, `read_episodes`, `committed_episodes`, `set_episodes`) is
`gvdn.world.episode_sets`, re-exported here, so that the training side below this package
(the cross-house experiment's unseen evaluation) plays them without importing it.

`evaluate` runs any policy on them through ``gvdn/Navigation-v0`` (one episode at a time,
greedy is the policy's business) and returns one record per episode with the metrics of
docs/navigation.md §9 (success, SPL, navigation error, oracle success, path length and the
shortest path in metres, moves, dialog turns, total cost, the viewpoints visited) and a
summary with 95 % intervals. A policy is a callable ``observation → action`` or a
Stable-Baselines3 model (its ``predict``, deterministic). `gvdn evaluate RUN --episodes FILE`
evaluates a trained run's agents the same way.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import stats

from gvdn.envs.rules import World
from gvdn.errors import ConfigError
from gvdn.experiments.evaluation import evaluation_set
from gvdn.experiments.metrics import navigation_metrics, total_cost, wilson_interval
from gvdn.experiments.storage import atomic_write_text
from gvdn.world.episode_sets import (  # noqa: F401  (re-exported: the benchmark's public API)
    EPISODES_FORMAT,
    SET_EPISODES,
    SET_SPLITS,
    Episode,
    EpisodeSet,
    committed_episodes,
    read_episodes,
    set_episodes,
)
from gvdn.world.navigation import pose_parts
from gvdn.world.task import choose_targets

SPLIT_SEEDS = {"val": 20240, "test": 20241}
"""the seed each committed split is drawn from (val: the training's evaluation seed)"""
DEFAULT_EPISODES = 500


def draw_episodes(house: Any, n: int = DEFAULT_EPISODES, seed: int = SPLIT_SEEDS["val"],
                  split: str = "val") -> EpisodeSet:  # fmt: skip
    """``n`` episodes of a house by the default target rule, drawn from ``seed`` as the
    training's evaluation set is drawn; each episode's noise seed is spawned from ``seed``."""
    targets = tuple(choose_targets(house))
    world = World((house,), (targets,), (np.zeros((house.n_poses, 0), dtype=np.float32),))
    chosen, poses = evaluation_set(world, seed, n)
    noise = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence([seed, n]).spawn(n)]
    episodes = []
    for t, p, s in zip(chosen.tolist(), poses.tolist(), noise, strict=True):
        v, h, e = pose_parts(p)
        episodes.append(Episode(targets[t].category, (house.viewpoints[v].id, h, e), s))
    return EpisodeSet(house.name, house.scan, split, seed, tuple(episodes))


def write_episodes(episodes: EpisodeSet, path: str | Path) -> Path:
    """Write an episode file (JSON, atomically)."""
    data = {"format": EPISODES_FORMAT, "version": 1, **{k: v for k, v in asdict(episodes).items()
                                                         if k != "episodes"},
            "episodes": [{"target": e.target, "start_pose": list(e.start_pose), "noise_seed": e.noise_seed}
                         for e in episodes.episodes]}  # fmt: skip
    path = Path(path)
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")
    return path


@dataclass
class EpisodeRecord:
    """One evaluated episode (docs/navigation.md §9)."""

    target: str
    start_pose: tuple[str, int, int]
    noise_seed: int
    success: bool
    spl: float
    navigation_error_m: float
    oracle_success: bool
    path_length_m: float
    shortest_path_m: float
    nav_steps: int
    dialog_turns: int
    cost: int
    path: list[str] = field(default_factory=list)
    """the viewpoint ids visited, in order, the start included (a viewpoint once per visit)"""
    path_views: list[tuple[int, int]] = field(default_factory=list)
    """beside each of ``path``: (heading index, elevation index) on arrival (R2R's trajectory
    file, `gvdn.benchmark.trajectories`)"""


Policy = Callable[[np.ndarray], int]


def as_policy(policy: Any) -> Policy:
    """A callable ``observation → action`` from a callable or a Stable-Baselines3 model."""
    if hasattr(policy, "predict") and not callable(policy):  # a Stable-Baselines3 model
        return lambda obs: int(np.asarray(policy.predict(obs, deterministic=True)[0]).reshape(-1)[0])
    if not callable(policy):
        raise ConfigError("a policy is a callable observation -> action or a model with predict()")
    return lambda obs: int(policy(obs))


def evaluate(
    policy: Any,
    house: Any,
    episodes: EpisodeSet | Sequence[Episode] | str | Path,
    *,
    env: Any = None,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Evaluate ``policy`` on ``episodes`` in ``house``; ``{"episodes": [...], "summary": ...}``.

    Args:
        policy: a callable ``observation → action`` or a Stable-Baselines3 model.
        house: a house name, scan id or `House`.
        episodes: an `EpisodeSet`, its episodes, or an episode file's path.
        env: an environment to use instead of ``gymnasium.make("gvdn/Navigation-v0", house,
            **env_kwargs)`` (e.g. wrapped in `FollowCommands`); its unwrapped env must be a
            `NavigationEnv` of the house.
        env_kwargs: passed to ``gvdn/Navigation-v0`` (``dialog``, ``dialog_policy``, ...).
    """

    if isinstance(episodes, str | Path):
        episodes = read_episodes(episodes)
    if _is_run_policy(policy):  # a trained run: the one evaluation of runs (run_policy.py)
        from gvdn.benchmark.run_policy import evaluate_policy

        if not isinstance(episodes, EpisodeSet):
            raise ConfigError("a trained run plays an EpisodeSet or an episode file")
        if env is not None or env_kwargs:
            raise ConfigError("a trained run plays with its own settings: drop env and the env options")
        out = evaluate_policy(policy, [episodes])
        return {"episodes": [{k: v for k, v in r.items() if k != "house"} for r in out["episodes"]],
                "summary": out["summary"]}  # fmt: skip
    items = episodes.episodes if isinstance(episodes, EpisodeSet) else tuple(episodes)
    act = as_policy(policy)
    env = env if env is not None else gym.make("gvdn/Navigation-v0", house=house, **env_kwargs)
    nav = env.unwrapped
    by_name = {t.category: t for t in nav.targets}
    records = []
    for e in items:
        if e.target not in by_name:
            raise ConfigError(f"target {e.target!r} is not a target of {nav.house.name}")
        obs, info = env.reset(seed=e.noise_seed, options={"target": e.target, "start_pose": e.start_pose})
        path, views = [info["pose"][0]], [tuple(info["pose"][1:])]
        turns, done = 0, False
        while not done:
            obs, _, terminated, truncated, info = env.step(act(obs))
            turns += int(info.get("dialog_turns", 0))
            if info["pose"][0] != path[-1]:
                path.append(info["pose"][0])
                views.append(tuple(info["pose"][1:]))
            done = terminated or truncated
        success = bool(info["success"])
        indices = [nav.house.viewpoint_index[v] for v in path]
        metrics = navigation_metrics(nav.house, by_name[e.target], indices, success)
        records.append(EpisodeRecord(e.target, e.start_pose, e.noise_seed, success, **metrics,
                                     nav_steps=int(info["nav_steps"]), dialog_turns=turns,
                                     cost=int(total_cost(int(info["nav_steps"]), turns)), path=path,
                                     path_views=views))  # fmt: skip
    return {"episodes": [asdict(r) for r in records], "summary": summarize(records)}


def summarize(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Means with 95 % intervals: Wilson for the rates, Student-t for the others."""

    n = len(records)
    out: dict[str, Any] = {"episodes": n}
    for key in ("success", "oracle_success"):
        k = sum(bool(getattr(r, key)) for r in records)
        low, high = wilson_interval(k, n)
        out[key] = {"mean": k / n if n else float("nan"), "ci95": [low, high]}
    for key in ("spl", "navigation_error_m", "path_length_m", "shortest_path_m", "nav_steps",
                "dialog_turns", "cost"):  # fmt: skip
        values = np.array([float(getattr(r, key)) for r in records])
        mean = float(values.mean()) if n else float("nan")
        half = float(stats.t.ppf(0.975, n - 1) * values.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
        out[key] = {"mean": mean, "ci95": [mean - half, mean + half]}
    return out


def _is_run_policy(policy: Any) -> bool:
    """A trained run's `gvdn.experiments.policies.Policy` (it plays on the batched engine)."""
    from gvdn.experiments.policies import Policy as RunPolicy

    return isinstance(policy, RunPolicy)


def evaluate_set(policy: Any, name: str, **env_kwargs: Any) -> dict[str, Any]:
    """`evaluate` on every scan of a named house set (``r2r-val-unseen``, ``r2r-test``) with
    its committed episodes (`set_episodes`): ``{"episodes": [...], "summary": ...,
    "per_house": {scan: summary}}``, each episode record naming its house. A trained run's
    `Policy` plays all houses at once on the batched engine (`gvdn.benchmark.run_policy`),
    every episode with its own noise seed: the figures of its ``unseen.json``."""
    if _is_run_policy(policy):
        from gvdn.benchmark.run_policy import evaluate_policy

        if env_kwargs:
            raise ConfigError("a trained run plays with its own settings: drop the env options")
        return evaluate_policy(policy, set_episodes(name))
    records: list[dict[str, Any]] = []
    per_house: dict[str, Any] = {}
    for episode_set in set_episodes(name):
        out = evaluate(policy, episode_set.scan, episode_set, **env_kwargs)
        per_house[episode_set.scan] = out["summary"]
        records += [{"house": episode_set.scan, **r} for r in out["episodes"]]
    fields = {f for f in EpisodeRecord.__dataclass_fields__}
    summary = summarize([EpisodeRecord(**{k: v for k, v in r.items() if k in fields}) for r in records])
    return {"episodes": records, "summary": summary, "per_house": per_house}
