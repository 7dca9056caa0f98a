"""One evaluation (docs/benchmark.md, "One evaluation"): an episode of a file plays its own
noise seed, so it gives the same result alone or in any batch, and the batched engine that
scores runs agrees with a policy played on ``gvdn/Navigation-v0`` episode by episode."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

from gvdn.benchmark import committed_episodes, evaluate
from gvdn.benchmark.run_policy import evaluate_policy
from gvdn.envs.wrappers import AskByRule, FollowCommands
from gvdn.experiments.policies import Policy, load_policy

from .conftest import requires_data

pytestmark = requires_data
RUNS = Path(__file__).resolve().parents[1] / "docs/results/policies/runs/line-of-sight_scene"


def _first(house: str, n: int) -> Any:
    episodes = committed_episodes(house)
    return replace(episodes, episodes=episodes.episodes[:n])


def _outcomes(out: dict[str, Any], house: str | None = None) -> list[tuple[Any, ...]]:
    return [(r["target"], tuple(r["start_pose"]), r["success"], tuple(r["path"]), r["dialog_turns"])
            for r in out["episodes"] if house is None or r.get("house") == house]  # fmt: skip


@pytest.mark.parametrize("method", ["nav-rbd-a2c", "gvdn-a+memory"])
def test_an_episode_plays_the_same_alone_or_among_others(method: str) -> None:
    policy = load_policy(RUNS / f"{method.split('+')[0]}__house-I__0") if "+" not in method else None
    if policy is None:  # a +memory policy of house-II (scene features, so it plays house-I too)
        policy = load_policy(Path(__file__).resolve().parents[1] / "docs/results/person-dialog-memory/runs/"
                             "line-of-sight_scene_person-dialog/gvdn-a+memory__house-II__0")  # fmt: skip
    house_i, house_ii = _first("house-I", 25), _first("house-II", 25)
    alone = evaluate_policy(policy, [house_i])
    among = evaluate_policy(policy, [house_ii, house_i])
    assert _outcomes(alone) == _outcomes(among, "8194nk5LbLH")
    assert all(r["noise_seed"] == e.noise_seed for r, e in zip(alone["episodes"], house_i.episodes, strict=True))


def _on_the_gym_env(policy: Policy, episodes: Any) -> dict[str, Any]:
    """The run's agents on ``gvdn/Navigation-v0`` one episode at a time: the wrappers'
    hierarchy (`FollowCommands`, `AskByRule`) and the run's settings."""
    config = policy.config
    kind = config.spec.dialog
    kwargs: dict[str, Any] = {}
    if kind == "rule":
        kwargs["dialog_policy"] = config.rule_dialog
    if kind == "learned":
        kwargs["dialog_policy"] = lambda state, info: policy.say(state)
    env = gym.make("gvdn/Navigation-v0", house=policy.house, dialog=kind, visual=config.task.visual,
                   perception=config.task.perception, noise=config.task.noise,
                   targets=[t.category for t in policy.targets], rewards=config.rewards,
                   dialog_rewards=config.dialog_rewards, operator=config.operator,
                   max_steps=config.task.max_steps, max_start_distance=config.task.max_start_distance,
                   **kwargs)  # fmt: skip
    env = FollowCommands(env, config.operator.max_commands)
    if kind == "rule":
        env = AskByRule(env, config.trigger)
    return evaluate(policy.act, policy.house, episodes, env=env)


@pytest.mark.parametrize("method", ["nav-a2c", "nav-rbd-a2c", "nav-rbd-a2c ask-again", "gvdn-a"])
def test_the_batched_engine_agrees_with_the_gym_env_episode_by_episode(method: str) -> None:
    policy = load_policy(RUNS / f"{method.split()[0]}__house-I__0")
    if method.endswith("ask-again"):  # the ask-again rule from what the robot sees, both ways
        policy.config = replace(policy.config, trigger=replace(policy.config.trigger, again_after_help=True))
    episodes = _first("house-I", 40)
    batched = evaluate(policy, policy.house, episodes)  # a Policy: the batched engine
    assert _outcomes(batched) == _outcomes(_on_the_gym_env(policy, episodes))


def test_evaluate_on_a_set_name_plays_its_committed_files(monkeypatch: pytest.MonkeyPatch) -> None:
    """`Policy.evaluate_on("r2r-val-unseen")` plays the set's files, as ``unseen.json``."""
    import gvdn.experiments.policies as policies

    seen: dict[str, Any] = {}

    def spy(config: Any, central: Any, dialog: Any, houses: Any, **kwargs: Any) -> Any:
        seen.update(houses=list(houses), sets=kwargs["episode_sets"])
        raise StopIteration

    monkeypatch.setattr(policies, "evaluate_on_houses", spy)
    policy = load_policy(RUNS / "nav-a2c__house-I__0")
    with pytest.raises(StopIteration):
        policy.evaluate_on("r2r-val-unseen")
    assert len(seen["houses"]) == 11 and [s.scan for s in seen["sets"]] == seen["houses"]
    assert json.dumps(sorted(seen["houses"]))  # the scans, not the set's name
