"""Torch settings shared by every process that trains (the networks themselves are the stacked
MLPs of `gvdn.agents.stacked`)."""

from __future__ import annotations

import torch


def set_torch_determinism(threads: int = 1) -> None:
    """Deterministic CPU torch, one thread per process (2-core machines run 2 processes)."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
