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

All seeds of a group collect their rollouts in lockstep, so every seed updates at the same
step: one batched forward and backward over the stacked actor and critic networks, with the
gradient norm clipped per seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from gvdn.agents.base import Arithmetic, Logs, Transitions, nan_logs
from gvdn.agents.fused import a2c_gradients, rmsprop
from gvdn.agents.hyperparameters import A2CConfig
from gvdn.agents.stacked import (
    StackedMLP,
    StackedRMSprop,
    clip_grad_norm,
    mlp_forward,
    seed_generators,
    trainable,
)

LOG_KEYS = ("policy_loss", "value_loss", "entropy")
"""what an update logs, per seed"""


def a2c_loss(
    actor: StackedMLP, critic: StackedMLP, obs: torch.Tensor, actions: torch.Tensor, returns: torch.Tensor,
    mask: torch.Tensor, actor_mask: torch.Tensor, value_coef: float, entropy_coef: float,
) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:  # fmt: skip
    """Every seed's A2C loss, and its actor's and critic's flat gradients by autograd.

    Rows ``(S, N)``: ``mask`` marks the steps the policy is accountable for (critic),
    ``actor_mask`` those whose action π drew (actor); ``n = max(1, Σ mask)``."""
    actor_leaf, actor_params = trainable(actor, None)
    critic_leaf, critic_params = trainable(critic, None)
    log_probs = torch.log_softmax(mlp_forward(actor_params, obs), dim=2)
    values = mlp_forward(critic_params, obs).squeeze(2)
    n = mask.sum(dim=1).clamp(min=1.0)
    n_actor = actor_mask.sum(dim=1).clamp(min=1.0)
    advantages = (returns - values).detach()
    chosen = log_probs.gather(2, actions[:, :, None]).squeeze(2)
    policy_loss = -(advantages * chosen * actor_mask).sum(dim=1) / n_actor
    value_loss = ((returns - values) ** 2 * mask).sum(dim=1) / n
    entropy = (-(log_probs.exp() * log_probs).sum(dim=2) * actor_mask).sum(dim=1) / n_actor
    (policy_loss + value_coef * value_loss - entropy_coef * entropy).sum().backward()
    assert actor_leaf.grad is not None and critic_leaf.grad is not None
    terms = {"policy_loss": policy_loss.detach(), "value_loss": value_loss.detach(), "entropy": entropy.detach()}
    return actor_leaf.grad, critic_leaf.grad, terms


class A2CGroup:
    """Actors, critics and their optimizer for a group of seeds; rollouts of ``n_steps``."""

    def __init__(self, obs_dim: int, n_actions: int, config: A2CConfig, seeds: list[int]) -> None:
        self.config = config
        self.n_actions = n_actions
        self.n_seeds = len(seeds)
        generators = seed_generators(seeds)  # the actor draws first, then the critic
        self.actor = StackedMLP(obs_dim, config.hidden, n_actions, generators)
        self.critic = StackedMLP(obs_dim, config.hidden, 1, generators)
        a, e = config.rmsprop_alpha, config.rmsprop_eps
        self.actor_optimizer = StackedRMSprop(self.actor, config.lr, a, e)
        self.critic_optimizer = StackedRMSprop(self.critic, config.critic_lr or config.lr, a, e)
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.rollout: list[Transitions] = []
        self.updates = np.zeros(self.n_seeds, dtype=np.int64)
        self.rows_per_update = 0
        """rows of a seed's rollout at the last update (n_steps × its robots)"""

    def probabilities(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """π(· | s) of every row (rows seed-major, the same number per seed)."""
        logits = torch.from_numpy(self.actor.forward_rows(obs))
        return torch.softmax(logits.double(), dim=1).numpy()

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: Any = None,
    ) -> NDArray[np.int64]:
        """Sample from π (``explore``) or take its most likely action."""
        p = self.probabilities(obs)
        if not explore:
            return p.argmax(axis=1)
        n = len(obs) // self.n_seeds
        u = self.rngs[0].random((n, 1)) if self.n_seeds == 1 else np.concatenate([rng.random((n, 1)) for rng in self.rngs])
        return np.minimum((p.cumsum(axis=1) < u).sum(axis=1), p.shape[1] - 1)

    def values(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """V(s) of every row (seed-major, equal counts)."""
        return self.critic.forward_rows(obs).reshape(-1).astype(np.float64)

    def observe(self, step: Transitions) -> None:
        """Add one step of every robot to the rollout."""
        self.rollout.append(step)

    def end_episodes(self, navigation: NDArray[np.int64], dialogs: NDArray[np.int64]) -> None:
        """A2C's schedule counts steps, not episodes."""

    def returns(self) -> NDArray[np.float64]:
        """n-step returns ``(n_steps, rows)``, bootstrapping at the end and through truncation.

        The rollout ends on the observation after its last step; where an episode ended there,
        it was terminated (no bootstrap) or truncated (bootstrap from its final observation,
        which is that same observation), so no post-reset observation is needed.
        """
        gamma = self.config.gamma
        ret = self.values(self.rollout[-1].next_obs)
        out = np.zeros((len(self.rollout), len(ret)))
        for t in reversed(range(len(self.rollout))):
            step = self.rollout[t]
            boot = ret.copy()
            if step.truncated.any():
                boot[step.truncated] = self.values(step.next_obs)[step.truncated]
            ret = step.rewards + gamma * boot * (1.0 - step.terminated)
            out[t] = ret
        return out

    def update(self) -> Logs:
        """One A2C step for every seed once the rollout holds ``n_steps`` steps."""
        if len(self.rollout) < self.config.n_steps:
            return {}
        logs = nan_logs(self.n_seeds, *LOG_KEYS)
        values = self._learn()
        self.rollout = []
        self.updates += 1
        for key, v in values.items():
            logs[key] = v
        return logs

    def _learn(self) -> dict[str, NDArray[np.float64]]:
        c, s = self.config, self.n_seeds
        steps = self.rollout

        def stacked(name: str, dtype: Any = None) -> torch.Tensor:
            """(S, T·N) of one field: seed-major within each step, then steps."""
            x = np.stack([getattr(st, name) for st in steps])  # (T, S·N, ...)
            x = x.reshape(len(steps), s, -1, *x.shape[2:]).swapaxes(0, 1)
            return torch.from_numpy(np.ascontiguousarray(x.reshape(s, -1, *x.shape[3:]), dtype=dtype))

        returns = torch.from_numpy(
            self.returns().reshape(len(steps), s, -1).swapaxes(0, 1).reshape(s, -1).copy()
        ).float()
        obs = stacked("obs")
        self.rows_per_update = int(obs.shape[1])
        actions = stacked("actions").clamp(max=self.n_actions - 1)
        mask = stacked("learn", np.float32) * (stacked("actions") < self.n_actions).float()
        actor_mask = mask if c.imitate_commands else mask * stacked("chosen", np.float32)
        gradients = a2c_gradients if c.gradients == "fused" else a2c_loss
        actor_grad, critic_grad, terms = gradients(self.actor, self.critic, obs, actions, returns, mask,
                                                   actor_mask, c.value_coef, c.entropy_coef)  # fmt: skip
        clip_grad_norm([actor_grad, critic_grad], c.max_grad_norm)
        for net, opt, grad in ((self.actor, self.actor_optimizer, actor_grad),
                               (self.critic, self.critic_optimizer, critic_grad)):  # fmt: skip
            g = grad.numpy()
            rmsprop(opt, net.flat.numpy(), opt.square_avg.numpy(), g, np.empty_like(g), np.empty_like(g))
            opt.steps += 1
        return {k: v.double().numpy() for k, v in terms.items()}

    def update_arithmetic(self) -> Arithmetic:
        """The updates so far: over a rollout's N = n_steps·n rows (n robots per seed), the
        actor's and the critic's forward passes and weight gradients, 4·N·(D·H + H·A) +
        4·N·(D·H + H), and the critic's bootstrap forward on the last observations,
        2·n·(D·H + H)."""
        d, h, a = self.actor.shape
        hc = self.critic.shape[1]
        n = self.rows_per_update
        n_envs = n // self.config.n_steps
        per_step = 4 * n * (d * h + h * a) + 4 * n * (d * hc + hc) + 2 * n_envs * (d * hc + hc)
        steps = int(self.updates.sum())
        formula = (f"4·N·(D·H + H·A) + 4·N·(D·H + H) + 2·n·(D·H + H) = 4·{n}·({d}·{h} + {h}·{a}) + "
                   f"4·{n}·({d}·{hc} + {hc}) + 2·{n_envs}·({d}·{hc} + {hc}) = {per_step / 1e6:.3g} MFLOP per update")  # fmt: skip
        return Arithmetic(float(per_step) * steps, steps, (n, d, h), formula)

    # -- checkpoints ---------------------------------------------------------------------------

    def state_dict(self) -> list[dict[str, Any]]:
        """One dict per seed: networks, optimizer, RNG, counters and its part of the rollout."""
        out = []
        for i in range(self.n_seeds):
            rows = [self._seed_rows(st, i) for st in self.rollout]
            out.append({
                "actor": self.actor.seed_state(i),
                "critic": self.critic.seed_state(i),
                "actor_optimizer": self.actor_optimizer.seed_state(i),
                "critic_optimizer": self.critic_optimizer.seed_state(i),
                "rng": self.rngs[i].bit_generator.state,
                "updates": int(self.updates[i]),
                "rollout": [{k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in r.items()} for r in rows],
            })  # fmt: skip
        return out

    def _seed_rows(self, step: Transitions, i: int) -> dict[str, np.ndarray]:
        rows = step.seeds == i
        return {k: getattr(step, k)[rows] for k in step.__dataclass_fields__}

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        """Restore every seed; the seeds' rollouts are merged back seed-major."""
        for i, state in enumerate(states):
            self.actor.load_seed_state(i, state["actor"])
            self.critic.load_seed_state(i, state["critic"])
            self.actor_optimizer.load_seed_state(i, state["actor_optimizer"])
            self.critic_optimizer.load_seed_state(i, state["critic_optimizer"])
            self.rngs[i].bit_generator.state = state["rng"]
            self.updates[i] = int(state["updates"])
        lengths = {len(s["rollout"]) for s in states}
        if len(lengths) != 1:
            raise ValueError("the seeds of a group must be at the same step of their rollouts")
        self.rollout = []
        for t in range(lengths.pop()):
            parts = [states[i]["rollout"][t] for i in range(self.n_seeds)]
            merged = {k: np.concatenate([p[k].numpy() for p in parts]) for k in parts[0]}
            merged["seeds"] = np.repeat(np.arange(self.n_seeds), [len(p["seeds"]) for p in parts])
            self.rollout.append(Transitions(**merged))
