"""The cross-house experiment (docs/design.md §9): train on some Matterport scans, test on others.

The paper's opening complaint is that learned policies "are not adaptive to domain changes";
this experiment measures it. Every method trains, with several seeds, on a set of train-split
scans (a house drawn per episode), then its final policy is evaluated on val-split scans it
never saw. It is set up in a TOML file (``configs/cross-house.toml``)::

    [cross-house]                 # the experiment
    train_houses = ["HxpKQynjfin", ...]
    eval_houses = ["8194nk5LbLH", ...]
    methods = [...]               # default: all six
    seeds = 3
    frames = 1000000
    unseen_episodes = 200         # evaluation episodes on the unseen houses, per seed
    [quick]                       # `gvdn reproduce --experiment cross-house --quick` overrides

Each run is an ordinary run directory of the grid; at the end each gets ``unseen.json`` (its
success on the unseen houses, overall and per house, `write_unseen`), and the grid gets
``experiment.json`` (the spec) and ``baselines.json`` (the scripted baselines on the same houses
and episodes, `gvdn.benchmark.baselines.write_baselines`). The report is the reporting
layer's (its ``cross_house_report``, above this package): it reads ``metrics.csv`` (seen: the
final success on the training houses' evaluation set), ``unseen.json`` and ``baselines.json``
alone, so `gvdn plot` regenerates it from the committed evidence.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from gvdn.errors import ConfigError
from gvdn.experiments.config import read_toml
from gvdn.experiments.methods import METHODS, is_method
from gvdn.experiments.policies import load_policy
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.world.episode_sets import SET_SPLITS, set_episodes
from gvdn.world.files import SMALL_JSON_LIMIT, read_json
from gvdn.world.house_sets import expand_houses

EXPERIMENT = "cross-house"
EXPERIMENT_FILE = "experiment.json"
"""what a grid or tree of this experiment holds beside its runs (its spec)"""
UNSEEN_FILE = "unseen.json"
BASELINES_FILE = "baselines.json"
"""the scripted baselines on the experiment's houses and episodes
(`gvdn.benchmark.baselines.write_baselines`)"""
DEFAULT_FILE = Path("configs") / "cross-house.toml"


@dataclass(frozen=True)
class CrossHouseSpec:
    """What the experiment trains and where it tests (see the module docstring)."""

    train_houses: tuple[str, ...]
    eval_houses: tuple[str, ...]
    methods: tuple[str, ...] = tuple(METHODS)
    seeds: int = 3
    frames: int = 1_000_000
    eval_every: int = 5000
    eval_episodes: int = 100
    unseen_episodes: int = 200
    config: str = ""
    """a TOML config applied to every run (e.g. features), relative to the spec file"""

    def __post_init__(self) -> None:
        if not self.train_houses or not self.eval_houses:
            raise ConfigError("cross-house: give train_houses and eval_houses")
        seen = set(self.train_houses) & set(self.eval_houses)
        if seen:
            raise ConfigError(f"cross-house: {sorted(seen)[0]} is both a train and an eval house")
        unknown = [m for m in self.methods if not is_method(m)]
        if unknown:
            raise ConfigError(f"cross-house: unknown method {unknown[0]!r}")
        if self.seeds < 1 or self.frames < 1 or self.unseen_episodes < 1:
            raise ConfigError("cross-house: seeds, frames and unseen_episodes must be >= 1")

    @property
    def house(self) -> str:
        """The runs' ``house`` field: the train houses joined by commas."""
        return ",".join(self.train_houses)

    def as_dict(self) -> dict[str, Any]:
        """Plain values (for experiment.json)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}


def load_spec(path: str | Path, quick: bool = False) -> CrossHouseSpec:
    """The spec of a cross-house TOML file (its ``[quick]`` table applied with ``quick``)."""
    path = Path(path)
    data = read_toml(path, " (run from the repository root, or give a path)")
    table = dict(data.get(EXPERIMENT, {}))
    if quick:
        table.update(data.get("quick", {}))
    known = {f.name for f in fields(CrossHouseSpec)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"{path}: unknown cross-house field {unknown[0]!r}")
    for key in ("train_houses", "eval_houses", "methods"):
        if key in table:  # a house set's name stands for its list
            table[key] = (table[key],) if isinstance(table[key], str) else tuple(table[key])
    spec = CrossHouseSpec(**table)
    if spec.config and not Path(spec.config).is_absolute():
        spec = replace(spec, config=str(path.parent / spec.config))
    return spec


def eval_episodes(eval_houses: tuple[str, ...]) -> Any:
    """The committed episode files of the unseen houses when they are one named set that has
    them (``r2r-val-unseen``, ``r2r-test``), else None (episodes are drawn)."""
    return set_episodes(eval_houses[0]) if len(eval_houses) == 1 and eval_houses[0] in SET_SPLITS else None


def write_unseen(run_dir: Path, eval_houses: tuple[str, ...], episodes: int,
                 commit: str | None = None) -> dict[str, Any]:  # fmt: skip
    """Evaluate a finished run on the unseen houses and write ``unseen.json``: a named set with
    committed files plays them (100 per scan, each episode with its own noise seed), other
    houses ``episodes`` drawn episodes. ``commit``: the source commit to record (default the
    tree's now; a re-scoring of many runs passes the one it started from)."""
    policy = load_policy(run_dir)
    files = eval_episodes(eval_houses)
    eval_houses = tuple(expand_houses(",".join(eval_houses)))
    result = policy.evaluate_on(list(eval_houses), episodes, episode_sets=files)
    episodes = len(result.success) // policy.n_seeds
    per_house = {h: None if v is None else round(v, 6)
                 for h, v in result.per_house(list(eval_houses)).items()}  # fmt: skip
    record = {"houses": list(eval_houses), "episodes": episodes,
              "success_rate": round(result.success_rate, 6), "per_house": per_house,
              **{k: round(result.mean(k), 6) for k in ("spl", "navigation_error_m", "oracle_success")},
              "spl_per_house": spl_per_house(result, eval_houses),
              **rounded_json(result.dialog_summary()), "frames": policy.frames,
              "commit": commit or source_commit()}  # fmt: skip
    atomic_write_text(run_dir / UNSEEN_FILE, json.dumps(record, indent=1) + "\n")
    return record


def spl_per_house(result: Any, names: Sequence[str]) -> dict[str, float | None]:
    """The mean SPL of an `EvalResult`'s episodes in each house (None for one without)."""
    house = result.house if result.house is not None else np.zeros(len(result.success), dtype=np.int64)
    spl = result.navigation["spl"]
    return {h: round(float(spl[house == i].mean()), 6) if (house == i).any() else None
            for i, h in enumerate(names)}  # fmt: skip


def rounded_json(values: dict[str, float]) -> dict[str, float | None]:
    """Values rounded for JSON, NaN as None."""
    return {k: round(v, 6) if v == v else None for k, v in values.items()}


def read_spec(path: Path) -> dict[str, Any] | None:
    """The experiment.json of a grid or tree, or None if it is not a cross-house one."""
    file = path / EXPERIMENT_FILE
    if not file.is_file():
        return None
    data = read_json(file, SMALL_JSON_LIMIT, "experiment record")
    return data if isinstance(data, dict) and data.get("experiment") == EXPERIMENT else None
