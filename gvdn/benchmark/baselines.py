"""Scripted baselines of the benchmark (docs/benchmark.md, "Scripted baselines").

* ``random``: a move drawn uniformly from the five, never asks.
* ``ask-new-viewpoint``: asks at every viewpoint where no dialog has failed yet, as the robot
  can tell (`gvdn.dialog.visible`: the operator gave no commands, or a command could not be
  executed), with the rule dialog (`gvdn.dialog.rule_policy.RuleDialogPolicy`), follows the
  operator's commands, else a move drawn from [left, right, forward, forward, forward].

Two upper references read what no robot can know, and are never a baseline to beat:

* ``ask-new-viewpoint-oracle``: the same script, but a viewpoint is marked only where the
  dialog truly failed (the operator did not settle on the robot's true room): the script as
  published before docs/design.md §17 drew the information boundary.
* ``oracle-dialog``: the best possible dialog at every viewpoint
  (`gvdn.dialog.ceiling.best_informs`: what ``gvdn perception`` calls the ceiling, chosen with
  the true viewpoint), the oracle's ask-again, the same forward-biased moves: an upper
  reference for any dialog.

They are scored by the evaluation path of trained runs (`run_episodes`: the batched hierarchy
step, greedy, noise on) on the same episodes: a named set's committed files
(`gvdn.benchmark.set_episodes`) or the draw of a run's evaluation set. Their dialog vocabulary
is the union of the scored houses' categories (a script has nothing to learn the words from).
`write_baselines` scores them on a cross-house experiment's houses and episodes
(``baselines.json``, the scripted rows of its report).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.scripted import FORWARD_MOVES, UNIFORM_MOVES, RandomMoves
from gvdn.benchmark import SET_SPLITS, set_episodes
from gvdn.dialog.ceiling import best_informs
from gvdn.dialog.visible import ORACLE
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, build_config
from gvdn.experiments.cross_house import (
    BASELINES_FILE,
    CrossHouseSpec,
    eval_episodes,
    rounded_json,
    spl_per_house,
)
from gvdn.experiments.evaluation import evaluation_set, run_episodes, world_episodes
from gvdn.experiments.houses import build_world
from gvdn.experiments.storage import atomic_write_text
from gvdn.world.house_sets import expand_houses


@dataclass(frozen=True)
class Baseline:
    """A scripted policy: its moves, whether and how it asks."""

    name: str
    moves: tuple[int, ...]
    dialog: str
    """``none``, ``script`` (the rule dialog) or ``ceiling`` (the best dialog there)"""
    again: bool
    """ask again where a dialog helped (only a failed dialog marks a viewpoint)"""
    description: str
    oracle: bool = False
    """an upper reference that reads the truth (the dialog's true success): never a baseline"""


def _baselines() -> dict[str, Baseline]:
    return {b.name: b for b in (
        Baseline("random", UNIFORM_MOVES, "none", False, "uniform moves, never asks"),
        Baseline("ask-new-viewpoint", FORWARD_MOVES, "script", True,
                 "asks wherever no dialog has visibly failed yet (rule dialog), else a forward-biased random move"),
        Baseline("ask-new-viewpoint-oracle", FORWARD_MOVES, "script", True,
                 "upper reference: the same, but only a dialog that truly failed marks a viewpoint", oracle=True),
        Baseline("oracle-dialog", FORWARD_MOVES, "ceiling", True,
                 "upper reference: asks with the best possible dialog wherever no dialog has truly failed yet, "
                 "else a forward-biased random move", oracle=True),
    )}  # fmt: skip


BASELINES: tuple[str, ...] = ("random", "ask-new-viewpoint", "ask-new-viewpoint-oracle", "oracle-dialog")
"""every scripted policy scored beside the runs; those of `REFERENCES` read the truth"""
REFERENCES: tuple[str, ...] = ("ask-new-viewpoint-oracle", "oracle-dialog")
"""the upper references: they read what no robot can know (docs/design.md §17)"""


def baseline(name: str) -> Baseline:
    """A baseline by name; an unknown one is an error listing them."""
    table = _baselines()
    if name not in table:
        raise ConfigError(f"unknown baseline {name!r}: use {', '.join(BASELINES)}")
    return table[name]


def score_baseline(
    name: str,
    houses: str | Sequence[str],
    *,
    seeds: Sequence[int] = (0, 1, 2),
    episodes: int | None = None,
    config: Any = None,
    recorder: Any = None,
    again: bool | None = None,
) -> Any:
    """The `EvalResult` of a baseline on ``houses`` (a ``house`` field: names joined by commas,
    set names allowed), every seed on the same episodes (rows seed-major).

    Episodes: a named set with committed files (``r2r-val-unseen``, ``r2r-test``) alone plays
    its files; otherwise ``episodes`` (default the config's ``eval_episodes``) are drawn as a
    run's evaluation set is (`evaluation_set`, the config's ``eval_seed``), so a baseline
    scored with a run's config plays that run's episodes. ``config``: an `ExperimentConfig`
    whose task, rewards, operator and noise the baseline plays with (default: the defaults);
    ``recorder``: `run_episodes`'s, watching every step; ``again``: whether the script asks
    again where a dialog helped (default the baseline's own rule).
    """
    spec = baseline(name)
    field = houses if isinstance(houses, str) else ",".join(houses)
    base = config or ExperimentConfig()
    method = "nav-a2c" if spec.dialog == "none" else "nav-rbd-a2c"  # the vehicle of the dialog kind
    config = replace(base, method=method, house=field,
                     trigger=replace(base.trigger, again_after_help=spec.again if again is None else again))  # fmt: skip
    names = expand_houses(field)
    world = build_world(config, names)
    if field in SET_SPLITS and episodes is None:
        chosen = world_episodes(world, set_episodes(field))
    else:
        chosen = evaluation_set(world, config.eval_seed, episodes or config.eval_episodes)
    vocabulary = dialog_vocabulary(world.houses, config.operator.vocabulary)
    dialog = None
    if spec.dialog != "none":
        visible = None
        if spec.dialog == "ceiling":
            def visible(house: Any, v: int) -> list[str]:
                return best_informs(house, v, config.task.perception, vocabulary) or []

        dialog = RuleDialogAgent(list(world.houses), len(seeds), config.rule_dialog, visible=visible,
                                 vocabulary=vocabulary, perception=config.task.perception)  # fmt: skip
    central = RandomMoves(list(seeds), spec.moves)
    return run_episodes(world, config, central, dialog, chosen, n_seeds=len(seeds), vocabulary=vocabulary,
                        help_rule=ORACLE if spec.oracle else None, recorder=recorder)


def baseline_record(result: Any, n_seeds: int, houses: Sequence[str]) -> dict[str, Any]:
    """Per seed: SR, SPL, the dialog counts; overall and per house (for reports and JSON)."""
    out = []
    for i in range(n_seeds):
        r = result.seed(i, n_seeds)
        out.append({"success_rate": round(r.success_rate, 6), "spl": round(r.mean("spl"), 6),
                    "per_house": {h: None if v is None else round(v, 6) for h, v in r.per_house(list(houses)).items()},
                    **{k: round(v, 6) for k, v in r.dialog_summary().items()}})  # fmt: skip
    return {"episodes": len(result.success) // n_seeds, "seeds": out}


def write_baselines(out: Path, spec: CrossHouseSpec, seeds: int = 3) -> dict[str, Any]:
    """Score the scripted baselines on the houses and episodes of a cross-house experiment
    (`gvdn.experiments.cross_house`) and write ``baselines.json``: seen = the train houses'
    evaluation set (what the runs' final seen success is measured on), unseen = the unseen
    houses' episodes (a named set's committed files, else the runs' drawn unseen episodes),
    with the runs' config."""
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
                            "spl_per_house": spl_per_house(r, names), **rounded_json(r.dialog_summary())}
                           for r in (result.seed(i, seeds) for i in range(seeds))]  # fmt: skip
        record["baselines"][name] = entry
    atomic_write_text(out / BASELINES_FILE, json.dumps(record, indent=1) + "\n")
    return record
