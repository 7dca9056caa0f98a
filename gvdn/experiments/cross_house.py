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
success on the unseen houses, overall and per house). `render` writes the report from
``metrics.csv`` (seen: the final success on the training houses' evaluation set) and
``unseen.json`` alone, so `gvdn plot` regenerates it from the committed evidence.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from gvdn.errors import ConfigError
from gvdn.experiments.methods import METHODS

EXPERIMENT = "cross-house"
EXPERIMENT_FILE = "experiment.json"
"""what a grid or tree of this experiment holds beside its runs (its spec)"""
UNSEEN_FILE = "unseen.json"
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
        unknown = [m for m in self.methods if m not in METHODS]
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
    from gvdn.experiments.config import read_toml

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
        if key in table:
            table[key] = tuple(table[key])
    spec = CrossHouseSpec(**table)
    if spec.config and not Path(spec.config).is_absolute():
        spec = replace(spec, config=str(path.parent / spec.config))
    return spec


def write_unseen(run_dir: Path, eval_houses: tuple[str, ...], episodes: int) -> dict[str, Any]:
    """Evaluate a finished run on the unseen houses and write ``unseen.json``."""
    from gvdn.experiments.runner import load_run
    from gvdn.experiments.storage import atomic_write_text
    from gvdn.provenance import source_commit

    trainer = load_run(run_dir)
    result = trainer.evaluate_on(list(eval_houses), episodes)
    per_house = {h: None if v is None else round(v, 6)
                 for h, v in result.per_house(list(eval_houses)).items()}  # fmt: skip
    house = result.house if result.house is not None else np.zeros(len(result.success), dtype=np.int64)
    spl = result.navigation["spl"]
    record = {"houses": list(eval_houses), "episodes": episodes,
              "success_rate": round(result.success_rate, 6), "per_house": per_house,
              **{k: round(result.mean(k), 6) for k in ("spl", "navigation_error_m", "oracle_success")},
              "spl_per_house": {h: round(float(spl[house == i].mean()), 6) if (house == i).any() else None
                                for i, h in enumerate(eval_houses)},
              "frames": trainer.frames, "commit": source_commit()}  # fmt: skip
    atomic_write_text(run_dir / UNSEEN_FILE, json.dumps(record, indent=1) + "\n")
    return record


# -- the report -----------------------------------------------------------------------------


def _interval(values: list[float], digits: int | None = None) -> str:
    """``52 % [44, 60]`` (or with ``digits``, ``0.52 [0.44, 0.60]``): the mean over seeds with
    a 95 % Student-t interval; — without values."""
    from scipy import stats

    if not values:
        return "—"
    mean = float(np.mean(values))

    def show(x: float) -> str:
        return f"{x * 100:.0f}" if digits is None else f"{x:.{digits}f}"

    unit = " %" if digits is None else ""
    if len(values) < 2:
        return f"{show(mean)}{unit}"
    half = float(stats.t.ppf(0.975, len(values) - 1)) * float(np.std(values, ddof=1)) / math.sqrt(len(values))
    return f"{show(mean)}{unit} [{show(max(0.0, mean - half))}, {show(min(1.0, mean + half))}]"


def render(runs_dir: Path, spec: dict[str, Any], invocations: list[dict[str, Any]]) -> str:
    """RESULTS.md of a cross-house grid or tree: success (SR) and SPL on the seen and the unseen
    houses per method, with intervals, for each world (features) its runs were trained in."""
    from gvdn.experiments.results.curves import FINAL_EVALS
    from gvdn.experiments.results.markdown import invocation_line, training_seconds
    from gvdn.experiments.results.runs import load_run_set
    from gvdn.experiments.results.worlds import World

    run_set = load_run_set(runs_dir)
    if not run_set.runs:
        raise ConfigError(f"{runs_dir}: no runs with a metrics.csv to report on")
    worlds = sorted({r.world for r in run_set.runs}, key=World.sort_key)
    lines = [
        "# Results: learning across houses",
        "",
        "Generated by `gvdn reproduce --experiment cross-house` / `gvdn plot` from the runs' "
        "metrics.csv and unseen.json files alone.",
        "",
        "## Setup",
        "",
        f"- trained on {len(spec['train_houses'])} train-split scans (a house drawn per episode): "
        + ", ".join(f"`{h}`" for h in spec["train_houses"]),
        f"- tested on {len(spec['eval_houses'])} val-split scans the runs never saw: "
        + ", ".join(f"`{h}`" for h in spec["eval_houses"]),
        f"- {spec['frames']:,} frames per run; seen = mean of the last {FINAL_EVALS} "
        f"evaluations on the training houses ({spec['eval_episodes']} episodes each); unseen = "
        f"over {spec['unseen_episodes']} episodes on the unseen houses, greedy, noise on; SR = "
        "success rate, SPL = success weighted by path length (docs/navigation.md §9; — for runs "
        "trained before it was recorded)",
        f"- worlds (features): {', '.join(f'`{w.name}`' for w in worlds)}",
    ]
    train_s, processes = training_seconds(run_set.runs)
    lines.append(f"- training wall time: {train_s / 3600:.2f} h summed over {processes} training "
                 "processes (metrics' wall_seconds; the runs of a seed group share one clock)")  # fmt: skip
    lines += [invocation_line(inv) for inv in invocations]
    for world in worlds:
        lines += _world_section(world, [r for r in run_set.runs if r.world == world], spec,
                                len(worlds) > 1)  # fmt: skip
    return "\n".join(lines) + "\n"


def _world_section(world: Any, records: list[Any], spec: dict[str, Any], titled: bool) -> list[str]:
    """The tables of one world: SR and SPL seen and unseen per method, then per unseen house."""
    from gvdn.experiments.results.curves import final_value
    from gvdn.experiments.results.runs import label

    by_method: dict[str, list[Any]] = {}
    for r in sorted(records, key=lambda r: r.seed):
        by_method.setdefault(r.method, []).append(r)
    head = f" ({world.title})" if titled else ""
    lines = [
        "",
        f"## Success on seen and unseen houses{head}",
        "",
        "Each cell: mean over seeds [95 % Student-t interval over seeds].",
        "",
        "| method | seeds | seen SR | seen SPL | unseen SR | unseen SPL | SR drop |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    per_house_rows = []
    for method in [m for m in METHODS if m in by_method]:
        recs = by_method[method]
        seen = [final_value(r) for r in recs]
        seen_spl = [final_value(r, "spl") for r in recs if r.has("spl")]
        seen_spl = [v for v in seen_spl if v == v]
        unseen_records = [u for u in (_read_unseen(r.path) for r in recs) if u is not None]
        unseen = [u["success_rate"] for u in unseen_records]
        unseen_spl = [u["spl"] for u in unseen_records if "spl" in u]
        drop = f"{(np.mean(seen) - np.mean(unseen)) * 100:+.0f} pts" if unseen else "—"
        lines.append(f"| {label(method)} | {len(recs)} | {_interval(seen)} | {_interval(seen_spl, 2)} | "
                     f"{_interval(unseen)} | {_interval(unseen_spl, 2)} | {drop} |")  # fmt: skip
        for h in spec["eval_houses"]:
            values = [v for u in unseen_records if (v := u["per_house"].get(h)) is not None]
            spls = [v for u in unseen_records if (v := u.get("spl_per_house", {}).get(h)) is not None]
            per_house_rows.append((method, h, values, spls))
    lines += ["", f"## Unseen success per house{head}", "", "| method | house | SR | SPL |",
              "|---|---|---:|---:|"]  # fmt: skip
    lines += [f"| {label(m)} | `{h}` | {_interval(v)} | {_interval(s, 2)} |" for m, h, v, s in per_house_rows]
    return lines


def _read_unseen(run_dir: Path) -> dict[str, Any] | None:
    path = run_dir / UNSEEN_FILE
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def read_spec(path: Path) -> dict[str, Any] | None:
    """The experiment.json of a grid or tree, or None if it is not a cross-house one."""
    file = path / EXPERIMENT_FILE
    if not file.is_file():
        return None
    data = json.loads(file.read_text(encoding="utf-8"))
    return data if data.get("experiment") == EXPERIMENT else None
