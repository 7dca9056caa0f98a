"""The houses an experiment plays in: its houses, their targets by the config's rule, and
their visual features (`gvdn.envs.rules.World`). Training, a loaded policy and the scripted
baselines build their world here, so that they play the same episodes."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from gvdn.envs.rules import World
from gvdn.envs.setup import resolve_house
from gvdn.experiments.config import ExperimentConfig
from gvdn.world.features import feature_table
from gvdn.world.task import choose_targets


_WORLDS: list[tuple[tuple[Any, ...], World]] = []
"""the worlds built last (`build_world`), keyed by every input that shapes them, newest last"""
WORLDS_KEPT = 2
"""a 61-house world holds ~1 GB: keep the training world and one evaluation world"""


def build_world(config: ExperimentConfig, names: Sequence[str]) -> World:
    """The houses ``names``, targets (by the config's rule) and visual features of an experiment.

    Built once per process for the same inputs (the houses, the data directory, the step
    limit of start poses, the targets, the features and the perception: every field it reads),
    so that scoring many policies of one house set, or a trainer and its evaluations, builds
    the 61 houses of ``r2r-train`` once (~75 s). A world is read-only once built."""
    key = (tuple(names), config.data_dir, os.environ.get("GVDN_DATA_DIR"), config.task.max_start_distance, tuple(config.task.targets),
           config.task.visual, config.task.perception)  # fmt: skip
    for k, world in _WORLDS:
        if k == key:
            return world
    world = _build_world(config, names)
    _WORLDS.append((key, world))
    del _WORLDS[:-WORLDS_KEPT]
    return world


def _build_world(config: ExperimentConfig, names: Sequence[str]) -> World:
    houses = [resolve_house(name, config.data_dir or None) for name in names]
    targets = [
        tuple(choose_targets(h, max_distance=config.task.max_start_distance,
                             categories=list(config.task.targets) or None))
        for h in houses
    ]  # fmt: skip
    visuals = [feature_table(h, config.task.visual, config.task.perception) for h in houses]
    return World(tuple(houses), tuple(targets), tuple(visuals))
