"""Networks and optimizers of many seeds as one batched computation (docs/design.md §11).

Every seed of a group owns one copy of the paper's small MLP (one ReLU hidden layer). The
copies are stacked along a leading seed axis, so that acting and learning for all seeds is a
handful of ``torch.baddbmm`` calls instead of one small call per seed (docs/design.md §16: a
hand-batched MLP over stacked weights). A single run is a group of one, so there is one code
path.

* `StackedMLP`: parameters ``w1 (S, in, h)``, ``b1 (S, 1, h)``, ``w2 (S, h, out)``,
  ``b2 (S, 1, out)``, each seed initialised from its own generator exactly as ``nn.Linear``
  initialises itself (uniform in ±1/√fan_in), so a seed's network does not depend on the
  group it is in.
* `StackedRMSprop`: torch's RMSprop (no momentum, not centred) applied to the rows of the seeds
  that are due only; the others' parameters *and* running averages stay untouched.
  Parameters are one flat row per seed, so gathering and updating some seeds is a few
  operations whatever the number of layers.
* `clip_grad_norm`: ``torch.nn.utils.clip_grad_norm_`` per seed.

Seeds whose update is not due are left out of the computation (their rows are gathered out),
so a seed's numbers are the same whichever group trains it; `baddbmm`, `bmm` and `per_row`
keep a batch of one on the batched kernel's rounding, so that this holds to the bit, alone too
(with MKL's strict reproducibility, `gvdn.agents.torch_setup`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

Params = list[Tensor]
"""``[w1, b1, w2, b2]`` with a leading seed axis"""


def init_linear(n_in: int, n_out: int, generator: torch.Generator) -> tuple[Tensor, Tensor]:
    """``nn.Linear(n_in, n_out)``'s initial weight ``(n_in, n_out)`` (transposed) and bias,
    drawn in nn.Linear's order (weight, then bias) from ``generator``."""
    bound = 1.0 / math.sqrt(n_in) if n_in > 0 else 0.0
    weight = torch.empty(n_out, n_in).uniform_(-bound, bound, generator=generator)
    bias = torch.empty(n_out).uniform_(-bound, bound, generator=generator)
    return weight.t().contiguous(), bias


def baddbmm(bias: Tensor, a: Tensor, b: Tensor, *, out: Tensor | None = None) -> Tensor:
    """``torch.baddbmm`` whose numbers do not depend on the batch's size.

    PyTorch's CPU kernel multiplies a batch of one as a single matrix product, which under
    MKL's strict reproducibility (`gvdn.agents.torch_setup`) rounds as each product of a larger
    batch does, except where it becomes a matrix-vector product (one row, or one output column:
    ``addmv``), which rounds otherwise. A seed trained alone, or the one seed of a group whose
    update is due, would then get other numbers than the same seed among others (a critic's
    value, one output). Such a batch of one is computed as a stride-0 batch of two (no copy of
    the operands; the twin product is computed and dropped; docs/design.md §11)."""
    if a.shape[0] != 1 or not _is_vector_product(a, b):
        return torch.baddbmm(bias, a, b, out=out)
    bias, a, b = (t.expand(2, *t.shape[1:]) for t in (bias, a, b))
    twin = torch.baddbmm(bias, a, b)
    return twin[:1] if out is None else out.copy_(twin[:1])


def _is_vector_product(a: Tensor, b: Tensor) -> bool:
    return a.shape[1] == 1 or b.shape[2] == 1


def per_row(reduce: Any, *rows: Tensor) -> Tensor:
    """``reduce(*rows)`` of ``(S', n)`` tensors row by row (a per-seed sum, norm or dot), with
    one row reduced as a stride-0 pair: PyTorch reduces a lone row as a whole tensor, which
    rounds otherwise than the row of a batch (see `baddbmm`)."""
    if rows[0].shape[0] != 1:
        return reduce(*rows)
    return reduce(*(t.expand(2, *t.shape[1:]) for t in rows))[:1]


def bmm(a: Tensor, b: Tensor, *, out: Tensor | None = None) -> Tensor:
    """``torch.bmm`` whose numbers do not depend on the batch's size (see `baddbmm`)."""
    if a.shape[0] != 1 or not _is_vector_product(a, b):
        return torch.bmm(a, b, out=out)
    twin = torch.bmm(a.expand(2, *a.shape[1:]), b.expand(2, *b.shape[1:]))
    return twin[:1] if out is None else out.copy_(twin[:1])


def mlp_forward(params: Sequence[Tensor], x: Tensor) -> Tensor:
    """``(S, N, in) → (S, N, out)``: ReLU hidden layer, linear output, per seed."""
    w1, b1, w2, b2 = params
    hidden = torch.relu(baddbmm(b1, x, w1))
    return baddbmm(b2, hidden, w2)


class StackedMLP:
    """One MLP per seed, stacked (see the module docstring).

    All of a seed's parameters live in one row of ``flat`` ``(S, n_params)``; ``params`` are
    views of it. Gathering some seeds' networks, and the optimizer's update, are then a few
    operations on one tensor whatever the number of layers.
    """

    def __init__(self, n_in: int, hidden: int, n_out: int, generators: Sequence[torch.Generator]) -> None:
        self.shape = (n_in, hidden, n_out)
        rows = []
        for g in generators:
            w1, b1 = init_linear(n_in, hidden, g)
            w2, b2 = init_linear(hidden, n_out, g)
            rows.append(torch.cat([w1.reshape(-1), b1, w2.reshape(-1), b2]))
        self.flat = torch.stack(rows)
        self.params: Params = self.views(self.flat)
        self._acting: dict[int, tuple[Tensor, Tensor, Tensor, NDArray[np.float32]]] = {}

    def views(self, flat: Tensor) -> Params:
        """``[w1, b1, w2, b2]`` as views of a ``(S', n_params)`` tensor."""
        n_in, hidden, n_out = self.shape
        s = flat.shape[0]
        sizes = [n_in * hidden, hidden, hidden * n_out, n_out]
        shapes = [(s, n_in, hidden), (s, 1, hidden), (s, hidden, n_out), (s, 1, n_out)]
        out, start = [], 0
        for size, shape in zip(sizes, shapes, strict=True):
            out.append(flat[:, start : start + size].view(shape))
            start += size
        return out

    @property
    def n_seeds(self) -> int:
        """Number of stacked networks."""
        return int(self.flat.shape[0])

    def rows(self, seeds: Tensor | None) -> Tensor:
        """The flat parameters of some seeds (all when ``seeds`` is None)."""
        return self.flat if seeds is None else self.flat.index_select(0, seeds)

    def forward(self, x: Tensor, seeds: Tensor | None = None) -> Tensor:
        """Outputs without autograd for ``x (S', N, in)``: all seeds, or the rows ``seeds``."""
        with torch.no_grad():
            return mlp_forward(self.params if seeds is None else self.views(self.rows(seeds)), x)

    def forward_rows(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """`forward` of rows laid out seed-major, the same number per seed (the robots), as
        ``(rows, out)``: the same operations on preallocated buffers, so the same numbers with
        less per-call cost. The result is a view that the next call overwrites."""
        buffers = self._acting.get(len(obs))
        if buffers is None:
            n = len(obs) // self.n_seeds
            x = torch.zeros(self.n_seeds, n, self.shape[0])
            hidden = torch.zeros(self.n_seeds, n, self.shape[1])
            out = torch.zeros(self.n_seeds, n, self.shape[2])
            buffers = self._acting[len(obs)] = (x, hidden, out, out.view(len(obs), -1).numpy())
        x, hidden, out, out_np = buffers
        np.copyto(x.view(len(obs), -1).numpy(), obs)
        w1, b1, w2, b2 = self.params
        baddbmm(b1, x, w1, out=hidden).relu_()
        baddbmm(b2, hidden, w2, out=out)
        return out_np

    def rebind(self, flat: Tensor) -> None:
        """Keep the parameters in ``flat`` from now on (a ``(S, n_params)`` tensor holding
        the same values, e.g. a view of a buffer shared with another network)."""
        if flat.shape != self.flat.shape:
            raise ValueError(f"expected parameters of shape {tuple(self.flat.shape)}, got {tuple(flat.shape)}")
        self.flat = flat
        self.params = self.views(flat)

    def copy_from(self, other: StackedMLP, seeds: Tensor | None = None) -> None:
        """Copy ``other``'s parameters (of some seeds) into this one (a target-network sync)."""
        if seeds is None:
            self.flat.copy_(other.flat)
        else:
            self.flat[seeds] = other.flat[seeds]

    def seed_state(self, i: int) -> Tensor:
        """Seed ``i``'s parameters (a copy, for its own checkpoint)."""
        return self.flat[i].clone()

    def load_seed_state(self, i: int, state: Tensor) -> None:
        """Restore seed ``i``'s parameters: a tensor of exactly their shape and dtype (an
        assignment would broadcast a scalar to every weight and cast complex or int values)."""
        own = self.flat[i]
        if not isinstance(state, Tensor) or state.shape != own.shape or state.dtype != own.dtype:
            got = f"{state.dtype} {tuple(state.shape)}" if isinstance(state, Tensor) else type(state).__name__
            raise ValueError(f"parameters must be {own.dtype} {tuple(own.shape)}, got {got}")
        self.flat[i] = state


class StackedRMSprop:
    """torch.optim.RMSprop (no momentum, not centred, no weight decay) for a `StackedMLP`,
    stepping only the seeds given; torch's arithmetic, operation by operation."""

    def __init__(self, net: StackedMLP, lr: float, alpha: float, eps: float) -> None:
        self.net = net
        self.lr = float(lr)
        self.alpha = alpha
        self.eps = eps
        self.square_avg = torch.zeros_like(net.flat)
        self.steps = torch.zeros(net.n_seeds, dtype=torch.int64)

    def step(self, seeds: Tensor | None, params: Tensor, grad: Tensor) -> None:
        """Update ``seeds`` (None: all) whose current flat parameters are ``params`` (as
        gathered for the forward pass) with their gradient ``grad``."""
        if seeds is None:
            self.square_avg.mul_(self.alpha).addcmul_(grad, grad, value=1 - self.alpha)
            denom = self.square_avg.sqrt().add_(self.eps)
            self.net.flat.addcdiv_(grad, denom, value=-self.lr)
            self.steps += 1
            return
        avg = self.square_avg.index_select(0, seeds)
        avg.mul_(self.alpha).addcmul_(grad, grad, value=1 - self.alpha)
        self.square_avg.index_copy_(0, seeds, avg)
        denom = avg.sqrt().add_(self.eps)
        self.net.flat.index_copy_(0, seeds, params.detach().addcdiv(grad, denom, value=-self.lr))
        self.steps[seeds] += 1

    def seed_state(self, i: int) -> dict[str, object]:
        """Seed ``i``'s running averages and step count."""
        return {"square_avg": self.square_avg[i].clone(), "steps": int(self.steps[i])}

    def load_seed_state(self, i: int, state: dict[str, Any]) -> None:
        """Restore seed ``i``'s optimizer state."""
        self.square_avg[i] = state["square_avg"]
        self.steps[i] = int(state["steps"])


def trainable(net: StackedMLP, seeds: Tensor | None) -> tuple[Tensor, Params]:
    """A leaf tensor of some seeds' flat parameters (all: no copy) and its layer views, for a
    forward pass whose gradient lands in ``leaf.grad``."""
    leaf = net.rows(seeds).detach().requires_grad_()
    return leaf, net.views(leaf)


def clip_grad_norm(grads: Sequence[Tensor], max_norm: float) -> Tensor:
    """``clip_grad_norm_`` per seed for flat ``(S', n)`` gradients (of one or more networks):
    scale each seed's so that their joint 2-norm is at most ``max_norm``; return the norms."""
    norms = per_row(lambda *gs: torch.stack([g.norm(dim=1) for g in gs], dim=1).norm(dim=1), *grads)
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)[:, None]
    for g in grads:
        g.mul_(scale)
    return norms


def seed_generators(seeds: Sequence[int]) -> list[torch.Generator]:
    """One torch generator per seed (each seeded with its own integer)."""
    return [torch.Generator().manual_seed(int(s)) for s in seeds]
