"""A2C's n-step returns and which steps train the actor and the critic."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gvdn.agents.a2c import A2CConfig, A2CGroup
from gvdn.agents.base import Transitions


def _step(obs: np.ndarray, reward: float, next_obs: np.ndarray, *, terminated: bool = False,
          truncated: bool = False, learn: bool = True, chosen: bool = True, action: int = 0) -> Transitions:  # fmt: skip
    n = len(obs)
    return Transitions(np.zeros(n, dtype=np.int64), obs, np.full(n, action), np.full(n, reward),
                       next_obs, np.full(n, terminated), np.full(n, truncated), np.full(n, learn),
                       np.full(n, chosen))  # fmt: skip


def _states(k: int) -> np.ndarray:
    return np.eye(4, dtype=np.float32)[[k]]


def test_returns_bootstrap_at_the_end_and_through_truncation_not_termination() -> None:
    agent = A2CGroup(4, 2, A2CConfig(gamma=0.5), [0])
    v = {k: agent.values(_states(k))[0] for k in range(4)}
    agent.observe(_step(_states(0), 1.0, _states(1)))
    agent.observe(_step(_states(1), 2.0, _states(2), truncated=True))  # time limit: bootstrap V(s2)
    agent.observe(_step(_states(3), 3.0, _states(1), terminated=True))  # target reached: no V
    agent.observe(_step(_states(0), 4.0, _states(3)))  # the rollout ends: bootstrap V(s3)
    ret = agent.returns()[:, 0]
    assert ret[3] == pytest.approx(4.0 + 0.5 * v[3])
    assert ret[2] == pytest.approx(3.0)
    assert ret[1] == pytest.approx(2.0 + 0.5 * v[2])
    assert ret[0] == pytest.approx(1.0 + 0.5 * ret[1])


def _grads_after_update(**marks: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Actor and critic parameter changes of one update on a rollout of identical steps."""
    config = A2CConfig(n_steps=2, lr=1e-2, entropy_coef=0.0)
    agent = A2CGroup(4, 2, config, [0])
    actor, critic = agent.actor.flat.clone(), agent.critic.flat.clone()
    for _ in range(2):
        agent.observe(_step(_states(0), 1.0, _states(1), **marks))
    agent.update()
    return agent.actor.flat - actor, agent.critic.flat - critic


def test_executed_commands_train_the_critic_not_the_actor() -> None:
    actor, critic = _grads_after_update(chosen=False)
    assert torch.count_nonzero(actor) == 0 and torch.count_nonzero(critic) > 0
    actor, critic = _grads_after_update(chosen=True)
    assert torch.count_nonzero(actor) > 0 and torch.count_nonzero(critic) > 0


def test_steps_forced_by_the_trigger_train_nothing() -> None:
    actor, critic = _grads_after_update(learn=False)
    assert torch.count_nonzero(actor) == 0 and torch.count_nonzero(critic) == 0


def test_commands_train_the_actor_when_imitating() -> None:
    config = A2CConfig(n_steps=1, lr=1e-2, entropy_coef=0.0, imitate_commands=True)
    agent = A2CGroup(4, 2, config, [0])
    before = agent.actor.flat.clone()
    agent.observe(_step(_states(0), 1.0, _states(1), chosen=False))
    agent.update()
    assert torch.count_nonzero(agent.actor.flat - before) > 0


def test_update_waits_for_n_steps_and_logs_per_seed() -> None:
    agent = A2CGroup(4, 2, A2CConfig(n_steps=3), [0, 1])
    obs = np.concatenate([_states(0), _states(2)])
    step = Transitions(np.array([0, 1]), obs, np.zeros(2, dtype=np.int64), np.ones(2), obs,
                       np.zeros(2, bool), np.zeros(2, bool), np.ones(2, bool), np.ones(2, bool))  # fmt: skip
    for k in range(3):
        agent.observe(step)
        logs = agent.update()
        assert (logs == {}) == (k < 2)  # nothing logged before the rollout is full
    assert agent.updates.tolist() == [1, 1] and agent.rollout == []
    assert np.isfinite(logs["entropy"]).all()


def test_acting_gives_the_previous_forward_pass_bit_for_bit() -> None:
    """π and V through the preallocated acting buffers are exactly what `mlp_forward` gave."""
    from gvdn.agents.stacked import mlp_forward

    gen = torch.Generator().manual_seed(1)
    for n_seeds, rows in [(1, 10), (3, 30)]:
        agent = A2CGroup(194, 6, A2CConfig(), list(range(n_seeds)))
        agent.actor.flat.copy_(torch.randn(agent.actor.flat.shape, generator=gen) * 0.3)
        obs = torch.randn(rows, 194, generator=gen).numpy()
        x = torch.from_numpy(obs).view(n_seeds, -1, 194)
        logits = mlp_forward(agent.actor.params, x).reshape(rows, -1)
        assert np.array_equal(agent.probabilities(obs), torch.softmax(logits.double(), dim=1).numpy())
        values = mlp_forward(agent.critic.params, x).reshape(-1).double().numpy()
        assert np.array_equal(agent.values(obs), values)
        assert np.array_equal(agent.act(obs, np.repeat(np.arange(n_seeds), rows // n_seeds), False, 0.0),
                              logits.argmax(dim=1).numpy())  # fmt: skip
