"""Deep Q-Network (Mnih et al., 2015) for the central agent and the dialog agent.

Paper: https://doi.org/10.1038/nature14236. One hidden layer, uniform replay, a target
network, RMSProp, ε-greedy exploration, mean-squared TD loss (paper A.1: "minimize the
mean-squared loss function"). The same class serves the central agent (100 hidden units,
6 actions) and the dialog agent (60 hidden units, one action per feasible dialog act).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray

from gvdn.agents.networks import copy_into, forward, mlp
from gvdn.agents.replay import ReplayBuffer


@dataclass(frozen=True)
class DQNConfig:
    """Hyper-parameters of one DQN (defaults: the paper's central agent)."""

    hidden: int = 100
    """hidden units ("one hidden layer with 100 hidden nodes", A.2)"""
    gamma: float = 0.9
    """discount factor (A.2)"""
    buffer_size: int = 8000
    """replay capacity ("the experience buffer size is 8000", A.2)"""
    lr: float = 5e-4
    """RMSProp learning rate (our choice: the paper gives none for the central DQN; 1e-3 and
    5e-4 learn alike on house-I, 2e-3 is unstable)"""
    rmsprop_alpha: float = 0.95
    """RMSProp smoothing (our choice, as in Mnih et al. 2015)"""
    rmsprop_eps: float = 1e-5
    """RMSProp epsilon (our choice)"""
    batch_size: int = 256
    """minibatch size (our choice for the central agent; the paper states 16 for the dialog DQN)"""
    gradient_steps: int = 0
    """minibatch steps per network update; 0 = ``steps_per_frame`` × the frames collected since
    the previous update (our choice: the paper leaves the number open)"""
    steps_per_frame: float = 0.05
    """with ``gradient_steps = 0``: minibatch steps per collected frame (our choice: one step of
    256 per 20 frames keeps the cost per frame constant while episodes shorten. Measured on
    house-I, nav-dqn after 600 000 frames: 0.92 at 13 200 frames/s; one step of 128 per 4
    frames learns alike (0.88) at 4 100 frames/s)"""
    max_gradient_steps: int = 0
    """cap on minibatch steps per update, 0 = none (our choice for the dialog DQN: 20, so that
    long dialog loops early in training do not multiply its cost)"""
    update_every_episodes: int = 20
    """network update period ("updated every 20 navigation episodes", A.2)"""
    target_every_episodes: int = 200
    """target-network period ("every 200 navigation episodes", A.2)"""
    learning_starts: int = 500
    """transitions in the buffer before the first update (our choice)"""
    eps_start: float = 1.0
    """initial ε (our choice)"""
    eps_end: float = 0.05
    """final ε (our choice)"""
    eps_decay_fraction: float = 0.3
    """fraction of the training budget over which ε decays linearly (our choice)"""
    max_grad_norm: float = 0.0
    """gradient-norm clip, 0 = none (our choice: the paper clips nothing, and clipping costs
    as much as the rest of a minibatch step on these tiny networks)"""

    def epsilon(self, progress: float) -> float:
        """ε after a fraction ``progress`` of the budget (linear decay, then constant)."""
        if self.eps_decay_fraction <= 0:
            return self.eps_end
        t = min(1.0, progress / self.eps_decay_fraction)
        return self.eps_start + t * (self.eps_end - self.eps_start)


class DQNAgent:
    """A Q-network, its target network, its optimizer and its replay buffer."""

    def __init__(self, obs_dim: int, n_actions: int, config: DQNConfig, seed: int) -> None:
        self.config = config
        self.n_actions = n_actions
        torch.manual_seed(seed)
        self.q = mlp(obs_dim, config.hidden, n_actions)
        self.target = mlp(obs_dim, config.hidden, n_actions)
        copy_into(self.target, self.q)
        self.optimizer = torch.optim.RMSprop(
            self.q.parameters(),
            lr=config.lr,
            alpha=config.rmsprop_alpha,
            eps=config.rmsprop_eps,
            foreach=True,
        )
        self.buffer = ReplayBuffer(config.buffer_size, obs_dim)
        self.rng = np.random.default_rng(seed)
        self.updates = 0

    def q_values(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Q(s, ·) for a batch of observations."""
        return forward(self.q, torch.from_numpy(obs)).numpy()

    def act(
        self,
        obs: NDArray[np.float32],
        epsilon: float = 0.0,
        n_valid: int | None = None,
    ) -> NDArray[np.int64]:
        """ε-greedy actions for a batch (greedy when ε = 0); only the first ``n_valid`` count."""
        n_valid = n_valid or self.n_actions
        greedy = self.q_values(obs)[:, :n_valid].argmax(axis=1)
        if epsilon <= 0.0:
            return greedy
        explore = self.rng.random(len(obs)) < epsilon
        random = self.rng.integers(n_valid, size=len(obs))
        return np.where(explore, random, greedy)

    def select(self, obs: NDArray[np.float32], explore: bool, progress: float) -> NDArray[np.int64]:
        """The coordinator's interface: ε-greedy by the schedule when exploring, else greedy."""
        return self.act(obs, self.config.epsilon(progress) if explore else 0.0)

    def update(self, steps: int | None = None, frames: int = 0) -> dict[str, float]:
        """Minibatch TD updates from the buffer: ``y = r + γ (1 − terminated) max_a Q⁻(s', a)``.

        Args:
            steps: minibatch steps; default ``gradient_steps`` or, if that is 0,
                ``steps_per_frame × frames``.
            frames: frames collected since the previous update.
        """
        c = self.config
        if len(self.buffer) < max(c.learning_starts, c.batch_size):
            return {}
        steps = steps or c.gradient_steps or max(1, round(c.steps_per_frame * frames))
        if c.max_gradient_steps > 0:
            steps = min(steps, c.max_gradient_steps)
        losses = []
        for _ in range(steps):
            b = self.buffer.sample(c.batch_size, self.rng)
            with torch.no_grad():
                next_q = self.target(b.next_obs).max(dim=1).values
                td_target = b.reward + c.gamma * next_q * (1.0 - b.terminated)
            q = self.q(b.obs).gather(1, b.action[:, None]).squeeze(1)
            loss = F.mse_loss(q, td_target)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if c.max_grad_norm > 0:
                torch.nn.utils.clip_grad_norm_(self.q.parameters(), c.max_grad_norm)
            self.optimizer.step()
            losses.append(loss.item())
        self.updates += 1
        return {"losses/td_loss": float(np.mean(losses))}

    def sync_target(self) -> None:
        """Copy the online network into the target network."""
        copy_into(self.target, self.q)

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimizer, buffer, RNG and counters."""
        return {
            "q": self.q.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "rng": self.rng.bit_generator.state,
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from `state_dict`."""
        self.q.load_state_dict(state["q"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.load_state_dict(state["buffer"])
        self.rng.bit_generator.state = state["rng"]
        self.updates = int(state["updates"])
