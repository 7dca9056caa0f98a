"""Which half of a GVDN variant falls short of the script: its central agent or its dialog.

The runs of one seed group (GVDN-A+memory trained across houses, docs/experiments.md) are
scored on ``r2r-val-unseen``'s committed episodes with each of their two halves swapped for
the ``ask-new-viewpoint`` script's (docs/benchmark.md): the learned central agent with the
script's rule dialog or the best possible dialog (`gvdn.dialog.ceiling`), and the script's
central policy (ask wherever no dialog has failed yet, else a forward-biased random move)
with the learned dialog. Every cell plays the same episodes with the runs' dialog vocabulary,
seeds as the runs' (the script's moves seeded 0..n-1, as `gvdn evaluate --baseline`).
``--houses HOUSE`` scores runs of one house instead on a fresh set of ``--episodes`` episodes
of it (``eval_seed + 1``, as `Policy.evaluate`), and ``--operator`` plays every cell with the
simulated or the person-like operator (TC-Bot's noise on, as ``gvdn evaluate --operator``).
``--vocabulary objects|reverie`` plays the cells without the learned dialog (the rule and the
best possible dialog) with that vocabulary instead of the runs': what any dialog of it could
reach where the learned central agent asks (the learned dialog's cells keep the runs' own, the
one its network speaks).

    python benchmarks/dialog_swap.py RUN_DIR... [--houses r2r-val-unseen|HOUSE] [--episodes N]
        [--operator simulated|person] [--vocabulary objects|reverie] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.scripted import FORWARD_MOVES, RandomMoves
from gvdn.benchmark import SET_SPLITS, set_episodes
from gvdn.cli.common import operator_overrides
from gvdn.dialog.ceiling import best_informs
from gvdn.dialog.vocabulary import RULES as VOCABULARY_RULES
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.experiments.evaluation import evaluation_set, run_episodes, world_episodes
from gvdn.experiments.houses import build_world
from gvdn.experiments.policies import load_policy_group
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit
from gvdn.world.house_sets import expand_houses

SET = "r2r-val-unseen"


def summary(result: Any, n_seeds: int) -> dict[str, Any]:
    """Per seed: SR, SPL and the dialog figures; and their means."""
    seeds = []
    for i in range(n_seeds):
        r = result.seed(i, n_seeds)
        d = r.dialog_summary()
        seeds.append({"success_rate": round(r.success_rate, 4), "spl": round(r.mean("spl"), 4),
                      **{k: round(d[k], 4) for k in ("dialogs_per_episode", "dialog_success", "misled_share",
                                                     "turns_per_dialog", "repeated_share")}})  # fmt: skip
    mean = {k: round(sum(s[k] for s in seeds) / n_seeds, 4) for k in seeds[0]}
    return {"mean": mean, "seeds": seeds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--houses", default=SET, help=f"a house set with committed episodes (default {SET}) or one house")
    parser.add_argument("--episodes", type=int, default=500, help="episodes of a single house (default 500)")
    parser.add_argument("--operator", choices=("simulated", "person"))
    parser.add_argument("--vocabulary", choices=VOCABULARY_RULES,
                        help="the rule and best dialogs' vocabulary (default: the runs')")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    policy = load_policy_group(args.runs)
    config, n = policy.config, policy.n_seeds
    config = replace(config, operator=replace(config.operator, **operator_overrides(args)))
    world = build_world(config, expand_houses(args.houses))
    if args.houses in SET_SPLITS:  # a named set's committed episode files
        episodes = world_episodes(world, set_episodes(args.houses))
    else:
        episodes = evaluation_set(world, config.eval_seed + 1, args.episodes)
    houses, vocabulary, perception = list(world.houses), policy.vocabulary, config.task.perception
    said = dialog_vocabulary(houses, args.vocabulary) if args.vocabulary else vocabulary

    def ceiling(house: Any, v: int) -> list[str]:
        return best_informs(house, v, perception, said) or []

    rule = RuleDialogAgent(houses, n, config.rule_dialog, vocabulary=said, perception=perception)
    best = RuleDialogAgent(houses, n, config.rule_dialog, visible=ceiling, vocabulary=said, perception=perception)
    script = replace(config, method="nav-rbd-a2c", trigger=replace(config.trigger, again_after_help=True))
    cells = {
        "learned central, learned dialog": (config, policy.central, policy.dialog_agent, vocabulary),
        "learned central, rule dialog": (config, policy.central, rule, said),
        "learned central, best dialog": (config, policy.central, best, said),
        "script central, learned dialog": (script, RandomMoves(range(n), FORWARD_MOVES), policy.dialog_agent, vocabulary),
        "script central, rule dialog": (script, RandomMoves(range(n), FORWARD_MOVES), rule, said),
    }
    out: dict[str, Any] = {"runs": [str(r) for r in args.runs], "houses": args.houses, "method": config.method,
                           "operator": config.operator.mode, "slot_error": config.operator.slot_error,
                           "vocabulary": args.vocabulary or config.operator.vocabulary,
                           "commit": source_commit(), "cells": {}}  # fmt: skip
    for name, (c, central, dialog, words) in cells.items():
        result = run_episodes(world, c, central, dialog, episodes, n_seeds=n, vocabulary=words)
        out["cells"][name] = summary(result, n)
        m = out["cells"][name]["mean"]
        print(f"{name}: SR {m['success_rate']:.3f}, SPL {m['spl']:.3f}, dialogs/episode "
              f"{m['dialogs_per_episode']:.2f}, dialog success {m['dialog_success']:.3f}, misled "
              f"{m['misled_share']:.3f}, turns {m['turns_per_dialog']:.2f}, repeated {m['repeated_share']:.3f}", flush=True)  # fmt: skip
    if args.out:
        atomic_write_text(args.out, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
