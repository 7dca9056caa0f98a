"""Which runs make up a grid: `GridSpec`, the paper's grid and the quick one, and the checks
of a grid's names and houses that fail before any worker starts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError
from gvdn.experiments.config import PAPER_FRAMES, build_config, perception_override
from gvdn.experiments.methods import METHODS, method_spec
from gvdn.world.house_sets import expand_houses
from gvdn.world.loaders import HOUSE_SCANS

if TYPE_CHECKING:
    from gvdn.experiments.config import ExperimentConfig

PAPER_HOUSES: tuple[str, ...] = tuple(HOUSE_SCANS)
"""house-I, house-II (`gvdn.world.loaders.HOUSE_SCANS`)"""
PAPER_SEEDS: tuple[int, ...] = (0, 1, 2)
"""navigation frames per run (paper §3.3)"""
QUICK_SEEDS: tuple[int, ...] = (0, 1)
QUICK_FRAMES = 100_000
"""a first look: ~6 % of the paper's budget; on 2 cores the 24 runs take about 3 minutes"""
QUICK_EVAL_EVERY = 5000
QUICK_EVAL_EPISODES = 50
"""half the paper's 100: evaluation is a third of a short run's time"""
BACKENDS = ("local", "ray")
"""where a grid's seed groups train: a local process pool or a Ray cluster"""


@dataclass(frozen=True)
class GridSpec:
    """Which runs make up a grid; None leaves a run setting at its config default."""

    methods: tuple[str, ...] = tuple(METHODS)
    houses: tuple[str, ...] = PAPER_HOUSES
    seeds: tuple[int, ...] = PAPER_SEEDS
    frames: int = PAPER_FRAMES
    eval_every: int | None = None
    eval_episodes: int | None = None
    data_dir: str | None = None
    config_file: str | None = None
    """a TOML file applied to every run before the grid's own settings"""
    perception: str | None = None
    """a perception mode for every run (None: the config's)"""

    def configs(self) -> list[ExperimentConfig]:
        """One config per run, seed-major (every method and house of seed 0 comes first)."""
        if not self.methods:
            raise ConfigError("the grid needs at least one method")
        for method in self.methods:
            method_spec(method)  # an unknown one names the methods
        if not self.houses or not self.seeds:
            raise ConfigError("the grid needs at least one house and one seed")
        return [
            build_config(
                self.config_file,
                method=method,
                house=house,
                seed=seed,
                frames=self.frames,
                eval_every=self.eval_every,
                eval_episodes=self.eval_episodes,
                data_dir=self.data_dir,
                task=perception_override(self.perception),
            )
            for seed in _unique(self.seeds)
            for house in _unique(self.houses)
            for method in _unique(self.methods)
        ]

    @property
    def size(self) -> int:
        """Number of runs."""
        return len(_unique(self.methods)) * len(_unique(self.houses)) * len(_unique(self.seeds))


def paper_grid(**overrides: Any) -> GridSpec:
    """The paper's grid: 6 methods × {house-I, house-II} × 3 seeds × 1.75 M frames."""
    return replace(GridSpec(), **{k: v for k, v in overrides.items() if v is not None})


def quick_grid(**overrides: Any) -> GridSpec:
    """A first look in a few minutes: every method and house, 2 seeds, 100 000 frames."""
    quick = GridSpec(
        seeds=QUICK_SEEDS,
        frames=QUICK_FRAMES,
        eval_every=QUICK_EVAL_EVERY,
        eval_episodes=QUICK_EVAL_EPISODES,
    )
    return replace(quick, **{k: v for k, v in overrides.items() if v is not None})


def _unique(items: Sequence[Any]) -> list[Any]:
    return list(dict.fromkeys(items))


def check_houses(houses: Sequence[str], data_dir: str | None) -> None:
    """Load every house once, so a bad name or missing data fails before any worker starts.

    A multi-house run's ``house`` is its houses joined by commas (``A,B,C``); each is checked.
    """
    names = [name for house in houses for name in expand_houses(house)]
    for name in _unique(names):
        resolve_house(name, data_dir or None)
