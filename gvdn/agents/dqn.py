"""Deep Q-Network (Mnih et al., 2015) for the central agent and the dialog agent.

Paper: https://doi.org/10.1038/nature14236. One hidden layer, uniform replay, a target
network, RMSProp, ε-greedy exploration, mean-squared TD loss (paper A.1: "minimize the
mean-squared loss function"). The same class serves the central agent (100 hidden units,
6 actions) and the dialog agent (60 hidden units, one action per feasible dialog act), for a
group of seeds at once (`gvdn.agents.stacked`).

The schedule is the paper's Algorithm 1: every ``update_every_episodes`` navigation episodes
(of a seed) the network takes minibatch steps, ``steps_per_frame`` of them per transition
collected since its previous update; the target network is synchronised every
``target_every_episodes`` navigation episodes (the central agent) or dialogs (the dialog
agent: "the target value function is updated after every 200 dialog episodes", A.2).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray

from gvdn.agents.base import Arithmetic, Logs, Transitions, nan_logs, seed_rows
from gvdn.agents.fused import FusedTD
from gvdn.agents.hyperparameters import DQNConfig
from gvdn.agents.replay_buffer import GroupReplay
from gvdn.agents.stacked import StackedMLP, StackedRMSprop, seed_generators

LOG_KEYS = ("td_loss", "mean_q")
"""what an update logs, per seed: mean TD loss and mean Q of the minibatches' actions"""


@dataclass(frozen=True)
class ActionMask:
    """Actions a state allows: action ``first_action + i`` only where the state's entry
    ``first_column + i`` is set, every action before ``first_action`` always (the dialog agent's
    ``inform`` of the objects it sees: `gvdn.agents.dialog_dqn.DialogDQNConfig.inform_seen_only`).
    Masked actions are left out of the greedy choice, the ε-greedy draw and the TD target's max."""

    first_action: int
    first_column: int
    size: int

    def allowed(self, obs: Any) -> Any:
        """``(..., first_action + size)`` booleans for states ``(..., dim)`` (numpy or torch)."""
        seen = obs[..., self.first_column : self.first_column + self.size] > 0
        if isinstance(obs, torch.Tensor):
            always = torch.ones((*obs.shape[:-1], self.first_action), dtype=torch.bool)
            return torch.cat([always, seen], dim=-1)
        always = np.ones((*obs.shape[:-1], self.first_action), dtype=bool)
        return np.concatenate([always, seen], axis=-1)


@dataclass(frozen=True)
class NewInformsMask:
    """Acts that add to a dialog, read from the dialog state (`gvdn.dialog.state.StateLayout`;
    `gvdn.agents.dialog_dqn.DialogDQNConfig.new_informs_only`): ``greeting`` at the first turn,
    ``inform(c)`` where the state sees ``c`` and has not informed it yet, and ``closing``
    always. The other slotless acts (``request_next_act``, ``thanks``, ``ok``, ``not_clear``,
    ``you_just_said``) tell the operator nothing of where the robot is, and the state does not
    hold which of them were said, so a greedy dialog could say them again and again. Masked
    acts are left out as `ActionMask`'s are."""

    first_action: int
    """the number of slotless acts (informs follow)"""
    size: int
    """the categories"""
    informed: int
    """the state's column of the informed-so-far multi-hot"""
    objs: int
    """the state's column of the Objs multi-hot"""
    first_turn: int
    """the state's column of the turn one-hot's first entry (set at the dialog's first turn)"""
    greeting: int
    """the action index of ``greeting``"""
    closing: int
    """the action index of ``closing``"""
    largest: int = 0
    """ours (`gvdn.agents.dialog_dqn.DialogDQNConfig.largest_informs`): when > 0, an inform
    only of one of the ``largest`` largest such objects (Objs graded by size rank,
    `gvdn.dialog.batch.DialogBatch.objs_by_size`)"""

    def allowed(self, obs: Any) -> Any:
        """``(..., first_action + size)`` booleans for states ``(..., dim)`` (numpy or torch)."""
        objs = obs[..., self.objs : self.objs + self.size]
        new = (objs > 0) & ~(obs[..., self.informed : self.informed + self.size] > 0)
        torch_rows = isinstance(obs, torch.Tensor)
        if self.largest > 0:
            rank = objs * new
            k = min(self.largest, self.size)
            if torch_rows:
                kth = torch.topk(rank, k, dim=-1).values[..., -1:]
            else:
                kth = -np.partition(-rank, k - 1, axis=-1)[..., k - 1 : k]
            new = new & (rank >= kth)
        zeros, cat = (torch.zeros, torch.cat) if torch_rows else (np.zeros, np.concatenate)
        slotless = zeros((*obs.shape[:-1], self.first_action), dtype=torch.bool if torch_rows else bool)
        slotless[..., self.greeting] = obs[..., self.first_turn] > 0
        slotless[..., self.closing] = True
        return cat([slotless, new], -1)


@dataclass(frozen=True)
class TiedInforms:
    """Ours (`gvdn.agents.dialog_dqn.DialogDQNConfig.tied_informs`): one Q output for every
    ``inform``, so that the value of informing is learned once and not once per category (a
    category seen in few training houses keeps an untrained value, and loses to ``closing``
    on the houses it never saw). With `NewInformsMask` of ``largest = 1`` one inform is
    allowed in a state, so the shared output is "inform the largest seen object not yet
    informed". The network has ``first_action + 1`` outputs; `expand` spreads the last over
    the ``size`` informs for acting, `compact` stores an inform as the shared index, and
    `allowed` (the TD target's mask) is `NewInformsMask`'s with its informs or-ed into one."""

    mask: NewInformsMask

    @property
    def outputs(self) -> int:
        """The network's output units."""
        return self.mask.first_action + 1

    def expand(self, q: NDArray[np.float32]) -> NDArray[np.float32]:
        """``(n, outputs)`` values as ``(n, first_action + size)``: each inform the shared one."""
        first = self.mask.first_action
        return np.concatenate([q[:, :first], np.repeat(q[:, first:], self.mask.size, axis=1)], axis=1)

    def compact(self, actions: NDArray[np.int64]) -> NDArray[np.int64]:
        """Feasible-act indices as network outputs (every inform the shared one)."""
        return np.minimum(actions, self.mask.first_action)

    def allowed(self, obs: Any) -> Any:
        """``(..., outputs)`` booleans: the mask's slotless acts, and whether any inform is."""
        full = self.mask.allowed(obs)
        first = self.mask.first_action
        if isinstance(full, torch.Tensor):
            return torch.cat([full[..., :first], full[..., first:].any(dim=-1, keepdim=True)], -1)
        return np.concatenate([full[..., :first], full[..., first:].any(axis=-1, keepdims=True)], -1)


def reads_size_rank(agent: Any) -> bool:
    """Whether a dialog agent's states must hold Objs graded by size rank (its mask keeps the
    largest informs: `NewInformsMask.largest`); the dialog batches it plays set
    ``objs_by_size`` from this."""
    mask = getattr(agent, "action_mask", None)
    return isinstance(mask, NewInformsMask) and mask.largest > 0


PER_ROW_PARAMETERS = 50_000
"""networks up to this many parameters per seed act on rows of mixed seeds with a copy of the
network per row (the computation the published runs were trained with, kept bit for bit);
larger ones (dialog networks over many houses' vocabulary) per seed on padded blocks, which
is 10x faster there and equal up to float rounding"""


def td_loss(
    q: Callable[[torch.Tensor], torch.Tensor],
    q_target: Callable[[torch.Tensor], torch.Tensor],
    obs: torch.Tensor,
    actions: torch.Tensor,
    rewards: torch.Tensor,
    next_obs: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float,
    next_allowed: torch.Tensor | None = None,
) -> torch.Tensor:
    """One minibatch's DQN loss, read top to bottom (CleanRL's ``dqn.py``): the TD target
    ``y = r + γ (1 − terminated) max_a' Q⁻(s', a')``, the max over the actions the next state
    allows (``next_allowed``, `ActionMask`; None: all), held constant; ``Q(s, a)`` of the
    actions taken; their mean squared difference. `gvdn.agents.fused.FusedTD` computes this
    loss's gradient and torch's RMSprop step for every seed at once, written out for speed;
    tests/agents/test_fused.py checks it against this function with autograd."""
    with torch.no_grad():
        next_q = q_target(next_obs)
        if next_allowed is not None:
            next_q = next_q.masked_fill(~next_allowed, -torch.inf)
        y = rewards + gamma * next_q.max(dim=1).values * (1.0 - terminated)
    q_taken = q(obs).gather(1, actions[:, None]).squeeze(1)
    return ((q_taken - y) ** 2).mean()


class DQNGroup:
    """The Q-networks, target networks, optimizers and replay buffers of a group of seeds."""

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        config: DQNConfig,
        seeds: list[int],
        *,
        sync_on: Literal["navigation", "dialogs"] = "navigation",
        log_prefix: str = "",
        action_mask: ActionMask | None = None,
        tied: TiedInforms | None = None,
    ) -> None:
        self.config = config
        self.action_mask = action_mask
        """actions the states allow (None: every action in every state)"""
        self.tied = tied
        """one network output for every inform (`TiedInforms`; None: one per action)"""
        self.n_actions = n_actions
        self.n_seeds = len(seeds)
        self.sync_on = sync_on
        self.log_prefix = log_prefix
        outputs = n_actions if tied is None else tied.outputs
        self.q = StackedMLP(obs_dim, config.hidden, outputs, seed_generators(seeds))
        self.target = StackedMLP(obs_dim, config.hidden, outputs, seed_generators(seeds))
        self.target.copy_from(self.q)
        self.optimizer = StackedRMSprop(self.q, config.lr, config.rmsprop_alpha, config.rmsprop_eps)
        self.buffer = GroupReplay(self.n_seeds, config.buffer_size, obs_dim)
        self.td = FusedTD(self.q, self.target, self.optimizer, self.buffer, config.batch_size,
                          config.gamma, config.max_grad_norm, tied or action_mask)  # fmt: skip
        self.rngs = [np.random.default_rng(s) for s in seeds]
        s = self.n_seeds
        self.collected = np.zeros(s, dtype=np.int64)
        """transitions observed since the seed's previous update (its ``frames``)"""
        self.episodes = np.zeros(s, dtype=np.int64)
        self.dialogs = np.zeros(s, dtype=np.int64)
        self.updated_at = np.zeros(s, dtype=np.int64)
        """navigation episodes at the seed's previous update round"""
        self.synced_at = np.zeros(s, dtype=np.int64)
        """episodes (or dialogs) at the seed's previous target sync"""
        self.updates = np.zeros(s, dtype=np.int64)
        self._counted = True
        """whether episodes or dialogs were counted since `update` last looked"""

    # -- acting --------------------------------------------------------------------------------

    def q_values(self, obs: NDArray[np.float32], seeds: NDArray[np.int64]) -> NDArray[np.float32]:
        """Q(s, ·) of each row under its seed's network: one batched pass for rows laid out
        seed-major (the robots), else each row with its own seed's gathered weights (dialogs)."""
        return self._q_values(obs, seeds).copy()

    def _q_values(self, obs: NDArray[np.float32], seeds: NDArray[np.int64]) -> NDArray[np.float32]:
        """`q_values`, possibly a view of a buffer that the next call overwrites."""
        if self.tied is not None:
            return self.tied.expand(self._network_q(obs, seeds))
        return self._network_q(obs, seeds)

    def _network_q(self, obs: NDArray[np.float32], seeds: NDArray[np.int64]) -> NDArray[np.float32]:
        """The networks' outputs for each row under its seed's network."""
        dense = self.n_seeds == 1 or seed_rows(seeds, self.n_seeds)[2]
        if dense:
            return self.q.forward_rows(obs)
        if self.q.flat.shape[1] <= PER_ROW_PARAMETERS:  # bit for bit what published runs computed
            x = torch.from_numpy(obs)[:, None, :]
            return self.q.forward(x, torch.from_numpy(seeds)).reshape(len(obs), -1).numpy()
        # rows of any seeds in any order (dialog turns) of a large network: each seed's rows
        # padded into one block and every seed's network applied to its block, not a copy of
        # a network per row (61 houses' vocabulary makes a dialog network of 2.4 x 10^5 parameters)
        order = np.argsort(seeds, kind="stable")
        by_seed = seeds[order]
        place = np.arange(len(seeds)) - np.searchsorted(by_seed, by_seed)
        x = np.zeros((self.n_seeds, int(place.max()) + 1, obs.shape[1]), dtype=np.float32)
        x[by_seed, place] = obs[order]
        q = self.q.forward(torch.from_numpy(x)).numpy()
        out = np.empty((len(seeds), q.shape[2]), dtype=np.float32)
        out[order] = q[by_seed, place]
        return out

    def act(
        self,
        obs: NDArray[np.float32],
        seeds: NDArray[np.int64],
        explore: bool,
        progress: float,
        context: Any = None,
    ) -> NDArray[np.int64]:
        """ε-greedy actions by the schedule when exploring, else greedy. The exploration draws
        come first (they do not depend on Q), and Q is not computed when every row explores."""
        if self.action_mask is not None:
            q = self._q_values(obs, seeds)
            return self._act_masked(q, self.action_mask.allowed(obs), seeds, explore, progress)
        eps = self.config.epsilon(progress) if explore else 0.0
        if eps <= 0.0:
            return self._q_values(obs, seeds).argmax(axis=1)
        explore_rows, random = self._exploration(seeds, eps)
        if explore_rows.all():
            return random
        return np.where(explore_rows, random, self._q_values(obs, seeds).argmax(axis=1))

    def _exploration(self, seeds: NDArray[np.int64], eps: float) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
        """Which rows explore and their random actions: each seed draws its rows' uniforms, then
        their actions, from its own generator."""
        if self.n_seeds == 1:
            rng = self.rngs[0]
            return rng.random(len(seeds)) < eps, rng.integers(self.n_actions, size=len(seeds))
        counts = np.bincount(seeds, minlength=self.n_seeds)
        order = np.argsort(seeds, kind="stable")
        draws, randoms = [], []
        for s in np.flatnonzero(counts).tolist():
            rng = self.rngs[s]
            draws.append(rng.random(counts[s]))
            randoms.append(rng.integers(self.n_actions, size=counts[s]))
        explore_rows = np.empty(len(seeds), dtype=bool)
        explore_rows[order] = np.concatenate(draws) < eps
        random = np.empty(len(seeds), dtype=np.int64)
        random[order] = np.concatenate(randoms)
        return explore_rows, random

    def _act_masked(self, q: NDArray[np.float32], allowed: NDArray[np.bool_], seeds: NDArray[np.int64],
                    explore: bool, progress: float) -> NDArray[np.int64]:  # fmt: skip
        """ε-greedy among the allowed actions: a row explores with one uniform draw for whether
        and one for which allowed action, from its seed's generator (in row order per seed)."""
        greedy = np.where(allowed, q, -np.inf).argmax(axis=1)
        eps = self.config.epsilon(progress) if explore else 0.0
        if eps <= 0.0:
            return greedy
        draws = np.empty((len(q), 2))
        for s in np.unique(seeds).tolist():
            rows = seeds == s
            draws[rows] = self.rngs[s].random((int(rows.sum()), 2))
        k = (draws[:, 1] * allowed.sum(axis=1)).astype(np.int64)
        random = (allowed.cumsum(axis=1) > k[:, None]).argmax(axis=1)
        return np.where(draws[:, 0] < eps, random, greedy)

    # -- experience and schedule ---------------------------------------------------------------

    def observe(self, step: Transitions) -> None:
        """Store the learnable rows in each seed's buffer; count every row as collected."""
        self._add(step, count=True)

    def store(self, step: Transitions) -> None:
        """Store the learnable rows in each seed's buffer without counting them as collected
        (a warm start's dialogs: they do not pace the updates)."""
        self._add(step, count=False)

    def _add(self, step: Transitions, count: bool) -> None:
        keep = step.learn & (step.actions < self.n_actions)
        if self.n_seeds == 1:
            if count:
                self.collected[0] += len(keep)
            self._store(0, step, slice(None) if keep.all() else keep)
            return
        counts, n, dense = seed_rows(step.seeds, self.n_seeds)
        if count:
            self.collected += counts
        for s in np.flatnonzero(counts).tolist():
            if dense:  # the robots: seed s's rows are one slice
                rows = slice(s * n, (s + 1) * n)
                self._store(s, step, rows if keep[rows].all() else np.flatnonzero(keep[rows]) + s * n)
            else:
                self._store(s, step, np.flatnonzero(keep & (step.seeds == s)))

    def _store(self, s: int, step: Transitions, rows: slice | NDArray[np.bool_] | NDArray[np.int64]) -> None:
        """Append ``step``'s rows ``rows`` to seed ``s``'s buffer (`GroupReplay.add` ignores none)."""
        actions = step.actions[rows] if self.tied is None else self.tied.compact(step.actions[rows])
        self.buffer.add(s, step.obs[rows], actions, step.rewards[rows], step.next_obs[rows], step.terminated[rows])

    def end_episodes(self, navigation: NDArray[np.int64], dialogs: NDArray[np.int64]) -> None:
        """Count ended navigation episodes and dialogs per seed."""
        if navigation.any() or dialogs.any():
            self.episodes += navigation
            self.dialogs += dialogs
            self._counted = True

    def update(self) -> Logs:
        """Minibatch steps for the seeds whose update is due, then due target syncs."""
        if not self._counted:  # nothing ended since the last check: nothing can be due
            return {}
        self._counted = False
        c = self.config
        period = c.update_every_episodes
        rounds = self.episodes // period - self.updated_at // period
        logs: Logs = {}
        if rounds.any():
            logs = self._learn(rounds)
            due = rounds > 0
            self.collected[due] = 0
            self.updated_at[due] = self.episodes[due]
        clock = self.episodes if self.sync_on == "navigation" else self.dialogs
        sync = clock // c.target_every_episodes > self.synced_at // c.target_every_episodes
        if sync.any():
            self.target.copy_from(self.q, torch.from_numpy(np.flatnonzero(sync)))
            self.synced_at[sync] = clock[sync]
        return logs

    def _learn(self, rounds: NDArray[np.int64]) -> Logs:
        """``rounds`` update rounds per seed (usually 0 or 1), each of its minibatch steps."""
        c = self.config
        ready = self.buffer.size >= max(c.learning_starts, c.batch_size)
        steps = np.zeros(self.n_seeds, dtype=np.int64)
        for r in range(int(rounds.max(initial=0))):
            frames = self.collected if r == 0 else np.zeros_like(self.collected)
            per_round = np.full(self.n_seeds, c.gradient_steps) if c.gradient_steps else np.maximum(
                1, np.round(c.steps_per_frame * frames).astype(np.int64))  # fmt: skip
            if c.max_gradient_steps > 0:
                per_round = np.minimum(per_round, c.max_gradient_steps)
            steps += np.where((rounds > r) & ready, per_round, 0)
        self.updates += (rounds > 0) & ready
        return self.train_steps(steps)

    def train_steps(self, steps: NDArray[np.int64]) -> Logs:
        """``steps[s]`` minibatch steps for each seed ``s`` (all seeds' k-th steps batched);
        the logs are each seed's means (NaN for a seed without a step)."""
        steps = np.asarray(steps, dtype=np.int64)
        logs = nan_logs(self.n_seeds, *(self.log_prefix + k for k in LOG_KEYS))
        if not steps.any():
            return logs
        self.optimizer.steps += torch.from_numpy(steps)
        sums = self.td.learn(steps, self.rngs)
        did = steps > 0
        for i, key in enumerate(LOG_KEYS):
            logs[self.log_prefix + key][did] = sums[i, did] / steps[did]
        return logs

    def update_arithmetic(self) -> Arithmetic:
        """The minibatch steps so far: 6·B·(D·H + H·A) FLOP each (online forward, target
        forward, weight gradients; the ReLU, TD error and RMSProp are O(B·H + n) beside it)."""
        d, h, a = self.q.shape
        b = self.config.batch_size
        per_step = 6 * b * (d * h + h * a)
        steps = int(self.optimizer.steps.sum())
        formula = f"6·B·(D·H + H·A) = 6·{b}·({d}·{h} + {h}·{a}) = {per_step / 1e6:.3g} MFLOP per minibatch step"
        return Arithmetic(float(per_step) * steps, steps, (b, d, h), formula)

    def clear_buffer(self, seed: int) -> None:
        """Empty one seed's replay buffer (TC-Bot's replay refresh)."""
        self.buffer.clear(seed)

    # -- checkpoints ---------------------------------------------------------------------------

    _COUNTERS = ("collected", "episodes", "dialogs", "updated_at", "synced_at", "updates")

    def state_dict(self) -> list[dict[str, Any]]:
        """One dict per seed: networks, optimizer, buffer, RNG and counters."""
        return [
            {
                "q": self.q.seed_state(i),
                "target": self.target.seed_state(i),
                "optimizer": self.optimizer.seed_state(i),
                "buffer": self.buffer.seed_state(i),
                "rng": self.rngs[i].bit_generator.state,
                **{k: int(getattr(self, k)[i]) for k in self._COUNTERS},
            }
            for i in range(self.n_seeds)
        ]

    def load_state_dict(self, states: list[dict[str, Any]]) -> None:
        """Restore every seed (from checkpoints of any group)."""
        for i, state in enumerate(states):
            self.q.load_seed_state(i, state["q"])
            self.target.load_seed_state(i, state["target"])
            self.optimizer.load_seed_state(i, state["optimizer"])
            self.buffer.load_seed_state(i, state["buffer"])
            self.rngs[i].bit_generator.state = state["rng"]
            for k in self._COUNTERS:
                getattr(self, k)[i] = int(state[k])
        self._counted = True
