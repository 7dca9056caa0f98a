"""Torch settings shared by every process that trains (the networks themselves are the stacked
MLPs of `gvdn.agents.stacked`).

A seed's numbers must not depend on the seeds trained beside it (docs/design.md §11). Two
things in CPU torch would make them depend on it: MKL rounds a matrix product according to
its operands' memory alignment, which moves with a seed's row in a group, unless its strict
reproducibility (``MKL_CBWR=AUTO,STRICT``) is on before its first call, which ``import gvdn``
sees to; and torch multiplies a batch of one that is a matrix-vector product (a critic's one
value) by another kernel, which `gvdn.agents.stacked.baddbmm` avoids.
"""

from __future__ import annotations

import os
import warnings

import torch


def set_torch_determinism(threads: int = 1) -> None:
    """Deterministic CPU torch, one thread per process (2-core machines run 2 processes)."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    if not alignment_free_products():
        warnings.warn(
            "matrix products here round by their operands' memory alignment, so a seed's numbers "
            f"may differ alone and in a group (MKL_CBWR is {os.environ.get('MKL_CBWR', 'unset')!r}; "
            "with MKL, set MKL_CBWR=AUTO,STRICT before Python starts, or import gvdn before "
            "anything multiplies)",
            RuntimeWarning,
            stacklevel=2,
        )


def alignment_free_products() -> bool:
    """Whether a seed's matrix product rounds alike as the second of a group of three and as
    the first of a pair, its parameters a row of a flat tensor as `StackedMLP` keeps them (it
    does under MKL's strict reproducibility; without it, not on every CPU)."""
    n_in, n_out, rows = 128, 5, 50
    flat = torch.linspace(-1.0, 1.0, 3 * (n_in * n_out + n_out + 7)).reshape(3, -1).sin()
    w = flat[:, : n_in * n_out].view(3, n_in, n_out)
    b = flat[:, n_in * n_out : n_in * n_out + n_out].view(3, 1, n_out)
    x = torch.linspace(0.0, 1.0, 3 * rows * n_in).reshape(3, rows, n_in).cos()
    return bool(torch.equal(torch.baddbmm(b, x, w)[1], torch.baddbmm(b[1:], x[1:], w[1:])[0]))
