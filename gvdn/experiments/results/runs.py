"""Run directories as data: each run's metrics.csv, its method, house, seed and world.

Three layouts are read, all by `load_run_set`:

* a grid (``gvdn reproduce --out DIR``): ``DIR/<method>__<house>__<seed>/`` beside
  ``DIR/reproduce.json``;
* a results tree of one world, the first edition's layout: ``TREE/runs/<run>/`` and
  ``TREE/reproduce.json``;
* a results tree by world: ``TREE/runs/<world>/<run>/`` with ``TREE/runs/<world>/reproduce.json``
  (each world folder is a grid's evidence, see `gvdn.experiments.evidence`); a
  ``TREE/reproduce.json`` there is reported as not tied to a world.

A run's world comes from its config.toml (`world_of_config`); in a world folder it must agree
with the folder's name, so a run filed under the wrong world is an error, not a wrong table.
"""

from __future__ import annotations

import logging
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError, DataError
from gvdn.experiments.layout import CONFIG_FILE, DIALOGS_FILE, METRICS_FILE
from gvdn.experiments.methods import is_method, method_order, method_spec
from gvdn.experiments.results.worlds import UNRECORDED_WORLD, World, world_of_config
from gvdn.experiments.storage import read_csv
from gvdn.world.files import CONFIG_LIMIT, SMALL_JSON_LIMIT, read_json, read_text
from gvdn.world.loaders import HOUSE_SCANS

log = logging.getLogger(__name__)

REPORT_FILE = "RESULTS.md"
REPRODUCE_FILE = "reproduce.json"
RUNS_DIR = "runs"
PAPER_HOUSES = tuple(HOUSE_SCANS)
"""house-I, house-II (`gvdn.world.loaders.HOUSE_SCANS`)"""
RANDOM_SUCCESS = {"house-I": 0.067, "house-II": 0.042}
"""a uniformly random policy's success rate (docs/design.md §7: MatterSim transitions, noise on,
1000 episodes)"""


@dataclass
class RunRecord:
    """One run's metrics.csv as float arrays ('' read as NaN), with what identifies it."""

    method: str
    house: str
    seed: int
    path: Path
    data: dict[str, NDArray[np.float64]]
    world: World = UNRECORDED_WORLD

    @property
    def frames(self) -> NDArray[np.float64]:
        """Training frames of each evaluation."""
        return self.data["frames"]

    def has(self, name: str) -> bool:
        """Whether metrics.csv has the column (older runs lack newer ones)."""
        return name in self.data

    def column(self, name: str) -> NDArray[np.float64]:
        """A metric column (ConfigError if the file lacks it)."""
        if name not in self.data:
            raise ConfigError(f"{self.path}: metrics.csv has no column {name!r}")
        return self.data[name]

    def dialogs(self) -> dict[str, Any] | None:
        """The run's dialogs.json (None when it has none)."""
        path = self.path / DIALOGS_FILE
        if not path.is_file():
            return None
        return read_json(path, SMALL_JSON_LIMIT, "dialog record")


@dataclass
class RunSet:
    """Runs of one or more worlds and the ``gvdn reproduce`` invocations that made them."""

    runs: list[RunRecord]
    invocations: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """world name → its invocations (key ``""``: a grid's, when it holds several worlds)"""
    by_world: bool = False
    """whether the runs sit in world folders (then figures go to one folder per world too)"""

    @property
    def worlds(self) -> list[World]:
        """The worlds present, line-of-sight first."""
        return sorted({r.world for r in self.runs}, key=World.sort_key)

    def of(self, world: World) -> list[RunRecord]:
        """The runs of one world; a variant world's include its base world's runs of the
        methods it did not rerun (`gvdn.experiments.results.worlds`)."""
        own = [r for r in self.runs if r.world == world]
        if not world.variant:
            return own
        rerun = {r.method for r in own}
        return own + [r for r in self.runs if r.world == world.base and r.method not in rerun]

    def borrowed(self, world: World) -> list[RunRecord]:
        """The runs a variant world takes from its base world (none for another world)."""
        return [r for r in self.of(world) if r.world != world]

    @property
    def figures_by_world(self) -> bool:
        """One figure folder per world: with world folders or with several worlds."""
        return self.by_world or len(self.worlds) > 1

    def merged(self, other: RunSet) -> RunSet:
        """Both sets in one (a run directory may appear once per world)."""
        runs = self.runs + other.runs
        seen: set[tuple[str, str]] = set()
        for r in runs:
            key = (r.world.name, r.path.name)
            if key in seen:
                raise ConfigError(f"run {r.path.name} of world {r.world.name} is given twice")
            seen.add(key)
        invocations = {k: list(v) for k, v in self.invocations.items()}
        for k, v in other.invocations.items():
            invocations.setdefault(k, []).extend(v)
        return RunSet(runs, invocations, self.by_world or other.by_world)


def runs_root(path: Path) -> Path:
    """The folder holding the run (or world) directories: ``path/runs`` of a tree, else path."""
    return path / RUNS_DIR if (path / RUNS_DIR).is_dir() else path


def load_run_set(path: str | Path) -> RunSet:
    """Every run under a grid, a results tree or a tree's ``runs/`` folder (see the module)."""
    path = Path(path)
    if not path.is_dir():
        raise ConfigError(f"{path}: no such directory")
    root = runs_root(path)
    flat = sorted(p for p in root.iterdir() if (p / METRICS_FILE).is_file())
    folders = sorted(
        p
        for p in root.iterdir()
        if p.is_dir() and not (p / METRICS_FILE).is_file() and _holds_runs(p)
    )
    if flat and folders:
        raise ConfigError(
            f"{root} holds both run directories ({flat[0].name}) and world folders "
            f"({folders[0].name}); keep one layout"
        )
    if folders:
        runs, invocations = [], {}
        for folder in folders:
            world = World.from_name(folder.name)
            found = [r for r in map(_load_run, _run_dirs(folder)) if r is not None]
            for r in found:
                if not (r.path / CONFIG_FILE).is_file():
                    r.world = world
                elif r.world.name != world.name:  # by name: a folder name is lossy
                    raise ConfigError(  # (features scene:no-appearance → scene-no-appearance)
                        f"{r.path}: its config.toml is world {r.world.name}, but it is "
                        f"filed under {folder.name}"
                    )
            runs += found
            invocations[world.name] = read_invocations(folder)
        general = read_invocations(path)
        if general:  # a tree's own reproduce.json, beside its world folders
            invocations[""] = general
        return RunSet(runs, invocations, by_world=True)
    runs = [r for r in map(_load_run, flat) if r is not None]
    worlds = {r.world.name for r in runs}
    key = worlds.pop() if len(worlds) == 1 else ""
    return RunSet(runs, {key: read_invocations(path)})


def load_runs(path: str | Path) -> list[RunRecord]:
    """The runs of `load_run_set`, all worlds together."""
    return load_run_set(path).runs


def _holds_runs(folder: Path) -> bool:
    return any((p / METRICS_FILE).is_file() for p in folder.iterdir() if p.is_dir())


def _run_dirs(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if (p / METRICS_FILE).is_file())


def _load_run(run_dir: Path) -> RunRecord | None:
    config = _read_config(run_dir)
    ident = _identify(run_dir, config)
    if ident is None:
        log.warning("%s: cannot tell its method, house and seed; skipped", run_dir)
        return None
    rows = read_csv(run_dir / METRICS_FILE)
    if not rows:
        return None
    data = {k: np.array([_number(r[k]) for r in rows]) for k in rows[0] if k is not None}
    if "frames" not in data or "success_rate" not in data:
        raise ConfigError(f"{run_dir / METRICS_FILE}: needs the columns frames and success_rate")
    world = world_of_config(config) if config is not None else UNRECORDED_WORLD
    return RunRecord(*ident, run_dir, data, world)


def _number(text: str | None) -> float:
    if text in ("", None):
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"metrics.csv: {text!r} is not a number") from None


def _read_config(run_dir: Path) -> dict[str, Any] | None:
    path = run_dir / CONFIG_FILE
    if not path.is_file():
        return None
    try:
        return tomllib.loads(read_text(path, CONFIG_LIMIT, "TOML config"))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not TOML ({e})") from None


def _identify(run_dir: Path, config: dict[str, Any] | None) -> tuple[str, str, int] | None:
    """(method, house, seed) from the directory name ``m__h__s``, else from config.toml."""
    parts = run_dir.name.split("__")
    if len(parts) == 3 and is_method(parts[0]) and parts[2].lstrip("-").isdigit():
        return parts[0], parts[1], int(parts[2])
    if config is not None and is_method(str(config.get("method"))):
        return config["method"], str(config.get("house", "?")), int(config.get("seed", 0))
    return None


def read_invocations(folder: Path) -> list[dict[str, Any]]:
    """The ``gvdn reproduce`` invocations recorded in ``folder/reproduce.json`` (empty if none)."""
    path = folder / REPRODUCE_FILE
    if not path.is_file():
        return []
    try:
        return list(read_json(path, SMALL_JSON_LIMIT, "reproduce record").get("invocations", []))
    except (DataError, AttributeError):
        log.warning("%s: not a reproduce record; ignored", path)
        return []


def group(records: Sequence[RunRecord]) -> dict[tuple[str, str], list[RunRecord]]:
    """Runs by (method, house), seeds sorted."""
    out: dict[tuple[str, str], list[RunRecord]] = {}
    for r in sorted(records, key=lambda r: r.seed):
        out.setdefault((r.method, r.house), []).append(r)
    return out


def houses_of(records: Sequence[RunRecord]) -> list[str]:
    """The houses present: house-I, house-II first, then the others by name."""
    names = {r.house for r in records}
    return [h for h in PAPER_HOUSES if h in names] + sorted(names - set(PAPER_HOUSES))


def methods_of(records: Sequence[RunRecord]) -> list[str]:
    """The methods present, in the paper's order."""
    names = {r.method for r in records}
    return method_order(names)


def label(method: str) -> str:
    """The paper's name of a method."""
    return method_spec(method).label if is_method(method) else method
