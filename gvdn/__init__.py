"""GVDN: goal-oriented vision-and-dialog navigation via reinforcement learning.

``import gvdn`` registers the Gymnasium environments ``gvdn/Navigation-v0`` and
``gvdn/Dialog-v0``. ``gvdn.load_policy(run_dir)`` is a trained run's policy
(`gvdn.experiments.policies.Policy`: ``act(obs)`` and what it was trained on), loaded on
first use so that ``import gvdn`` stays light; ``run_dir`` may be a published policy's name
from ``gvdn policies`` (`gvdn.experiments.published`).
"""

from __future__ import annotations

import os
from typing import Any

# MKL's strict reproducibility, before anything calls MKL: its matrix products then round alike
# whatever their operands' memory alignment, so that a seed's numbers do not depend on the seeds
# trained beside it (docs/design.md §11; `gvdn.agents.torch_setup` checks that it took effect).
os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")

__version__ = "0.1.0"

from gvdn.envs import register_envs

register_envs()

__all__ = ["Policy", "__version__", "load_policy", "register_envs"]


def __getattr__(name: str) -> Any:
    """``gvdn.load_policy`` and ``gvdn.Policy``, imported on first use (they import torch)."""
    if name in ("load_policy", "Policy"):
        from gvdn.experiments import policies  # deferred: it imports torch

        return getattr(policies, name)
    raise AttributeError(f"module 'gvdn' has no attribute {name!r}")
