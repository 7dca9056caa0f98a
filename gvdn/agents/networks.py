"""The small fully connected networks of the paper (A.1–A.2: "three-layer" = one hidden layer)."""

from __future__ import annotations

import torch
from torch import nn


def mlp(n_in: int, hidden: int, n_out: int) -> nn.Sequential:
    """Input → one ReLU hidden layer → linear output."""
    return nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, n_out))


def set_torch_determinism(threads: int = 1) -> None:
    """Deterministic CPU torch, one thread per process (2-core machines run 2 processes)."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)


def copy_into(target: nn.Module, source: nn.Module) -> None:
    """Copy parameters (a target-network sync)."""
    target.load_state_dict(source.state_dict())


def forward(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` for an `mlp`, without autograd and module-call overhead (the acting path)."""
    first, _, last = net
    with torch.inference_mode():
        hidden = torch.relu(torch.nn.functional.linear(x, first.weight, first.bias))
        return torch.nn.functional.linear(hidden, last.weight, last.bias)
