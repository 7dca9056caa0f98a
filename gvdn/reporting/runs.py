"""Run directories as data: each run's metrics.csv, its method, house, seed and condition.

Three layouts are read, all by `load_run_set`:

* a grid (``gvdn reproduce --out DIR``): ``DIR/<method>__<house>__<seed>/`` beside
  ``DIR/reproduce.json``;
* a results tree of one condition, the first edition's layout: ``TREE/runs/<run>/`` and
  ``TREE/reproduce.json``;
* a results tree by condition: ``TREE/runs/<condition>/<run>/`` with
  ``TREE/runs/<condition>/reproduce.json`` (each condition folder is a grid's evidence, see
  `gvdn.reporting.evidence`); a ``TREE/reproduce.json`` there is reported as not tied to a
  condition.

A run's condition comes from its config.toml (`condition_of_config`); in a condition folder it
must agree with the folder's name, so a run filed under the wrong condition is an error, not a
wrong table.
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

from gvdn.errors import ConfigError, DataError, FieldError
from gvdn.experiments.config import check_variant
from gvdn.experiments.layout import CONFIG_FILE, DIALOGS_FILE, METRICS_FILE
from gvdn.experiments.methods import is_method, method_order, method_spec
from gvdn.experiments.storage import read_csv
from gvdn.reporting.conditions import (
    UNRECORDED_CONDITION,
    Condition,
    condition_of_config,
)
from gvdn.world.files import CONFIG_LIMIT, SMALL_JSON_LIMIT, parse_toml, read_json, read_text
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
    condition: Condition = UNRECORDED_CONDITION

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
    """Runs of one or more conditions and the ``gvdn reproduce`` invocations that made them."""

    runs: list[RunRecord]
    invocations: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """condition name → its invocations (key ``""``: a grid's, when it holds several
    conditions)"""
    by_condition: bool = False
    """whether the runs sit in condition folders (then figures go to one folder per condition
    too)"""

    @property
    def conditions(self) -> list[Condition]:
        """The conditions present, line-of-sight first."""
        return sorted({r.condition for r in self.runs}, key=Condition.sort_key)

    def of(self, condition: Condition) -> list[RunRecord]:
        """The runs of one condition; a variant condition's include its base condition's runs of
        the methods it did not rerun (`gvdn.reporting.conditions`)."""
        own = [r for r in self.runs if r.condition == condition]
        if not condition.variant:
            return own
        rerun = {r.method for r in own}
        base = condition.base
        return own + [r for r in self.runs if r.condition == base and r.method not in rerun]

    def borrowed(self, condition: Condition) -> list[RunRecord]:
        """The runs a variant condition takes from its base condition (none for another
        condition)."""
        return [r for r in self.of(condition) if r.condition != condition]

    @property
    def figures_by_condition(self) -> bool:
        """One figure folder per condition: with condition folders or with several conditions."""
        return self.by_condition or len(self.conditions) > 1

    def merged(self, other: RunSet) -> RunSet:
        """Both sets in one (a run directory may appear once per condition)."""
        runs = self.runs + other.runs
        seen: set[tuple[str, str]] = set()
        for r in runs:
            key = (r.condition.name, r.path.name)
            if key in seen:
                raise ConfigError(
                    f"run {r.path.name} of condition {r.condition.name} is given twice"
                )
            seen.add(key)
        invocations = {k: list(v) for k, v in self.invocations.items()}
        for k, v in other.invocations.items():
            invocations.setdefault(k, []).extend(v)
        return RunSet(runs, invocations, self.by_condition or other.by_condition)


def runs_root(path: Path) -> Path:
    """The folder holding the run (or condition) directories: ``path/runs`` of a tree, else path."""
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
            f"{root} holds both run directories ({flat[0].name}) and condition folders "
            f"({folders[0].name}); keep one layout"
        )
    if folders:
        runs, invocations = [], {}
        for folder in folders:
            condition = Condition.from_name(folder.name)
            found = [r for r in map(_load_run, _run_dirs(folder)) if r is not None]
            for r in found:
                if not (r.path / CONFIG_FILE).is_file():
                    r.condition = condition
                elif r.condition.name != condition.name:  # by name: a folder name is lossy
                    raise ConfigError(  # (features scene:no-appearance → scene-no-appearance)
                        f"{r.path}: its config.toml is condition {r.condition.name}, but it is "
                        f"filed under {folder.name}"
                    )
            runs += found
            invocations[condition.name] = read_invocations(folder)
        general = read_invocations(path)
        if general:  # a tree's own reproduce.json, beside its condition folders
            invocations[""] = general
        return RunSet(runs, invocations, by_condition=True)
    runs = [r for r in map(_load_run, flat) if r is not None]
    conditions = {r.condition.name for r in runs}
    key = conditions.pop() if len(conditions) == 1 else ""
    return RunSet(runs, {key: read_invocations(path)})


def load_runs(path: str | Path) -> list[RunRecord]:
    """The runs of `load_run_set`, all conditions together."""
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
    if config is not None:  # a variant goes into folder names and the report: never raw
        try:
            check_variant(config.get("variant", ""))
        except FieldError as exc:
            raise ConfigError(f"{run_dir / CONFIG_FILE}: {exc}") from None
    condition = condition_of_config(config) if config is not None else UNRECORDED_CONDITION
    return RunRecord(*ident, run_dir, data, condition)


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
        return parse_toml(path, read_text(path, CONFIG_LIMIT, "TOML config"))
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
