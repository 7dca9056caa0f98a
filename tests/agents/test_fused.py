"""The fused DQN update (gvdn/agents/fused.py) is the gradient of the readable loss
(`gvdn.agents.dqn.td_loss`, by autograd) and torch's RMSprop step,
seed by seed, for a seed alone and for the seeds of a group that are due."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from gvdn.agents.dqn import DQNConfig, DQNGroup, td_loss
from gvdn.agents.fused import CHUNK_ROWS

OBS, ACTIONS = 7, 4


def _group(seeds: list[int], batch_size: int = 32, hidden: int = 9, **kw: object) -> DQNGroup:
    config = DQNConfig(hidden=hidden, batch_size=batch_size, lr=1e-2, learning_starts=0, **kw)  # type: ignore[arg-type]
    agent = DQNGroup(OBS, ACTIONS, config, seeds)
    rng = np.random.default_rng(len(seeds))
    agent.target.flat += 0.1 * torch.from_numpy(rng.standard_normal(agent.target.flat.shape).astype(np.float32))
    for s in range(len(seeds)):
        n = 300 + 50 * s
        agent.buffer.add(s, rng.standard_normal((n, OBS)).astype(np.float32), rng.integers(ACTIONS, size=n),
                         rng.standard_normal(n), rng.standard_normal((n, OBS)).astype(np.float32),
                         rng.random(n) < 0.2)  # fmt: skip
    return agent


def _module(flat: torch.Tensor, agent: DQNGroup) -> nn.Sequential:
    """The seed's network as nn.Linear layers holding a copy of its flat row."""
    n_in, hidden, n_out = agent.q.shape
    w1, b1, w2, b2 = (p[0] for p in agent.q.views(flat[None]))
    net = nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, n_out))
    with torch.no_grad():
        net[0].weight.copy_(w1.t()), net[0].bias.copy_(b1[0]), net[2].weight.copy_(w2.t()), net[2].bias.copy_(b2[0])
    return net


def _flat(net: nn.Sequential) -> torch.Tensor:
    return torch.cat([net[0].weight.t().reshape(-1), net[0].bias, net[2].weight.t().reshape(-1), net[2].bias])


def _reference(agent: DQNGroup, s: int, steps: int) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor], list[float]]:
    """Seed ``s``'s ``steps`` minibatch steps by autograd and torch.optim.RMSprop, on the
    minibatches `GroupReplay.sample` draws: (parameters, square_avg, gradients, losses)."""
    c = agent.config
    rng = copy.deepcopy(agent.rngs[s])
    online = _module(agent.q.flat[s].clone(), agent)
    target = _module(agent.target.flat[s].clone(), agent)
    opt = torch.optim.RMSprop(online.parameters(), lr=c.lr, alpha=c.rmsprop_alpha, eps=c.rmsprop_eps)
    grads, losses = [], []
    for _ in range(steps):
        b = agent.buffer.sample(np.array([s]), c.batch_size, [rng] * (s + 1))
        loss = td_loss(online, target, b.obs[0], b.action[0], b.reward[0], b.next_obs[0], b.terminated[0], c.gamma)
        opt.zero_grad()
        loss.backward()
        grads.append(torch.cat([online[0].weight.grad.t().reshape(-1), online[0].bias.grad,  # type: ignore[union-attr]
                                online[2].weight.grad.t().reshape(-1), online[2].bias.grad]))  # type: ignore[union-attr]  # fmt: skip
        opt.step()
        losses.append(loss.item())
    w1, b1, w2, b2 = (opt.state[p]["square_avg"] for p in online.parameters())
    square_avg = torch.cat([w1.t().reshape(-1), b1, w2.t().reshape(-1), b2])
    return _flat(online).detach(), square_avg, grads, losses


def test_one_step_is_autograd_and_torch_rmsprop_for_one_seed() -> None:
    agent = _group([0])
    params, square_avg, grads, losses = _reference(agent, 0, 1)
    sums = agent.td.learn(np.array([1]), agent.rngs)
    torch.testing.assert_close(agent.td._grad[0], grads[0], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(agent.q.flat[0], params, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(agent.optimizer.square_avg[0], square_avg, rtol=1e-5, atol=1e-9)
    assert sums[0, 0] == pytest.approx(losses[0], rel=1e-5)


def test_a_group_steps_only_its_due_seeds_each_as_alone() -> None:
    """Seeds 0 and 2 of 4 step (3 and 1 steps): each equals its own autograd run; seeds 1 and 3
    (and every target network) are untouched."""
    agent = _group([5, 6, 7, 8])
    steps = np.array([3, 0, 1, 0])
    reference = {s: _reference(agent, s, int(steps[s])) for s in (0, 2)}
    untouched = agent.q.flat[[1, 3]].clone(), agent.optimizer.square_avg[[1, 3]].clone()
    target = agent.target.flat.clone()
    sums = agent.td.learn(steps, agent.rngs)
    for s, (params, square_avg, _, losses) in reference.items():
        torch.testing.assert_close(agent.q.flat[s], params, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(agent.optimizer.square_avg[s], square_avg, rtol=1e-5, atol=1e-9)
        assert sums[0, s] == pytest.approx(sum(losses), rel=1e-5)
    assert torch.equal(agent.q.flat[[1, 3]], untouched[0])
    assert torch.equal(agent.optimizer.square_avg[[1, 3]], untouched[1])
    assert torch.equal(agent.target.flat, target) and (sums[:, [1, 3]] == 0).all()


def test_the_last_gradient_of_a_group_is_autograd_s() -> None:
    agent = _group([1, 2, 3])
    steps = np.array([1, 1, 0])
    reference = {s: _reference(agent, s, 1) for s in (0, 1)}
    agent.td.learn(steps, agent.rngs)
    for s in (0, 1):
        torch.testing.assert_close(agent.td._grad[s], reference[s][2][0], rtol=1e-5, atol=1e-6)


def test_runs_longer_than_a_chunk_and_the_schedule_s_counts() -> None:
    """Enough steps that the targets are computed in several chunks; through `update`."""
    batch = 64
    n = CHUNK_ROWS // batch + 3
    agent = _group([0, 1], batch_size=batch, gradient_steps=n, update_every_episodes=1)
    reference = {s: _reference(agent, s, n) for s in (0, 1)}
    agent.end_episodes(np.array([1, 1]), np.array([0, 0]))
    logs = agent.update()
    for s in (0, 1):
        torch.testing.assert_close(agent.q.flat[s], reference[s][0], rtol=1e-4, atol=1e-6)
        assert logs["td_loss"][s] == pytest.approx(np.mean(reference[s][3]), rel=1e-5)
    assert agent.optimizer.steps.tolist() == [n, n]


def test_the_sampled_minibatches_are_sample_s() -> None:
    """The indices drawn for all the steps at once are those of one `sample` call per step."""
    agent = _group([0])
    rng = copy.deepcopy(agent.rngs[0])
    expected = [agent.buffer.sample(np.array([0]), 32, [rng]).obs for _ in range(3)]
    agent.td.learn(np.array([3]), agent.rngs)
    rows = agent.td._obs[: 3 * 32 * OBS].view(3, 32, OBS)
    for i in range(3):
        assert torch.equal(rows[i], expected[i][0])
    assert agent.rngs[0].random() == rng.random()
