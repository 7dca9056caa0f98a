"""DQN's update is the TD rule of the paper, with a target network, on the paper's schedule;
the stacked networks and optimizer are exactly torch's, seed by seed."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from gvdn.agents.base import Transitions
from gvdn.agents.dqn import DQNConfig, DQNGroup
from gvdn.agents.stacked import StackedMLP, StackedRMSprop, mlp_forward, trainable


def _fill(agent: DQNGroup, seed: int, obs: np.ndarray, action: int, reward: float,
          nxt: np.ndarray, terminated: bool) -> None:  # fmt: skip
    n = len(obs)
    agent.buffer.add(seed, obs, np.full(n, action), np.full(n, reward), nxt, np.full(n, terminated))


def _q(agent: DQNGroup, obs: np.ndarray, seed: int = 0) -> np.ndarray:
    return agent.q_values(obs, np.full(len(obs), seed))


def test_td_update_moves_q_towards_the_target() -> None:
    config = DQNConfig(hidden=8, lr=1e-2, batch_size=4, gradient_steps=300, learning_starts=0,
                       update_every_episodes=1)  # fmt: skip
    agent = DQNGroup(2, 2, config, [0])
    obs = np.array([[1.0, 0.0]] * 4, dtype=np.float32)
    nxt = np.array([[0.0, 1.0]] * 4, dtype=np.float32)
    _fill(agent, 0, obs, 0, 1.0, nxt, False)
    with torch.no_grad():
        target = mlp_forward(agent.target.params, torch.from_numpy(nxt[None, :1]))
    expected = 1.0 + 0.9 * target.max().item()
    agent.end_episodes(np.array([1]), np.array([0]))
    logs = agent.update()
    assert abs(_q(agent, obs[:1])[0, 0] - expected) < 0.05
    assert logs["td_loss"][0] >= 0 and np.isfinite(logs["mean_q"][0])


def test_terminal_transitions_do_not_bootstrap() -> None:
    config = DQNConfig(hidden=8, lr=1e-2, batch_size=4, gradient_steps=300, learning_starts=0,
                       update_every_episodes=1)  # fmt: skip
    agent = DQNGroup(2, 2, config, [1])
    obs = np.array([[1.0, 0.0]] * 4, dtype=np.float32)
    _fill(agent, 0, obs, 1, 10.0, obs, True)
    agent.end_episodes(np.array([1]), np.array([0]))
    agent.update()
    assert abs(_q(agent, obs[:1])[0, 1] - 10.0) < 0.2


def test_epsilon_schedule_decays_linearly_then_stays() -> None:
    config = DQNConfig(eps_start=1.0, eps_end=0.1, eps_decay_fraction=0.5)
    assert config.epsilon(0.0) == 1.0
    assert abs(config.epsilon(0.25) - 0.55) < 1e-9
    assert abs(config.epsilon(0.5) - 0.1) < 1e-12 and config.epsilon(0.9) == config.epsilon(0.5)


def test_update_schedule_every_20_episodes_and_target_every_200() -> None:
    """Paper A.2: the network is updated every 20 navigation episodes, the target every 200;
    each update takes steps_per_frame minibatch steps per frame collected since the last."""
    config = DQNConfig(hidden=4, batch_size=4, learning_starts=0, steps_per_frame=0.05)
    agent = DQNGroup(2, 2, config, [0, 1])
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((40, 2)).astype(np.float32)
    for s in (0, 1):
        _fill(agent, s, obs, 0, 1.0, obs, False)
    seeds = np.repeat([0, 1], 20)
    step = Transitions(
        seeds=seeds, obs=obs, actions=np.zeros(40, dtype=np.int64), rewards=np.zeros(40),
        next_obs=obs, terminated=np.zeros(40, bool), truncated=np.zeros(40, bool),
        learn=np.zeros(40, bool), chosen=np.ones(40, bool),
    )
    updates, syncs, targets = [], [], []
    for k in range(1, 31):  # seed 0 ends 10 episodes a step, seed 1 ends 7
        agent.observe(step)  # 20 frames of each seed, nothing stored
        agent.end_episodes(np.array([10, 7]), np.array([0, 0]))
        before = agent.target.flat.clone()
        agent.update()
        updates.append(agent.updates.tolist())
        syncs.append((agent.target.flat != before).any(dim=1).tolist())
        targets.append(agent.episodes.tolist())
    assert [u[0] for u in updates] == [k // 2 for k in range(1, 31)]  # every 20 of its episodes
    assert [u[1] for u in updates] == [(7 * k) // 20 for k in range(1, 31)]
    synced_0 = [k for k, s in enumerate(syncs, start=1) if s[0]]
    synced_1 = [k for k, s in enumerate(syncs, start=1) if s[1]]
    assert synced_0 == [20] and synced_1 == [29]  # 200 episodes: 10 x 20 and 7 x 29 = 203
    # steps per update: 0.05 x the frames since the last update (2 steps of 20 frames = 40 → 2)
    assert agent.optimizer.steps[0].item() == 2 * 15


def test_dialog_dqn_syncs_on_dialogs_not_episodes() -> None:
    config = DQNConfig(hidden=4, target_every_episodes=3, learning_starts=10_000)
    agent = DQNGroup(2, 2, config, [0], sync_on="dialogs")
    before = agent.target.flat.clone()
    agent.q.flat += 1.0
    agent.end_episodes(np.array([500]), np.array([2]))
    agent.update()
    assert torch.equal(agent.target.flat, before)
    agent.end_episodes(np.array([0]), np.array([1]))
    agent.update()
    assert torch.equal(agent.target.flat, agent.q.flat)


def test_state_dict_round_trip_gives_the_same_actions() -> None:
    agent = DQNGroup(3, 4, DQNConfig(), [2, 5])
    copy = DQNGroup(3, 4, DQNConfig(), [9, 9])
    copy.load_state_dict(agent.state_dict())
    obs = np.random.default_rng(0).standard_normal((16, 3)).astype(np.float32)
    seeds = np.repeat([0, 1], 8)
    assert np.array_equal(agent.act(obs, seeds, True, 0.1), copy.act(obs, seeds, True, 0.1))


def test_stacked_networks_are_nn_linear_seed_by_seed() -> None:
    """Each seed's network starts as nn.Linear would after torch.manual_seed(seed), and its
    forward pass is nn.Sequential's, whatever the other seeds of the stack."""
    net = StackedMLP(5, 7, 3, [torch.Generator().manual_seed(s) for s in (11, 4)])
    torch.manual_seed(4)
    ref = nn.Sequential(nn.Linear(5, 7), nn.ReLU(), nn.Linear(7, 3))
    w1, b1, w2, b2 = (p[1] for p in net.params)
    torch.testing.assert_close(w1, ref[0].weight.t(), rtol=0, atol=0)
    torch.testing.assert_close(b1[0], ref[0].bias, rtol=0, atol=0)
    torch.testing.assert_close(w2, ref[2].weight.t(), rtol=0, atol=0)
    x = torch.randn(2, 6, 5)
    torch.testing.assert_close(net.forward(x)[1], ref(x[1]).detach(), rtol=1e-6, atol=1e-6)


def test_stacked_rmsprop_is_torch_rmsprop_for_the_seeds_it_steps() -> None:
    net = StackedMLP(4, 6, 2, [torch.Generator().manual_seed(s) for s in (0, 1, 2)])
    torch.manual_seed(1)
    ref = nn.Sequential(nn.Linear(4, 6), nn.ReLU(), nn.Linear(6, 2))
    opt = torch.optim.RMSprop(ref.parameters(), lr=0.01, alpha=0.95, eps=1e-5)
    mine = StackedRMSprop(net, 0.01, 0.95, 1e-5)
    untouched = net.flat[[0, 2]].clone()
    gen = torch.Generator().manual_seed(3)
    for _ in range(5):
        x = torch.randn(8, 4, generator=gen)
        opt.zero_grad()
        (ref(x) ** 2).mean().backward()
        opt.step()
        idx = torch.tensor([1])
        leaf, params = trainable(net, idx)
        (mlp_forward(params, x[None]) ** 2).mean().backward()
        mine.step(idx, leaf, leaf.grad)  # type: ignore[arg-type]
    w1 = net.params[0][1]
    torch.testing.assert_close(w1, ref[0].weight.t(), rtol=1e-6, atol=1e-7)
    torch.testing.assert_close(net.flat[[0, 2]], untouched, rtol=0, atol=0)
    assert mine.steps.tolist() == [0, 5, 0] and (mine.square_avg[[0, 2]] == 0).all()


def test_acting_gives_the_previous_forward_pass_bit_for_bit() -> None:
    """Published policies must re-evaluate to their recorded success: the acting path
    (preallocated buffers) computes exactly what `mlp_forward` computed before, for the robots'
    seed-major layout and for dialog rows of any seeds."""
    gen = torch.Generator().manual_seed(0)
    for n_seeds, rows, dims in [(1, 10, (194, 100, 6)), (3, 30, (194, 100, 5)), (2, 7, (23, 60, 11))]:
        agent = DQNGroup(dims[0], dims[2], DQNConfig(hidden=dims[1]), list(range(n_seeds)))
        agent.q.flat.copy_(torch.randn(agent.q.flat.shape, generator=gen) * 0.3)
        for _ in range(3):
            obs = torch.randn(rows, dims[0], generator=gen).numpy()
            seeds = np.repeat(np.arange(n_seeds), rows // n_seeds) if rows % n_seeds == 0 else \
                np.random.default_rng(rows).integers(n_seeds, size=rows)  # fmt: skip
            if rows % n_seeds == 0:
                old = mlp_forward(agent.q.params, torch.from_numpy(obs).view(n_seeds, -1, dims[0]))
            else:
                old = mlp_forward(agent.q.views(agent.q.flat[torch.from_numpy(seeds)]), torch.from_numpy(obs)[:, None])
            old = old.reshape(rows, -1).numpy()
            assert np.array_equal(agent.q_values(obs, seeds), old)
            assert np.array_equal(agent.act(obs, seeds, False, 0.0), old.argmax(axis=1))


def test_a_masked_dqn_never_chooses_and_never_bootstraps_from_a_masked_action() -> None:
    """ActionMask (the dialog agent's inform_seen_only): actions 0-1 always allowed, actions
    2-4 only where state columns 1-3 are set."""
    from gvdn.agents.dqn import ActionMask

    mask = ActionMask(first_action=2, first_column=1, size=3)
    config = DQNConfig(hidden=8, lr=1e-2, batch_size=4, gradient_steps=300, learning_starts=0,
                       update_every_episodes=1, eps_start=0.5, eps_end=0.5)  # fmt: skip
    agent = DQNGroup(4, 5, config, [0, 1], action_mask=mask)
    rng = np.random.default_rng(0)
    obs = (rng.random((4000, 4)) < 0.3).astype(np.float32)
    seeds = np.repeat([0, 1], 2000)
    allowed = mask.allowed(obs)
    for explore in (False, True):
        actions = agent.act(obs, seeds, explore, 0.0)
        assert allowed[np.arange(len(obs)), actions].all()
    # exploring, each allowed action of a state with all five allowed is drawn about equally
    full = np.ones((6000, 4), dtype=np.float32)
    drawn = agent.act(full, np.zeros(6000, dtype=np.int64), True, 0.0)
    greedy = agent.act(full[:1], np.zeros(1, dtype=np.int64), False, 0.0)[0]
    counts = np.bincount(drawn, minlength=5)
    others = np.delete(counts, greedy)
    expected = 6000 * 0.5 / 5  # ε = 0.5, one of five
    assert 0.8 * expected < others.min() and others.max() < 1.25 * expected
    # the TD target's max leaves out the next state's masked actions: make action 4 look huge
    with torch.no_grad():
        agent.target.flat.zero_()
        agent.target.params[3][:, 0, 4] = 100.0  # Q⁻(s', 4) = 100 everywhere, 0 for the rest
    state = np.array([[1.0, 0.0, 0.0, 0.0]] * 4, dtype=np.float32)  # nothing seen: 2-4 masked
    _fill(agent, 0, state, 0, 1.0, state, False)
    _fill(agent, 1, state, 0, 1.0, state, False)
    agent.end_episodes(np.array([1, 1]), np.array([0, 0]))
    agent.update()
    assert abs(_q(agent, state[:1])[0, 0] - 1.0) < 0.05  # r + γ·0, not r + γ·100


def test_a_large_network_acts_on_rows_of_mixed_seeds_as_each_seed_would() -> None:
    """Above PER_ROW_PARAMETERS the rows are grouped by seed into padded blocks: the same Q
    values as each seed's own network on its rows, up to float rounding."""
    from gvdn.agents.dqn import PER_ROW_PARAMETERS

    gen = torch.Generator().manual_seed(1)
    agent = DQNGroup(1200, 11, DQNConfig(hidden=60), [0, 1, 2])
    assert agent.q.flat.shape[1] > PER_ROW_PARAMETERS
    agent.q.flat.copy_(torch.randn(agent.q.flat.shape, generator=gen) * 0.1)
    obs = torch.randn(17, 1200, generator=gen).numpy()
    seeds = np.random.default_rng(0).integers(3, size=17)
    alone = mlp_forward(agent.q.views(agent.q.flat[torch.from_numpy(seeds)]), torch.from_numpy(obs)[:, None])
    np.testing.assert_allclose(agent.q_values(obs, seeds), alone.reshape(17, -1).numpy(), rtol=1e-5, atol=1e-5)
