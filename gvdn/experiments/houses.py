"""The houses an experiment plays in: its houses, their targets by the config's rule, and
their visual features (`gvdn.envs.rules.World`). Training, a loaded policy and the scripted
baselines build their world here, so that they play the same episodes."""

from __future__ import annotations

from collections.abc import Sequence

from gvdn.envs.rules import World
from gvdn.envs.setup import resolve_house
from gvdn.experiments.config import ExperimentConfig
from gvdn.world.features import feature_table
from gvdn.world.task import choose_targets


def build_world(config: ExperimentConfig, names: Sequence[str]) -> World:
    """The houses ``names``, targets (by the config's rule) and visual features of an experiment."""
    houses = [resolve_house(name, config.data_dir or None) for name in names]
    targets = [
        tuple(choose_targets(h, max_distance=config.task.max_start_distance,
                             categories=list(config.task.targets) or None))
        for h in houses
    ]  # fmt: skip
    visuals = [feature_table(h, config.task.visual, config.task.perception) for h in houses]
    return World(tuple(houses), tuple(targets), tuple(visuals))
