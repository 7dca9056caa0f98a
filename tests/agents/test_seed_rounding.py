"""A seed's products round alike alone and in a group (docs/design.md §11).

`gvdn.agents.stacked.baddbmm`, `bmm` and `per_row` compute a batch of one as the batched kernel
computes each member of a larger batch, and ``import gvdn`` turns on MKL's strict
reproducibility so that a member's position and memory alignment in the batch do not matter.
Without either, torch's CPU kernels round some of these shapes otherwise (by up to 6e-5).
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import torch

from gvdn.agents.stacked import baddbmm, bmm, per_row
from gvdn.agents.torch_setup import alignment_free_products


def _rows_of_flat(t: torch.Tensor, extra: int = 7) -> torch.Tensor:
    """``t (S, m, n)`` as rows of a wider flat tensor, as `StackedMLP` keeps parameters."""
    s, m, n = t.shape
    flat = torch.zeros(s, m * n + extra)
    view = flat[:, : m * n].view(s, m, n)
    view.copy_(t)
    return view


def test_a_batch_of_one_rounds_as_any_member_of_a_group() -> None:
    """Every shape of a grid and every member (without the two fixes, 59 of its 1,050 cases
    differ here)."""
    differ = []
    for rows, n_in, n_out, seeds in itertools.product([1, 7, 10, 32, 50], [5, 77, 128, 200, 613],
                                                       [1, 5, 32, 128], [2, 3, 5]):  # fmt: skip
        gen = torch.Generator().manual_seed(rows * n_in + n_out)
        x = torch.randn(seeds, rows, n_in, generator=gen)
        w = _rows_of_flat(torch.randn(seeds, n_in, n_out, generator=gen))
        b = _rows_of_flat(torch.randn(seeds, 1, n_out, generator=gen))
        group = baddbmm(b, x, w)
        grad = bmm(x.transpose(1, 2), group)
        for m in range(seeds):
            one = slice(m, m + 1)
            alone = baddbmm(b[one].clone(), x[one].clone(), w[one].clone())
            tail = baddbmm(b[m:], x[m:], w[m:])  # the member first, off alignment
            into = baddbmm(b[one], x[one], w[one], out=torch.empty(1, rows, n_out))
            alone_grad = bmm(x[one].transpose(1, 2), alone)
            same = [torch.equal(group[m], t[0]) for t in (alone, tail, into)]
            if not (all(same) and torch.equal(grad[m], alone_grad[0])):
                differ.append((rows, n_in, n_out, seeds, m))
    assert differ == []


def test_a_lone_row_is_reduced_as_a_row_of_a_group() -> None:
    g = torch.randn(3, 78000, generator=torch.Generator().manual_seed(0))
    group = per_row(lambda t: t.sum(dim=1), g)
    alone = per_row(lambda t: t.sum(dim=1), g[1:2].clone())
    assert alone.shape == (1,) and torch.equal(group[1], alone[0])
    dots = per_row(torch.linalg.vecdot, g, g)
    assert torch.equal(dots[1], per_row(torch.linalg.vecdot, g[1:2].clone(), g[1:2].clone())[0])


def test_import_gvdn_turns_on_mkl_strict_reproducibility() -> None:
    """(Unless the environment set MKL_CBWR itself: ``import gvdn`` keeps a user's choice.)"""
    assert os.environ["MKL_CBWR"] == "AUTO,STRICT"
    assert alignment_free_products()


def test_training_warns_when_mkl_rounds_by_alignment() -> None:
    """An empty MKL_CBWR (kept: the user's choice) leaves MKL's default, and the check says so."""
    code = (
        "import warnings; warnings.simplefilter('error'); "
        "from gvdn.agents.torch_setup import set_torch_determinism; set_torch_determinism()"
    )
    env = {**os.environ, "MKL_CBWR": ""}
    failed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert failed.returncode != 0 and "MKL_CBWR" in failed.stderr
    env["MKL_CBWR"] = "AUTO,STRICT"
    passed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert passed.returncode == 0, passed.stderr
