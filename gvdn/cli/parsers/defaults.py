"""The four figures the parsers print whose owners import the training code or torch.

Building the parser is part of every ``gvdn`` call, ``--help`` included, so it must not import
`gvdn.experiments.demo` (the trainer) or `gvdn.benchmark` (the evaluation, torch) to read a
default for a help text. These are copies of their values; tests/test_cli_imports.py asserts
that each equals its owner's, so a change there fails that test instead of drifting from
``--help``. Every other figure a parser reads comes from its owner, which is light:
`gvdn.experiments.config` (the agents' hyper-parameters live apart from torch,
`gvdn.agents.hyperparameters`) and `gvdn.experiments.grid.spec` (the grid's package loads its
names on first use).
"""

from __future__ import annotations

# gvdn.experiments.demo
DEMO_METHOD = "gvdn-d"
DEMO_FRAMES = 100_000

# gvdn.benchmark
SPLIT_SEEDS = {"val": 20240, "test": 20241}
DEFAULT_EPISODES = 500
