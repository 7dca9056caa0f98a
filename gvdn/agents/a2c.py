"""Advantage Actor-Critic (Mnih et al., 2016) for the central agent.

Paper: https://arxiv.org/abs/1602.01783. Synchronous A2C over a batch of environments:
every ``n_steps`` (5, paper A.2) steps, n-step returns bootstrap from the critic, and one
RMSProp step (lr 5e-5, A.2) minimises policy loss + value loss − entropy bonus. Actor and critic
are separate MLPs with one hidden layer of 64 units (A.2).

Time limits: the 50-step truncation is not part of the state, so returns bootstrap through it
(``R = r + γ V(s_final)``, Pardo et al. 2018); only reaching the target terminates. Steps the
policy is not accountable for (a dialog started by the RBD trigger) have ``mask = 0``: they
pass the return through but add no loss. Executed operator commands (paper Eq. 3) train the
critic, and the actor only with ``imitate_commands`` (off by default: they were not drawn
from π, and the biased gradient hurts, see `A2CConfig.imitate_commands`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray

from gvdn.agents.networks import forward, mlp


@dataclass(frozen=True)
class A2CConfig:
    """Hyper-parameters of the A2C central agent."""

    hidden: int = 64
    """hidden units of actor and critic ("a hidden layer of 64 units", A.2)"""
    n_steps: int = 5
    """forward steps per update ("the number of forward steps in A2C is 5", A.2)"""
    lr: float = 1e-3
    """RMSProp learning rate. DEVIATION from the paper's 0.00005 (A.2): measured on house-I,
    nav-a2c with 5e-5 stays at the random policy's success (0.06 after 600 000 frames; also
    with a 1e-3 critic, 10 or 4 envs), 3e-4 barely moves (0.08), 1e-3 learns (0.53 after
    300 000 frames with 10 envs). Set ``a2c.lr = 5e-5`` for the paper's value."""
    critic_lr: float = 0.0
    """RMSProp learning rate of the critic, 0 = the same as ``lr`` (our choice: one rate)"""
    gamma: float = 0.9
    """discount factor (our choice: the paper's γ for its DQNs)"""
    entropy_coef: float = 0.01
    """entropy bonus weight (our choice)"""
    value_coef: float = 0.5
    """value-loss weight (our choice, as in Mnih et al. 2016)"""
    max_grad_norm: float = 0.5
    """gradient-norm clip (our choice, as in OpenAI baselines' A2C)"""
    rmsprop_alpha: float = 0.99
    """RMSProp smoothing (our choice, as in OpenAI baselines' A2C)"""
    rmsprop_eps: float = 1e-5
    """RMSProp epsilon (our choice)"""
    imitate_commands: bool = False
    """whether the actor's loss includes the operator's commands the robot executed (our
    choice: no; the critic learns from them either way). They were not drawn from π, so an
    on-policy gradient on them is biased: measured on house-I, gvdn-a seed 0 ends at 0.68
    with them and 0.99 without (seed 1: 1.0)"""


@dataclass
class Rollout:
    """``n_steps`` × ``n_envs`` of experience for one A2C update."""

    obs: list[NDArray[np.float32]]
    actions: list[NDArray[np.int64]]
    rewards: list[NDArray[np.float64]]
    terminated: list[NDArray[np.bool_]]
    truncated: list[NDArray[np.bool_]]
    final_obs: list[NDArray[np.float32]]
    """the last observation of episodes that were truncated at this step (rows as obs)"""
    mask: list[NDArray[np.bool_]]
    """steps the policy is accountable for (a triggered dialog is not)"""
    chosen: list[NDArray[np.bool_]]
    """steps whose action the policy chose (not an executed operator command)"""

    @classmethod
    def empty(cls) -> Rollout:
        """A rollout with no steps."""
        return cls([], [], [], [], [], [], [], [])

    def __len__(self) -> int:
        return len(self.actions)


class A2CAgent:
    """Actor, critic and their optimizer."""

    def __init__(self, obs_dim: int, n_actions: int, config: A2CConfig, seed: int) -> None:
        self.config = config
        self.n_actions = n_actions
        torch.manual_seed(seed)
        self.actor = mlp(obs_dim, config.hidden, n_actions)
        self.critic = mlp(obs_dim, config.hidden, 1)
        self.optimizer = torch.optim.RMSprop(
            [
                {"params": self.actor.parameters(), "lr": config.lr},
                {"params": self.critic.parameters(), "lr": config.critic_lr or config.lr},
            ],
            lr=config.lr,
            alpha=config.rmsprop_alpha,
            eps=config.rmsprop_eps,
            foreach=True,
        )
        self.rng = np.random.default_rng(seed)
        self.updates = 0

    def probabilities(
        self, obs: NDArray[np.float32], n_valid: int | None = None
    ) -> NDArray[np.float64]:
        """π(· | s) over the first ``n_valid`` actions."""
        logits = forward(self.actor, torch.from_numpy(obs))[:, : n_valid or self.n_actions]
        return torch.softmax(logits.double(), dim=1).numpy()

    def act(
        self, obs: NDArray[np.float32], explore: bool = True, n_valid: int | None = None
    ) -> NDArray[np.int64]:
        """Sample from π (``explore``) or take its most likely action."""
        p = self.probabilities(obs, n_valid)
        if not explore:
            return p.argmax(axis=1)
        u = self.rng.random((len(obs), 1))
        return np.minimum((p.cumsum(axis=1) < u).sum(axis=1), p.shape[1] - 1)

    def select(self, obs: NDArray[np.float32], explore: bool, progress: float) -> NDArray[np.int64]:
        """The coordinator's interface: sample when exploring, else the most likely action."""
        return self.act(obs, explore)

    def values(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """V(s) for a batch."""
        return forward(self.critic, torch.from_numpy(obs)).squeeze(1).double().numpy()

    def returns(self, rollout: Rollout, last_obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """n-step returns, (n_steps, n_envs): bootstrap at the end and through truncation."""
        gamma = self.config.gamma
        ret = self.values(last_obs)
        out = np.zeros((len(rollout), len(last_obs)))
        for t in reversed(range(len(rollout))):
            trunc = rollout.truncated[t]
            boot = ret.copy()
            if trunc.any():
                boot[trunc] = self.values(rollout.final_obs[t][trunc])
            ret = rollout.rewards[t] + gamma * boot * (1.0 - rollout.terminated[t])
            out[t] = ret
        return out

    def update(self, rollout: Rollout, last_obs: NDArray[np.float32]) -> dict[str, float]:
        """One A2C step on a rollout."""
        c = self.config
        returns = torch.from_numpy(self.returns(rollout, last_obs).reshape(-1)).float()
        obs = torch.from_numpy(np.concatenate(rollout.obs))
        actions = torch.from_numpy(np.concatenate(rollout.actions))
        mask = torch.from_numpy(np.concatenate(rollout.mask).astype(np.float32))
        actor_mask = mask
        if not c.imitate_commands:
            actor_mask = mask * torch.from_numpy(np.concatenate(rollout.chosen).astype(np.float32))
        n = mask.sum().clamp(min=1.0)
        n_actor = actor_mask.sum().clamp(min=1.0)
        logits = self.actor(obs)
        values = self.critic(obs).squeeze(1)
        log_probs = F.log_softmax(logits, dim=1)
        safe_actions = actions.clamp(max=self.n_actions - 1)
        chosen = log_probs.gather(1, safe_actions[:, None]).squeeze(1)
        advantages = (returns - values).detach()
        policy_loss = -(advantages * chosen * actor_mask).sum() / n_actor
        value_loss = (((returns - values) ** 2) * mask).sum() / n
        entropy = (-(log_probs.exp() * log_probs).sum(dim=1) * actor_mask).sum() / n_actor
        loss = policy_loss + c.value_coef * value_loss - c.entropy_coef * entropy
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(
            [*self.actor.parameters(), *self.critic.parameters()], c.max_grad_norm
        )
        self.optimizer.step()
        self.updates += 1
        return {
            "losses/policy_loss": policy_loss.item(),
            "losses/value_loss": value_loss.item(),
            "losses/entropy": entropy.item(),
        }

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimizer, RNG and counters."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "rng": self.rng.bit_generator.state,
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from `state_dict`."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.rng.bit_generator.state = state["rng"]
        self.updates = int(state["updates"])
