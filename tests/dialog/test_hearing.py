"""TC-Bot's NLU error model: the operator mishears at the stated rates, the same in one dialog
(`DialogSession`, gvdn/Dialog-v0) and in many (`DialogBatch`), and never when it is off."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

from gvdn.dialog.acts import ROBOT_ACTS, SLOTLESS_ROBOT_ACTS, DialogAct
from gvdn.dialog.batch import DialogBatch
from gvdn.dialog.hearing import DRAWS_PER_ACT, INFORM, hear, hear_act
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogSession
from gvdn.errors import ConfigError
from gvdn.world.house import House
from gvdn.world.task import choose_targets

N = 40_000


def _binomial_ok(k: int, n: int, p: float) -> bool:
    """k successes of n are plausible under rate p (two-sided, α = 0.001)."""
    return stats.binomtest(k, n, p).pvalue > 1e-3


@pytest.mark.parametrize(("slot", "intent"), [(0.05, 0.0), (0.0, 0.05), (0.2, 0.3)])
def test_mishearing_happens_at_the_stated_rates(slot: float, intent: float) -> None:
    config = OperatorConfig(slot_error=slot, intent_error=intent)
    rng = np.random.default_rng(7)
    n_categories = 30
    kind = np.full(N, INFORM)
    category = rng.integers(n_categories, size=N)
    draws = rng.random((N, DRAWS_PER_ACT))
    heard_kind, heard_category = hear(kind, category, draws, config, n_categories)
    intent_changed = draws[:, 0] < intent
    assert _binomial_ok(int(intent_changed.sum()), N, intent)
    # an intent error draws one of the 8 acts uniformly: 7 in 8 of them change the act
    assert _binomial_ok(int((heard_kind != INFORM).sum()), N, intent * 7 / 8)
    still = heard_kind == INFORM
    assert (heard_category[~still] == -1).all()  # another act has no object
    # a slot error draws a category uniformly: (n - 1) in n of them change the object
    changed = still & (heard_category != category)
    assert _binomial_ok(int(changed.sum()), int(still.sum()), slot * (n_categories - 1) / n_categories)
    assert heard_category[still].min() >= 0 and heard_category[still].max() < n_categories


def test_a_slotless_act_that_becomes_an_inform_names_some_object() -> None:
    config = OperatorConfig(intent_error=1.0)
    rng = np.random.default_rng(3)
    kind = np.zeros(N, dtype=np.int64)  # greeting
    heard_kind, heard_category = hear(kind, np.full(N, -1), rng.random((N, 4)), config, 12)
    informs = heard_kind == INFORM
    assert _binomial_ok(int(informs.sum()), N, 1 / len(ROBOT_ACTS))
    assert (heard_category[informs] >= 0).all() and (heard_category[~informs] == -1).all()


def test_without_errors_nothing_is_drawn_and_everything_is_heard(house_ii: House) -> None:
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    act = DialogAct("inform", {"object": house_ii.vocabulary[0]})
    assert hear_act(act, house_ii.vocabulary, OperatorConfig(), rng) is act
    assert rng.bit_generator.state == before
    with pytest.raises(ConfigError, match="slot_error"):
        OperatorConfig(slot_error=1.5)
    target = choose_targets(house_ii)[0]
    with pytest.raises(ValueError, match="rng"):
        DialogSession(house_ii, target, int(target.start_poses[0]), OperatorConfig(slot_error=0.1))


def test_one_dialog_and_a_batch_of_one_mishear_alike(house_ii: House) -> None:
    """The same stream gives the same misheard dialog in DialogSession and DialogBatch."""
    config = OperatorConfig(slot_error=0.3, intent_error=0.3)
    target = choose_targets(house_ii)[0]
    policy_rng = np.random.default_rng(11)
    for pose in target.start_poses[:40].tolist():
        session = DialogSession(house_ii, target, pose, config, rng=np.random.default_rng(pose))
        batch = DialogBatch(house_ii, [target], 1, config)
        batch.hearing.rngs = [np.random.default_rng(pose)]
        batch.start(np.array([0]), np.array([pose]), np.array([0]))
        while not session.done:
            action = int(policy_rng.integers(len(session.action_names)))
            reward = session.step(action)
            assert batch.step(np.array([0]), np.array([action]))[0] == reward
            assert np.array_equal(batch.vectors[0], session.observation())
            assert bool(batch.done[0]) == session.done
        result = session.result()
        assert bool(batch.success[0]) == result.success
        assert batch.command_names(0) == result.commands


def test_dialog_env_mishears_with_its_own_generator(house_ii: House) -> None:
    """gvdn/Dialog-v0 with errors on: seeded, deterministic, and different from errors off."""

    def outcomes(config: OperatorConfig) -> list[bool]:
        env = gym.make("gvdn/Dialog-v0", house=house_ii, operator=config)
        env.reset(seed=5)
        out = []
        for _ in range(300):
            _, _, terminated, truncated, info = env.step(len(SLOTLESS_ROBOT_ACTS))  # the first inform
            if terminated or truncated:
                out.append(info["success"])
                env.reset()
        return out

    noisy = OperatorConfig(slot_error=0.5)
    assert outcomes(noisy) == outcomes(noisy)
    assert outcomes(noisy) != outcomes(OperatorConfig())
