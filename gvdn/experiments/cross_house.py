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
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from gvdn.errors import ConfigError
from gvdn.experiments.config import build_config, read_toml
from gvdn.experiments.methods import METHODS, is_method, method_order, method_spec
from gvdn.experiments.policies import load_policy
from gvdn.experiments.results.conditions import Condition
from gvdn.experiments.results.curves import FINAL_EVALS, final_value
from gvdn.experiments.results.markdown import invocation_line, training_seconds
from gvdn.experiments.results.runs import label, load_run_set
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.world.files import SMALL_JSON_LIMIT, read_json
from gvdn.world.house_sets import expand_houses

EXPERIMENT = "cross-house"
EXPERIMENT_FILE = "experiment.json"
"""what a grid or tree of this experiment holds beside its runs (its spec)"""
UNSEEN_FILE = "unseen.json"
BASELINES_FILE = "baselines.json"
"""the scripted baselines on the experiment's houses and episodes (`write_baselines`)"""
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
    from gvdn.benchmark import SET_SPLITS, set_episodes  # deferred: gvdn.benchmark sits above

    return set_episodes(eval_houses[0]) if len(eval_houses) == 1 and eval_houses[0] in SET_SPLITS else None


def write_unseen(run_dir: Path, eval_houses: tuple[str, ...], episodes: int) -> dict[str, Any]:
    """Evaluate a finished run on the unseen houses and write ``unseen.json``: a named set with
    committed files plays them (100 per scan), other houses ``episodes`` drawn episodes."""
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
              **_rounded(result.dialog_summary()), "frames": policy.frames, "commit": source_commit()}  # fmt: skip
    atomic_write_text(run_dir / UNSEEN_FILE, json.dumps(record, indent=1) + "\n")
    return record


def spl_per_house(result: Any, names: Sequence[str]) -> dict[str, float | None]:
    """The mean SPL of an `EvalResult`'s episodes in each house (None for one without)."""
    house = result.house if result.house is not None else np.zeros(len(result.success), dtype=np.int64)
    spl = result.navigation["spl"]
    return {h: round(float(spl[house == i].mean()), 6) if (house == i).any() else None
            for i, h in enumerate(names)}  # fmt: skip


def _rounded(values: dict[str, float]) -> dict[str, float | None]:
    """Values rounded for JSON, NaN as None."""
    return {k: round(v, 6) if v == v else None for k, v in values.items()}


def write_baselines(out: Path, spec: CrossHouseSpec, seeds: int = 3) -> dict[str, Any]:
    """Score the scripted baselines (`gvdn.benchmark.baselines`) on the experiment's houses and
    episodes and write ``baselines.json``: seen = the train houses' evaluation set (what the
    runs' final seen success is measured on), unseen = the unseen houses' episodes (a named
    set's committed files, else the runs' drawn unseen episodes), with the runs' config."""
    from gvdn.benchmark.baselines import (  # deferred: gvdn.benchmark sits above
        BASELINES,
        score_baseline,
    )

    config = build_config(spec.config or None, eval_episodes=spec.eval_episodes)
    record: dict[str, Any] = {"seeds": seeds, "baselines": {}}
    for name in BASELINES:
        entry = {}
        for side, houses, n in (("seen", spec.train_houses, spec.eval_episodes),
                                ("unseen", spec.eval_houses, spec.unseen_episodes)):  # fmt: skip
            field = ",".join(houses)
            files = side == "unseen" and eval_episodes(houses) is not None
            result = score_baseline(name, field, seeds=range(seeds), episodes=None if files else n, config=config)
            names = expand_houses(field)
            entry[side] = [{"success_rate": round(r.success_rate, 6), "spl": round(r.mean("spl"), 6),
                            "per_house": {h: None if v is None else round(v, 6)
                                          for h, v in r.per_house(names).items()},
                            "spl_per_house": spl_per_house(r, names), **_rounded(r.dialog_summary())}
                           for r in (result.seed(i, seeds) for i in range(seeds))]  # fmt: skip
        record["baselines"][name] = entry
    atomic_write_text(out / BASELINES_FILE, json.dumps(record, indent=1) + "\n")
    return record


# -- the report -----------------------------------------------------------------------------


def _interval(values: list[float], digits: int | None = None, rate: bool = True) -> str:
    """``52 % [44, 60]`` (or with ``digits``, ``0.52 [0.44, 0.60]``): the mean over seeds with
    a 95 % Student-t interval, clipped to [0, 1] for a ``rate`` (else at 0); — without values."""
    if not values:
        return "—"
    mean = float(np.mean(values))

    def show(x: float) -> str:
        return f"{x * 100:.0f}" if digits is None else f"{x:.{digits}f}"

    unit = " %" if digits is None else ""
    if len(values) < 2:
        return f"{show(mean)}{unit}"
    half = float(stats.t.ppf(0.975, len(values) - 1)) * float(np.std(values, ddof=1)) / math.sqrt(len(values))
    high = min(1.0, mean + half) if rate else mean + half
    return f"{show(mean)}{unit} [{show(max(0.0, mean - half))}, {show(high)}]"


def render(runs_dir: Path, spec: dict[str, Any], invocations: list[dict[str, Any]]) -> str:
    """RESULTS.md of a cross-house grid or tree: success (SR) and SPL on the seen and the unseen
    houses per method, with intervals, for each condition (features) its runs were trained in."""
    run_set = load_run_set(runs_dir)
    if not run_set.runs:
        raise ConfigError(f"{runs_dir}: no runs with a metrics.csv to report on")
    conditions = sorted({r.condition for r in run_set.runs}, key=Condition.sort_key)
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
        f"- {_frames_text(run_set.runs, conditions)} frames per run; seen = mean of the last "
        f"{FINAL_EVALS} evaluations on the training houses ({spec['eval_episodes']} episodes "
        f"each); unseen = over {spec['unseen_episodes']} episodes on the unseen houses, greedy, "
        "noise on; SR = success rate, SPL = success weighted by path length "
        "(docs/navigation.md §9; — for runs trained before it was recorded)",
        f"- conditions (features): {', '.join(f'`{cond.name}`' for cond in conditions)}",
    ]
    train_s, processes = training_seconds(run_set.runs)
    lines.append(f"- training wall time: {train_s / 3600:.2f} h summed over {processes} training "
                 "processes (metrics' wall_seconds; the runs of a seed group share one clock)")  # fmt: skip
    lines += [invocation_line(inv) for inv in invocations]
    baselines = (_read_json(runs_dir / BASELINES_FILE, "baselines record")  # a grid's, or a tree's
                 or _read_json(runs_dir.parent / BASELINES_FILE, "baselines record"))
    for condition in conditions:
        records = [r for r in run_set.runs if r.condition == condition]
        lines += _condition_section(condition, records, spec, len(conditions) > 1, baselines)
    return "\n".join(lines) + "\n"


def _seen_dialogs(record: Any) -> dict[str, float]:
    """A run's training dialogs over its last evaluation windows: the share that succeeded and
    misled, turns per dialog (NaN when its metrics.csv lacks the columns or it never talked)."""
    def total(column: str) -> float:
        return float(np.nansum(record.column(column)[-FINAL_EVALS:])) if record.has(column) else float("nan")

    dialogs = total("dialogs_in_window")
    if not dialogs or dialogs != dialogs:
        return {}
    turns = record.column("mean_dialog_turns")[-FINAL_EVALS:] if record.has("mean_dialog_turns") else None
    weights = record.column("dialogs_in_window")[-FINAL_EVALS:]
    return {"dialog_success": total("successful_dialogs_in_window") / dialogs,
            "misled_share": total("misled_dialogs_in_window") / dialogs,
            "turns_per_dialog": float(np.nansum(turns * weights) / dialogs) if turns is not None else float("nan")}  # fmt: skip


def _frames_text(runs: list[Any], conditions: list[Any]) -> str:
    """The frames the runs trained: one figure, or one per condition (``1,000,000
    (ask-again), …``)."""
    per_condition = {
        cond: sorted({int(r.frames[-1]) for r in runs if r.condition == cond and len(r.frames)})
        for cond in conditions
    }
    figures = {f for v in per_condition.values() for f in v}
    if len(figures) <= 1:
        return f"{next(iter(figures), 0):,}"
    return "; ".join(f"{'/'.join(f'{f:,}' for f in v)} (`{cond.name}`)"
                     for cond, v in per_condition.items())  # fmt: skip


def _condition_section(condition: Any, records: list[Any], spec: dict[str, Any], titled: bool,
                       baselines: dict[str, Any] | None = None) -> list[str]:  # fmt: skip
    """The tables of one condition: SR and SPL seen and unseen per method and scripted baseline
    (``baselines.json``: the same houses and episodes), the dialogs on the unseen houses, then
    SR and SPL per unseen house."""
    by_method: dict[str, list[Any]] = {}
    for r in sorted(records, key=lambda r: r.seed):
        by_method.setdefault(r.method, []).append(r)
    head = f" ({condition.title})" if titled else ""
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
    dialog_rows = []
    for method in method_order(by_method):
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
        if any("dialog_success" in u for u in unseen_records) and method_spec(method).dialog != "none":
            dialog_rows.append((label(method), unseen_records, [_seen_dialogs(r) for r in recs]))
        houses = unseen_records[0].get("houses", spec["eval_houses"]) if unseen_records else spec["eval_houses"]
        for h in houses:
            values = [v for u in unseen_records if (v := u["per_house"].get(h)) is not None]
            spls = [v for u in unseen_records if (v := u.get("spl_per_house", {}).get(h)) is not None]
            per_house_rows.append((method, h, values, spls))
    for name, entry in (baselines or {}).get("baselines", {}).items():
        seen, unseen = entry["seen"], entry["unseen"]
        drop = (np.mean([s["success_rate"] for s in seen]) - np.mean([u["success_rate"] for u in unseen])) * 100
        lines.append(f"| script: {name} | {len(seen)} | {_interval([s['success_rate'] for s in seen])} | "
                     f"{_interval([s['spl'] for s in seen], 2)} | {_interval([u['success_rate'] for u in unseen])} | "
                     f"{_interval([u['spl'] for u in unseen], 2)} | {drop:+.0f} pts |")  # fmt: skip
        if entry["unseen"][0].get("dialogs_per_episode"):
            dialog_rows.append((f"script: {name}", unseen, seen))
        for h in unseen[0]["per_house"]:
            per_house_rows.append((f"script: {name}", h,
                                   [v for u in unseen if (v := u["per_house"][h]) is not None],
                                   [v for u in unseen if (v := u.get("spl_per_house", {}).get(h)) is not None]))  # fmt: skip
    if dialog_rows:
        lines += ["", f"## Dialogs on the unseen houses{head}", "",
                  "Dialog success: the share of dialogs after which the operator settled on the robot's room; "
                  "misled: on another room (its commands lead astray). Seen: a learned method's training "
                  "dialogs over its last 5 evaluation windows (exploring), a script's greedy dialogs on the "
                  "train houses' evaluation set.", "",
                  "| method | dialogs / episode | dialog success | misled | turns / dialog | seen: dialog success "
                  "| seen: misled | seen: turns / dialog |", "|---|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for name, recs, seen_recs in dialog_rows:
            def values(key: str, source: list[dict[str, Any]] = recs) -> list[float]:
                return [v for u in source if (v := u.get(key)) is not None and v == v]

            lines.append(f"| {name} | {_interval(values('dialogs_per_episode'), 1, rate=False)} | "
                         f"{_interval(values('dialog_success'))} | {_interval(values('misled_share'))} | "
                         f"{_interval(values('turns_per_dialog'), 1, rate=False)} | "
                         f"{_interval(values('dialog_success', seen_recs))} | {_interval(values('misled_share', seen_recs))} | "
                         f"{_interval(values('turns_per_dialog', seen_recs), 1, rate=False)} |")  # fmt: skip
    lines += ["", f"## Unseen success per house{head}", "", "| method | house | SR | SPL |",
              "|---|---|---:|---:|"]  # fmt: skip
    lines += [f"| {m if m.startswith('script: ') else label(m)} | `{h}` | {_interval(v)} | {_interval(s, 2)} |"
              for m, h, v, s in per_house_rows]  # fmt: skip
    return lines


def _read_unseen(run_dir: Path) -> dict[str, Any] | None:
    return _read_json(run_dir / UNSEEN_FILE, "unseen-houses record")


def _read_json(path: Path, what: str) -> dict[str, Any] | None:
    return read_json(path, SMALL_JSON_LIMIT, what) if path.is_file() else None


def read_spec(path: Path) -> dict[str, Any] | None:
    """The experiment.json of a grid or tree, or None if it is not a cross-house one."""
    file = path / EXPERIMENT_FILE
    if not file.is_file():
        return None
    data = read_json(file, SMALL_JSON_LIMIT, "experiment record")
    return data if isinstance(data, dict) and data.get("experiment") == EXPERIMENT else None
