"""The figures the parsers print or check whose owners import torch or the training code.

Building the parser is part of every ``gvdn`` call, ``--help`` included, so it must not import
`gvdn.experiments.config` (torch), `gvdn.experiments.grid` or `gvdn.experiments.demo` (the
trainer) or `gvdn.benchmark` (torch) to read a default for a help text or a bound for a check.
These are copies of their values; tests/test_cli_imports.py asserts that each equals its
owner's, so a change there fails that test instead of drifting from ``--help``.
"""

from __future__ import annotations

from dataclasses import dataclass

# gvdn.experiments.config
MAX_FRAMES = 10**12
MAX_EVAL_EPISODES = 100_000
MAX_N_ENVS = 1024


@dataclass(frozen=True)
class ConfigDefaults:
    """The `gvdn.experiments.config.ExperimentConfig` defaults ``gvdn train --help`` prints."""

    method: str = "gvdn-a"
    house: str = "house-I"
    seed: int = 0
    frames: int = 1_750_000
    eval_every: int = 5000
    eval_episodes: int = 100
    n_envs: int = 10


CONFIG = ConfigDefaults()

# gvdn.experiments.grid
BACKENDS = ("local", "ray")
PAPER_FRAMES = 1_750_000
QUICK_FRAMES = 100_000
QUICK_EVAL_EVERY = 5000
QUICK_EVAL_EPISODES = 50

# gvdn.experiments.demo
DEMO_METHOD = "gvdn-d"
DEMO_FRAMES = 100_000

# gvdn.benchmark
SPLIT_SEEDS = {"val": 20240, "test": 20241}
DEFAULT_EPISODES = 500
