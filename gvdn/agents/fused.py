"""The DQN update as a few large operations on preallocated buffers.

The networks are one-hidden-layer MLPs, so a TD step's gradients are a handful of matrix
products; eager autograd spends more time around them (graph bookkeeping, a kernel per small
operation, the optimizer's loop over parameters) than in them. `FusedTD.learn` runs an
update's minibatch steps (``steps[s]`` for seed ``s``, the seeds in lockstep as before) as
follows, in CleanRL's order (sample, target, Q of the actions, loss, gradient, RMSProp):

1. **Sample.** Each seed's indices for all its steps are drawn at once from its own generator:
   the same numbers, in the same order, as one `GroupReplay.sample` call per step (nothing else
   draws from that generator during an update). The rows are gathered chunk by chunk (a few
   steps of all the seeds that are still stepping) into preallocated arrays.
2. **Target forward, shared by the chunk's steps.** The target network does not change during
   an update (it syncs after it), so ``y = r + γ (1 − terminated) max_a' Q⁻(s', a')`` of a
   chunk's steps is one forward pass: two batched products over the seeds.
3. **Online forward** of each step: ``h = relu(s w1 + b1)``, ``Q = h w2 + b2`` (Q kept
   transposed, ``(A, B)``: the products with A = 5 output columns are several times faster
   in that layout).
4. **Gradient** of ``Σ_seeds mean_b (Q(s, a) − y)²``: ``δ = ∂L/∂Q`` is ``2 (Q(s, a) − y) / B``
   in the action's column; ``∇w2 = hᵀ δ``, ``∇b2 = Σ_b δ``, ``∂L/∂h = δ w2ᵀ ⊙ [h > 0]``,
   ``∇w1 = sᵀ ∂L/∂h``, ``∇b1 = Σ_b ∂L/∂h``, written into one flat gradient row per seed laid
   out like its parameters.
5. **RMSProp** (torch's: no momentum, not centred) as in-place operations on the flat rows:
   ``v ← α v + (1 − α) g²``, ``θ ← θ − lr · g / (√v + ε)`` (`rmsprop`, on numpy views).

Seeds that are not stepping are left out: the stepping seeds' parameters and RMSProp averages
are gathered once per run of steps with the same seeds and written back after it (no gather at
all when every seed steps, e.g. a single seed). The arithmetic is autograd's on the readable
loss (`gvdn.agents.dqn.td_loss`) and ``torch.optim.RMSprop``'s up to float rounding
(`tests/agents/test_fused.py`), and a seed's numbers do not depend on the other seeds of its group.

A2C's update (`a2c_gradients`, `mlp_backward`; the readable loss is `gvdn.agents.a2c.a2c_loss`) is written out the same way: the gradient of
its loss with respect to the actor's logits and the critic's values in closed form, then the
same backward products through each network (`tests/agents/test_a2c.py` checks it against
autograd).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from gvdn.agents.replay_buffer import GroupReplay
from gvdn.agents.stacked import StackedMLP, StackedRMSprop, baddbmm, bmm, clip_grad_norm, per_row

CHUNK_ROWS = 2048
"""samples per seed whose targets are computed together (our choice: 8 steps of 256)"""

_relu_backward = torch.ops.aten.threshold_backward.grad_input
"""``grad_input = grad where relu_output > 0 else 0``: autograd's ReLU backward, in place"""


def pair_networks(online: StackedMLP, target: StackedMLP) -> Tensor:
    """Move both networks' parameters into one ``(2, S, n)`` buffer (online first) and return
    it; ``online.flat`` and ``target.flat`` become its two halves (same values)."""
    pair = torch.stack([online.flat, target.flat])
    online.rebind(pair[0])
    target.rebind(pair[1])
    return pair


class _Network:
    """Views of k seeds' flat parameter rows ``(k, n)`` as the layers' matrices."""

    def __init__(self, net: StackedMLP, flat: Tensor) -> None:
        self.flat = flat
        w1, b1, w2, b2 = net.views(flat)
        self.w1, self.b1 = w1, b1
        self.w2 = w2
        self.w2_t, self.b2_t = w2.transpose(1, 2), b2.transpose(1, 2)


class _Seeds:
    """What the steps of a fixed set of k seeds use whatever the chunk: their parameters
    (gathered, or the group's own rows when every seed steps), optimizer rows, gradient."""

    def __init__(self, td: FusedTD, k: int) -> None:
        self.gathered = k < td.n_seeds
        online = td._online_rows[:k] if self.gathered else td.pair[0]
        target = td._target_rows[:k] if self.gathered else td.pair[1]
        self.online, self.target = _Network(td.online, online), _Network(td.online, target)
        self.square_avg = td._square_avg[:k] if self.gathered else td.optimizer.square_avg
        self.denom = td._denom[:k]
        self.hidden = td._hidden[:k]
        self.hidden_t = self.hidden.transpose(1, 2)
        self.d_hidden = td._d_hidden[:k]
        self.grad = td._grad[:k]
        g_w1, g_b1, g_w2, g_b2 = td.online.views(self.grad)
        self.grad_w1, self.grad_b1, self.grad_w2, self.grad_b2 = g_w1, g_b1.squeeze(1), g_w2, g_b2.squeeze(1)
        self.grad_w2_t = td._grad_w2_t[:k]
        """``(k, A, H)``: w2's gradient in the fast layout, then copied into ``grad``"""
        self.grad_w2_from_t = self.grad_w2_t.transpose(1, 2)
        # RMSProp runs on numpy views of the same memory: numpy's ufuncs cost a third of
        # torch's per call on rows this small, with the same float32 arithmetic
        self.rms = (self.online.flat.numpy(), self.square_avg.numpy(), self.grad.numpy(),
                    self.denom.numpy(), td._scratch[:k].numpy())  # fmt: skip


class _Chunk:
    """The arrays of c steps of k seeds: the sampled rows, the targets, Q and δ (all
    ``(k, …, c·B)``), with each step's views of them."""

    def __init__(self, td: FusedTD, k: int, c: int) -> None:
        d, h, a = td.online.shape
        b = td.batch_size
        rows = c * b
        self.obs = td._obs[: k * rows * d].view(k, rows, d)
        self.next_obs = td._next_obs[: k * rows * d].view(k, rows, d)
        self.obs_np, self.next_obs_np = self.obs.numpy(), self.next_obs.numpy()
        self.action_np = td._action[: k * rows].reshape(k, rows)
        self.reward_np = td._reward[: k * rows].reshape(k, rows)
        self.discount_np = td._discount[: k * rows].reshape(k, rows)
        """γ (1 − terminated)"""
        self.reward, self.discount = torch.from_numpy(self.reward_np), torch.from_numpy(self.discount_np)
        one_hot = td._one_hot[: k * a * rows].reshape(k, a, rows)
        self.one_hot_np_t = one_hot.transpose(1, 0, 2)
        """``(A, k, c·B)`` view where `numpy.take` writes the scaled one-hot of the actions"""
        self.one_hot = torch.from_numpy(one_hot)
        """``(k, A, c·B)``: 2/B where the sample took the action, else 0"""
        self.next_hidden = td._next_hidden[: k * rows * h].view(k, rows, h)
        self.next_hidden_t = self.next_hidden.transpose(1, 2)
        self.next_q_t = td._next_q_t[: k * a * rows].view(k, a, rows)
        self.y = td._y[: k * rows].view(k, rows)
        """max_a' Q⁻(s', a'), then the TD target"""
        self.q_t = td._q_t[: k * a * rows].view(k, a, rows)
        """``(k, A, c·B)``: Q(s) of each step, transposed"""
        self.delta_t = td._delta_t[: k * a * rows].view(k, a, rows)
        """``(k, A, c·B)``: δ of each step, transposed"""
        self.steps = [self._step(slice(i * b, (i + 1) * b)) for i in range(c)]

    def _step(self, cols: slice) -> tuple[Tensor, ...]:
        """(s, sᵀ, Qᵀ, y as a row, one-hot, δᵀ, δ) of one step: views of the chunk."""
        x = self.obs[:, cols]
        delta_t = self.delta_t[:, :, cols]
        return (x, x.transpose(1, 2), self.q_t[:, :, cols], self.y[:, None, cols],
                self.one_hot[:, :, cols], delta_t, delta_t.transpose(1, 2))  # fmt: skip


class FusedTD:
    """The minibatch steps of a `DQNGroup`'s updates (see the module docstring)."""

    def __init__(
        self,
        online: StackedMLP,
        target: StackedMLP,
        optimizer: StackedRMSprop,
        replay: GroupReplay,
        batch_size: int,
        gamma: float,
        max_grad_norm: float = 0.0,
        action_mask: Any = None,
    ) -> None:
        if optimizer.net is not online:
            raise ValueError("the optimizer must step the online network")
        self.online, self.target, self.optimizer, self.replay = online, target, optimizer, replay
        self.pair = pair_networks(online, target)
        """``(2, S, n)``: the online parameters, then the target's"""
        self.batch_size = b = batch_size
        self.gamma = float(gamma)
        self.max_grad_norm = max_grad_norm
        self.action_mask = action_mask
        """`gvdn.agents.dqn.ActionMask` of the states (None: every action allowed): masked
        actions are left out of the TD target's max"""
        self.n_seeds = s = online.n_seeds
        d, h, a = online.shape
        self.n_params = n = int(online.flat.shape[1])
        self.chunk_rows = max(CHUNK_ROWS, b)
        rows = max(self.chunk_rows, s * b)
        """samples a chunk holds, over its seeds"""
        self._obs, self._next_obs = torch.zeros(rows * d), torch.zeros(rows * d)
        self._action = np.zeros(rows, dtype=np.int64)
        self._reward, self._discount = np.zeros(rows, np.float32), np.zeros(rows, np.float32)
        self._one_hot = np.zeros(rows * a, dtype=np.float32)
        self._scaled_eye = np.eye(a, dtype=np.float32) * np.float32(2.0 / b)
        self._next_hidden, self._next_q_t = torch.zeros(rows * h), torch.zeros(rows * a)
        self._y, self._q_t, self._delta_t = torch.zeros(rows), torch.zeros(rows * a), torch.zeros(rows * a)
        self._hidden, self._d_hidden = torch.zeros(s, b, h), torch.zeros(s, b, h)
        self._grad, self._grad_w2_t = torch.zeros(s, n), torch.zeros(s, a, h)
        self._online_rows, self._target_rows = torch.zeros(s, n), torch.zeros(s, n)
        self._square_avg, self._denom, self._scratch = torch.zeros(s, n), torch.zeros(s, n), torch.zeros(s, n)
        self._seeds: dict[int, _Seeds] = {}
        self._chunks: dict[tuple[int, int], _Chunk] = {}

    def learn(self, steps: NDArray[np.int64], rngs: list[np.random.Generator]) -> NDArray[np.float64]:
        """``steps[s]`` minibatch steps for each seed ``s`` (its indices from ``rngs[s]``), the
        seeds in lockstep; returns ``(2, S)``: per seed, its TD losses and mean Q(s, a) summed
        over its steps."""
        sums = np.zeros((2, self.n_seeds))
        stepping = np.flatnonzero(steps > 0)
        if not stepping.size:
            return sums
        b = self.batch_size
        indices = {int(s): rngs[s].integers(self.replay.size[s], size=int(steps[s]) * b) for s in stepping}
        done = 0
        for end in np.unique(steps[stepping]).tolist():  # runs of steps with the same seeds
            seeds = np.flatnonzero(steps >= end)
            self._run(seeds, indices, done, end, sums)
            done = end
        return sums

    def _run(self, seeds: NDArray[np.int64], indices: dict[int, NDArray[np.int64]], start: int,
             end: int, sums: NDArray[np.float64]) -> None:  # fmt: skip
        """Steps ``start … end − 1`` of ``seeds``."""
        k, b = len(seeds), self.batch_size
        group = self._seeds.get(k) or self._seeds.setdefault(k, _Seeds(self, k))
        if group.gathered:
            index = torch.from_numpy(seeds)
            torch.index_select(self.pair[0], 0, index, out=group.online.flat)
            torch.index_select(self.pair[1], 0, index, out=group.target.flat)
            torch.index_select(self.optimizer.square_avg, 0, index, out=group.square_avg)
        per_chunk = max(1, self.chunk_rows // (k * b))
        for first in range(start, end, per_chunk):
            c = min(per_chunk, end - first)
            chunk = self._chunks.get((k, c)) or self._chunks.setdefault((k, c), _Chunk(self, k, c))
            rows = np.stack([indices[s][first * b : (first + c) * b] for s in seeds.tolist()])
            self._targets(chunk, group, seeds, rows)
            for step in chunk.steps:
                self._step(group, *step)
                self._log(seeds, step[2], step[4], step[5], sums)
        if group.gathered:
            self.pair[0].index_copy_(0, index, group.online.flat)
            self.optimizer.square_avg.index_copy_(0, index, group.square_avg)

    def _log(self, seeds: NDArray[np.int64], q_t: Tensor, one_hot: Tensor, delta_t: Tensor,
             sums: NDArray[np.float64]) -> None:  # fmt: skip
        """Add one step's mean_b (Q − y)² = B/4 Σ δ² and mean_b Q(s, a) = ½ Σ Q ⊙ one-hot to each
        seed's sums. From the step's own rows (contiguous copies of the chunk's columns), one
        step at a time: a step's logs then round alike in any chunk, and so in any group."""
        k, b = len(seeds), self.batch_size
        delta, q, hot = (t.reshape(k, -1) for t in (delta_t, q_t, one_hot))
        sums[0, seeds] += per_row(torch.linalg.vecdot, delta, delta).numpy() * (b / 4)
        sums[1, seeds] += per_row(torch.linalg.vecdot, q, hot).numpy() * 0.5

    def _targets(self, chunk: _Chunk, group: _Seeds, seeds: NDArray[np.int64], rows: NDArray[np.int64]) -> None:
        """Gather the chunk's samples and compute their TD targets with the target networks."""
        self.replay.gather_into(seeds, rows, chunk.obs_np, chunk.action_np, chunk.reward_np,
                                chunk.discount_np, chunk.next_obs_np)  # fmt: skip
        np.multiply(chunk.discount_np, -self.gamma, out=chunk.discount_np)  # terminated → γ (1 − terminated)
        chunk.discount_np += np.float32(self.gamma)
        np.take(self._scaled_eye, chunk.action_np, axis=1, out=chunk.one_hot_np_t)
        t = group.target
        baddbmm(t.b1, chunk.next_obs, t.w1, out=chunk.next_hidden).relu_()
        baddbmm(t.b2_t, t.w2_t, chunk.next_hidden_t, out=chunk.next_q_t)
        if self.action_mask is not None:
            allowed = self.action_mask.allowed(chunk.next_obs).transpose(1, 2)
            chunk.next_q_t.masked_fill_(~allowed, -torch.inf)
        torch.amax(chunk.next_q_t, dim=1, out=chunk.y)
        torch.addcmul(chunk.reward, chunk.discount, chunk.y, out=chunk.y)

    def _step(self, g: _Seeds, x: Tensor, x_t: Tensor, q_t: Tensor, y: Tensor, one_hot: Tensor,
              delta_t: Tensor, delta: Tensor) -> None:  # fmt: skip
        """One minibatch step of the seeds ``g``: forward, δ, gradient, RMSProp."""
        net = g.online
        baddbmm(net.b1, x, net.w1, out=g.hidden).relu_()
        baddbmm(net.b2_t, net.w2_t, g.hidden_t, out=q_t)
        torch.sub(q_t, y, out=delta_t).mul_(one_hot)  # δ = 2 (Q(s, a) − y) / B at the actions
        bmm(delta_t, g.hidden, out=g.grad_w2_t)  # ∇w2 = hᵀ δ (transposed)
        g.grad_w2.copy_(g.grad_w2_from_t)
        torch.sum(delta_t, dim=2, out=g.grad_b2)  # ∇b2 = Σ_b δ
        bmm(delta, net.w2_t, out=g.d_hidden)  # ∂L/∂h = δ w2ᵀ ⊙ [h > 0]
        _relu_backward(g.d_hidden, g.hidden, 0, grad_input=g.d_hidden)
        bmm(x_t, g.d_hidden, out=g.grad_w1)  # ∇w1 = sᵀ ∂L/∂h
        torch.sum(g.d_hidden, dim=1, out=g.grad_b1)  # ∇b1 = Σ_b ∂L/∂h
        if self.max_grad_norm > 0:
            clip_grad_norm([g.grad], self.max_grad_norm)
        rmsprop(self.optimizer, *g.rms)


def rmsprop(opt: StackedRMSprop, params: NDArray[np.float32], avg: NDArray[np.float32],
            grad: NDArray[np.float32], denom: NDArray[np.float32], tmp: NDArray[np.float32]) -> None:  # fmt: skip
    """torch.optim.RMSprop's step (no momentum, not centred) with ``opt``'s hyper-parameters,
    operation by operation as torch's kernels round them, ``v ← α v + ((1 − α) g) g``,
    ``θ ← θ + (−lr g) / (√v + ε)``, on numpy views of flat rows: numpy's ufuncs cost a third of
    torch's per call on rows this small, and its square root has no slow path for averages
    that decay into denormals (torch's is 35× slower on them)."""
    np.multiply(avg, opt.alpha, out=avg)
    np.multiply(grad, 1 - opt.alpha, out=tmp)
    tmp *= grad
    avg += tmp
    np.sqrt(avg, out=denom)
    denom += np.float32(opt.eps)
    np.multiply(grad, -opt.lr, out=tmp)
    tmp /= denom
    params += tmp


def mlp_backward(net: StackedMLP, params: Tensor, x: Tensor, hidden: Tensor, d_out: Tensor) -> Tensor:
    """The flat gradient ``(S, n)`` of ``Σ d_out ⊙ mlp(x)`` for an MLP (``params`` its flat
    rows) whose ReLU hidden layer on ``x (S, N, in)`` was ``hidden``: ``∇w2 = hᵀ d``,
    ``∇b2 = Σ d``, ``∂/∂h = d w2ᵀ ⊙ [h > 0]``, ``∇w1 = xᵀ ∂/∂h``, ``∇b1 = Σ ∂/∂h``."""
    grad = torch.empty_like(params)
    g_w1, g_b1, g_w2, g_b2 = net.views(grad)
    w2 = net.views(params)[2]
    bmm(hidden.transpose(1, 2), d_out, out=g_w2)
    torch.sum(d_out, dim=1, keepdim=True, out=g_b2)
    d_hidden = bmm(d_out, w2.transpose(1, 2))
    _relu_backward(d_hidden, hidden, 0, grad_input=d_hidden)
    bmm(x.transpose(1, 2), d_hidden, out=g_w1)
    torch.sum(d_hidden, dim=1, keepdim=True, out=g_b1)
    return grad


def _row_sums(x: Tensor) -> Tensor:
    return x.sum(dim=1)


def a2c_gradients(
    actor: StackedMLP, critic: StackedMLP, obs: Tensor, actions: Tensor, returns: Tensor,
    mask: Tensor, actor_mask: Tensor, value_coef: float, entropy_coef: float,
) -> tuple[Tensor, Tensor, dict[str, Tensor]]:  # fmt: skip
    """The actor's and the critic's flat gradients of every seed's A2C loss
    ``L = −Σ A log π(a|s) m_π / n_π + c_v Σ (R − V)² m / n − c_H Σ H(π) m_π / n_π``
    (``A = R − V`` held constant, ``n = max(1, Σ m)``), and the three terms.

    With ``p = π(·|s)``: ``∂L/∂logits = m_π / n_π · (A (p − onehot(a)) + c_H p ⊙ (log p + H))``
    and ``∂L/∂V = −2 c_v (R − V) m / n``; then `mlp_backward` through each network."""
    n = mask.sum(dim=1, keepdim=True).clamp_(min=1.0)
    n_actor = actor_mask.sum(dim=1, keepdim=True).clamp_(min=1.0)
    a_hidden = torch.relu(baddbmm(actor.params[1], obs, actor.params[0]))
    logits = baddbmm(actor.params[3], a_hidden, actor.params[2])
    c_hidden = torch.relu(baddbmm(critic.params[1], obs, critic.params[0]))
    values = baddbmm(critic.params[3], c_hidden, critic.params[2]).squeeze(2)
    log_p = torch.log_softmax(logits, dim=2)
    p = log_p.exp()
    entropy = -(p * log_p).sum(dim=2)
    error = returns - values
    weight = actor_mask / n_actor
    d_logits = p * error.unsqueeze(2)
    d_logits.scatter_add_(2, actions.unsqueeze(2), -error.unsqueeze(2))
    d_logits.add_(p * (log_p + entropy.unsqueeze(2)), alpha=entropy_coef).mul_(weight.unsqueeze(2))
    d_values = (error * mask).mul_(-2.0 * value_coef) / n
    chosen = log_p.gather(2, actions.unsqueeze(2)).squeeze(2)
    terms = {
        "policy_loss": -per_row(_row_sums, error * chosen * weight),
        "value_loss": per_row(_row_sums, error * error * mask) / n.squeeze(1),
        "entropy": per_row(_row_sums, entropy * weight),
    }
    return (mlp_backward(actor, actor.flat, obs, a_hidden, d_logits),
            mlp_backward(critic, critic.flat, obs, c_hidden, d_values.unsqueeze(2)), terms)  # fmt: skip
