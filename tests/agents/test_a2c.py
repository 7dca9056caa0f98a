"""A2C's n-step returns and which steps train the actor and the critic."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gvdn.agents.a2c import A2CConfig, A2CGroup
from gvdn.agents.base import Transitions
from gvdn.errors import ConfigError


def _step(obs: np.ndarray, reward: float, next_obs: np.ndarray, *, terminated: bool = False,
          truncated: bool = False, learn: bool = True, chosen: bool = True, action: int = 0) -> Transitions:  # fmt: skip
    n = len(obs)
    return Transitions(
        seeds=np.zeros(n, dtype=np.int64), obs=obs, actions=np.full(n, action),
        rewards=np.full(n, reward), next_obs=next_obs, terminated=np.full(n, terminated),
        truncated=np.full(n, truncated), learn=np.full(n, learn), chosen=np.full(n, chosen),
    )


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
    step = Transitions(
        seeds=np.array([0, 1]), obs=obs, actions=np.zeros(2, dtype=np.int64), rewards=np.ones(2),
        next_obs=obs, terminated=np.zeros(2, bool), truncated=np.zeros(2, bool),
        learn=np.ones(2, bool), chosen=np.ones(2, bool),
    )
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


def _autograd_update(agent: A2CGroup) -> dict[str, np.ndarray]:
    """The A2C update with the readable loss (`gvdn.agents.a2c.a2c_loss`, autograd) and torch's
    RMSprop step: the reference of the fused update."""
    from gvdn.agents.a2c import a2c_loss
    from gvdn.agents.stacked import clip_grad_norm, trainable

    c, s, steps = agent.config, agent.n_seeds, agent.rollout

    def stacked(name: str, dtype: object = None) -> torch.Tensor:
        x = np.stack([getattr(st, name) for st in steps])
        x = x.reshape(len(steps), s, -1, *x.shape[2:]).swapaxes(0, 1)
        return torch.from_numpy(np.ascontiguousarray(x.reshape(s, -1, *x.shape[3:]), dtype=dtype))  # type: ignore[call-overload]

    returns = torch.from_numpy(agent.returns().reshape(len(steps), s, -1).swapaxes(0, 1).reshape(s, -1).copy()).float()
    actions = stacked("actions").clamp(max=agent.n_actions - 1)
    mask = stacked("learn", np.float32) * (stacked("actions") < agent.n_actions).float()
    actor_mask = mask if c.imitate_commands else mask * stacked("chosen", np.float32)
    grads = list(a2c_loss(agent.actor, agent.critic, stacked("obs"), actions, returns, mask, actor_mask,
                          c.value_coef, c.entropy_coef))  # fmt: skip
    terms = grads.pop()
    clip_grad_norm(grads, c.max_grad_norm)  # type: ignore[arg-type]
    for net, opt, grad in ((agent.actor, agent.actor_optimizer, grads[0]), (agent.critic, agent.critic_optimizer, grads[1])):
        leaf, _ = trainable(net, None)
        opt.step(None, leaf, grad)  # type: ignore[arg-type]
    return {k: v.double().numpy() for k, v in terms.items()}  # type: ignore[union-attr]


@pytest.mark.parametrize("imitate", [False, True])
def test_the_update_is_autograd_s_and_torch_rmsprop_s(imitate: bool) -> None:
    """The written-out gradients (gvdn/agents/fused.py) against autograd, over three updates of
    three seeds, with the gradient clip active and commands and triggered dialogs in the rollout."""
    import copy

    config = A2CConfig(hidden=7, entropy_coef=0.05, max_grad_norm=0.3, imitate_commands=imitate)
    agent = A2CGroup(9, 5, config, [0, 1, 2])
    reference = copy.deepcopy(agent)
    rng = np.random.default_rng(0)
    seeds = np.repeat(np.arange(3), 4)
    start = agent.actor.flat.clone()
    for _ in range(3):
        for _ in range(config.n_steps):
            n = len(seeds)
            step = Transitions(
                seeds=seeds, obs=rng.standard_normal((n, 9)).astype(np.float32),
                actions=rng.integers(6, size=n), rewards=rng.standard_normal(n),
                next_obs=rng.standard_normal((n, 9)).astype(np.float32),
                terminated=rng.random(n) < 0.2, truncated=rng.random(n) < 0.2,
                learn=rng.random(n) < 0.8, chosen=rng.random(n) < 0.8,
            )
            agent.observe(step)
            reference.observe(step)
        expected = _autograd_update(reference)
        reference.rollout = []
        logs = agent.update()
        for k, v in expected.items():
            np.testing.assert_allclose(logs[k], v, rtol=1e-5, atol=1e-6)
    for mine, theirs in ((agent.actor, reference.actor), (agent.critic, reference.critic)):
        torch.testing.assert_close(mine.flat, theirs.flat, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(agent.actor_optimizer.square_avg, reference.actor_optimizer.square_avg, rtol=1e-4, atol=1e-10)
    assert (agent.actor.flat - start).abs().max() > 1e-3  # it learned something
    assert agent.actor_optimizer.steps.tolist() == reference.actor_optimizer.steps.tolist() == [3, 3, 3]


def test_the_autograd_gradients_train_as_the_fused_ones() -> None:
    """``a2c.gradients = "autograd"`` (the readable loss) and ``"fused"`` give the same updates
    up to float rounding over five updates of two seeds."""
    from dataclasses import replace

    config = A2CConfig(hidden=16, entropy_coef=0.05)
    fused = A2CGroup(12, 6, config, [0, 1])
    readable = A2CGroup(12, 6, replace(config, gradients="autograd"), [0, 1])
    rng = np.random.default_rng(1)
    seeds = np.repeat(np.arange(2), 5)
    for _ in range(5 * config.n_steps):
        n = len(seeds)
        step = Transitions(
            seeds=seeds, obs=rng.standard_normal((n, 12)).astype(np.float32), actions=rng.integers(6, size=n),
            rewards=rng.standard_normal(n), next_obs=rng.standard_normal((n, 12)).astype(np.float32),
            terminated=rng.random(n) < 0.2, truncated=np.zeros(n, dtype=bool), learn=np.ones(n, dtype=bool),
            chosen=rng.random(n) < 0.9,
        )  # fmt: skip
        fused.observe(step)
        readable.observe(step)
        logs, other = fused.update(), readable.update()
        for k in logs:
            np.testing.assert_allclose(logs[k], other[k], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(fused.actor.flat, readable.actor.flat, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(fused.critic.flat, readable.critic.flat, rtol=1e-5, atol=1e-6)
    with pytest.raises(ConfigError, match="a2c.gradients"):
        A2CConfig(gradients="numeric")
