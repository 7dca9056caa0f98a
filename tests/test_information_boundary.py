"""The information boundary (docs/design.md §15): a policy, trigger, memory or scripted
baseline acts only on what the robot could know.

Each method and baseline plays the same evaluation episodes twice: once as it is, once with
every hidden field the robot must not read poisoned with random values (the dialog's true
success, whether it misled, the true and believed rooms as the outcome reports them, the
optimal distances). The poison reaches only what scoring reads afterwards, so every action must
be the same. The named upper references (``ask-new-viewpoint-oracle``) read the truth by
design: the last test shows that the poison reaches them, so the others are not equal by luck.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from .conftest import requires_data
from gvdn.benchmark.baselines import score_baseline
from gvdn.dialog.rule_policy import TriggerConfig
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.evaluation import StepRecord, evaluation_set, run_episodes
from gvdn.experiments.policies import build_agents

pytestmark = requires_data

METHODS = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a",
           "nav-rbd-a2c+memory", "gvdn-d+memory", "gvdn-a+memory")  # fmt: skip
EPISODES = 40


def _poison(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    """Random values in place of the truth the robot must not read."""
    import gvdn.agents.hierarchy as hierarchy
    from gvdn.dialog.batch import DialogBatch
    from gvdn.envs.batched import BatchedNavigation

    rng = np.random.default_rng(seed)
    monkeypatch.setattr(DialogBatch, "success", property(lambda self: rng.random(len(self.believed)) < 0.5))
    monkeypatch.setattr(hierarchy, "misled", lambda believed, true: rng.random(len(believed)) < 0.5)
    monkeypatch.setattr(BatchedNavigation, "optimal_distance",
                        lambda self: rng.integers(0, 30, self.n_envs).astype(np.int32))  # fmt: skip


def _actions(play: Any) -> list[list[int]]:
    steps: list[list[int]] = []

    def record(step: StepRecord) -> None:
        steps.append(np.where(step.live, step.actions, -1).tolist())

    play(record)
    return steps


def _config(method: str) -> ExperimentConfig:
    """The method with the ask-again trigger on (the RBD methods read it)."""
    return ExperimentConfig(method=method, house="house-I", seed=3,
                            trigger=TriggerConfig(again_after_help=True))  # fmt: skip


@pytest.mark.parametrize("method", METHODS)
def test_every_method_acts_the_same_with_the_truth_poisoned(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    config = _config(method)
    parts = build_agents([config])
    episodes = evaluation_set(parts.world, config.eval_seed, EPISODES)

    def play(recorder: Any) -> None:
        run_episodes(parts.world, config, parts.central, parts.dialog_agent, episodes,
                     vocabulary=parts.vocabulary, recorder=recorder)  # fmt: skip

    honest = _actions(play)
    _poison(monkeypatch, seed=1)
    assert _actions(play) == honest


@pytest.mark.parametrize("name", ["random", "ask-new-viewpoint"])
def test_every_baseline_acts_the_same_with_the_truth_poisoned(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    def play(recorder: Any) -> None:
        score_baseline(name, "house-I", seeds=(0,), episodes=EPISODES * 2, recorder=recorder)

    honest = _actions(play)
    _poison(monkeypatch, seed=2)
    assert _actions(play) == honest


def test_the_poison_reaches_the_upper_reference_that_reads_the_truth(monkeypatch: pytest.MonkeyPatch) -> None:
    def play(recorder: Any) -> None:
        score_baseline("ask-new-viewpoint-oracle", "house-I", seeds=(0,), episodes=EPISODES * 2, recorder=recorder)

    honest = _actions(play)
    _poison(monkeypatch, seed=2)
    assert _actions(play) != honest


def test_the_help_rule_is_the_robots_to_choose_but_never_the_oracle() -> None:
    with pytest.raises(Exception, match="help must be one of commands, executed"):
        replace(TriggerConfig(), help="oracle")
