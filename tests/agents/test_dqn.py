"""DQN's update is the TD rule of the paper, with a target network."""

from __future__ import annotations

import numpy as np
import torch

from gvdn.agents.dqn import DQNAgent, DQNConfig


def test_td_update_moves_q_towards_the_target() -> None:
    config = DQNConfig(hidden=8, lr=1e-2, batch_size=4, gradient_steps=300, learning_starts=0)
    agent = DQNAgent(2, 2, config, seed=0)
    obs = np.array([[1.0, 0.0]] * 4, dtype=np.float32)
    nxt = np.array([[0.0, 1.0]] * 4, dtype=np.float32)
    agent.buffer.add(
        obs, np.zeros(4, dtype=np.int64), np.full(4, 1.0), nxt, np.zeros(4, dtype=bool)
    )
    with torch.no_grad():
        expected = 1.0 + 0.9 * agent.target(torch.from_numpy(nxt[:1])).max().item()
    agent.update()
    assert abs(agent.q_values(obs[:1])[0, 0] - expected) < 0.05


def test_terminal_transitions_do_not_bootstrap() -> None:
    config = DQNConfig(hidden=8, lr=1e-2, batch_size=4, gradient_steps=300, learning_starts=0)
    agent = DQNAgent(2, 2, config, seed=1)
    obs = np.array([[1.0, 0.0]] * 4, dtype=np.float32)
    agent.buffer.add(obs, np.ones(4, dtype=np.int64), np.full(4, 10.0), obs, np.ones(4, dtype=bool))
    agent.update()
    assert abs(agent.q_values(obs[:1])[0, 1] - 10.0) < 0.2


def test_epsilon_schedule_decays_linearly_then_stays() -> None:
    config = DQNConfig(eps_start=1.0, eps_end=0.1, eps_decay_fraction=0.5)
    assert config.epsilon(0.0) == 1.0
    assert abs(config.epsilon(0.25) - 0.55) < 1e-9
    assert abs(config.epsilon(0.5) - 0.1) < 1e-12 and config.epsilon(0.9) == config.epsilon(0.5)


def test_state_dict_round_trip_gives_the_same_actions() -> None:
    agent = DQNAgent(3, 4, DQNConfig(), seed=2)
    copy = DQNAgent(3, 4, DQNConfig(), seed=99)
    copy.load_state_dict(agent.state_dict())
    obs = np.random.default_rng(0).standard_normal((16, 3)).astype(np.float32)
    assert np.array_equal(agent.act(obs, 0.5), copy.act(obs, 0.5))
