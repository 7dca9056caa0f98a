"""GVDN: goal-oriented vision-and-dialog navigation via reinforcement learning.

``import gvdn`` registers the Gymnasium environments ``gvdn/Navigation-v0`` and
``gvdn/Dialog-v0``.
"""

from __future__ import annotations

__version__ = "0.1.0"

from gvdn.envs import register_envs

register_envs()

__all__ = ["__version__", "register_envs"]
