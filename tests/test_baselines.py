"""The scripted baselines, scored by the evaluation path of trained runs (docs/benchmark.md, "Scripted baselines")."""

from __future__ import annotations

import numpy as np
import pytest

from gvdn.benchmark import SET_EPISODES, set_episodes
from gvdn.benchmark.baselines import baseline, score_baseline
from gvdn.errors import ConfigError
from gvdn.experiments.evaluation import world_episodes

from .conftest import requires_data


def test_an_unknown_baseline_lists_them() -> None:
    with pytest.raises(ConfigError, match="random, ask-new-viewpoint, ask-new-viewpoint-oracle, oracle-dialog"):
        baseline("ask")


@requires_data
def test_asking_beats_random_moves_and_the_best_dialog_never_misleads() -> None:
    rates = {}
    for name in ("random", "ask-new-viewpoint", "oracle-dialog"):
        result = score_baseline(name, "house-I", seeds=(0, 1), episodes=60)
        rates[name] = result.success_rate
        summary = result.dialog_summary()
        if name == "random":
            assert result.dialogs.sum() == 0
        else:
            assert summary["dialogs_per_episode"] >= 1  # it asks at its start viewpoint
    assert rates["random"] < 0.2 < rates["ask-new-viewpoint"] - 0.3
    assert rates["oracle-dialog"] >= rates["ask-new-viewpoint"] - 0.05
    assert score_baseline("oracle-dialog", "house-I", seeds=(0,), episodes=60).misled_dialogs.sum() == 0


@requires_data
def test_the_same_seeds_give_the_same_episodes_and_numbers() -> None:
    a = score_baseline("ask-new-viewpoint", "house-II", seeds=(3,), episodes=20)
    b = score_baseline("ask-new-viewpoint", "house-II", seeds=(3,), episodes=20)
    assert a.paths == b.paths and (a.success == b.success).all()
    c = score_baseline("ask-new-viewpoint", "house-II", seeds=(4,), episodes=20)
    assert a.targets == c.targets and a.starts == c.starts  # the episodes do not depend on the seed
    assert a.paths != c.paths


def test_the_committed_set_episodes_are_one_file_per_scan() -> None:
    files = set_episodes("r2r-val-unseen")
    assert len(files) == 11 and {len(f.episodes) for f in files} == {SET_EPISODES}
    assert {f.split for f in files} == {"val"} and {f.split for f in set_episodes("r2r-test")} == {"test"}
    with pytest.raises(ConfigError, match="no committed episodes"):
        set_episodes("r2r-train")


@requires_data
def test_set_episodes_play_as_written(tmp_path: object) -> None:
    """world_episodes maps a file's (target, start pose) to the batched evaluation's indices."""
    from gvdn.benchmark import committed_episodes
    from gvdn.experiments.config import ExperimentConfig
    from gvdn.experiments.houses import build_world

    world = build_world(ExperimentConfig(house="house-I"), ["house-I"])
    episodes = committed_episodes("8194nk5LbLH", "val")
    targets, poses, noise = world_episodes(world, [episodes])
    assert [world.targets[0][t].category for t in targets] == [e.target for e in episodes.episodes]
    assert noise.tolist() == [e.noise_seed for e in episodes.episodes]  # each episode's own noise
    house = world.houses[0]
    assert [house.viewpoints[p // 36].id for p in poses] == [e.start_pose[0] for e in episodes.episodes]
    result = score_baseline("random", "house-I", seeds=(0,), episodes=None)  # a name, not a set: drawn
    assert len(result.success) == 100
    assert np.isfinite(result.mean("spl"))


@requires_data
def test_the_fields_dialog_measures() -> None:
    """DialNav's localization error, turns per episode and Ask4Help's help share: the best
    dialog never guesses the wrong room; the rule dialog sometimes does, some metres away."""
    best = score_baseline("oracle-dialog", "house-I", seeds=(0,), episodes=40).dialog_summary()
    rule = score_baseline("ask-new-viewpoint", "house-I", seeds=(0,), episodes=40).dialog_summary()
    assert best["wrong_room_share"] == 0.0 and best["localization_error_m"] == 0.0
    assert 0.0 < rule["wrong_room_share"] < 1.0 and rule["localization_error_m"] > 0.0
    assert rule["wrong_room_share"] == pytest.approx(rule["misled_share"] / (rule["misled_share"] + rule["dialog_success"]), abs=0.1)
    for d in (best, rule):
        assert 0.0 < d["help_share"] < 1.0 and d["dialog_turns_per_episode"] > 0.0
