"""The ablation table of docs/experiments.md ("Across houses on R2R's split") from published
cross-house trees: one row per (condition, method), the scripted baselines last, every unseen
figure on the trees' unseen houses (their unseen.json and baselines.json alone); the scripts
are the last tree's.

    python benchmarks/r2r_ablation_table.py docs/results/cross-house-8-on-r2r docs/results/cross-house-r2r
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gvdn.benchmark.baselines import REFERENCES
from gvdn.reporting.cross_house_report import _interval
from gvdn.reporting.curves import final_value
from gvdn.reporting.runs import label, load_run_set
from gvdn.world.house_sets import expand_houses


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trees", nargs="+", type=Path)
    args = parser.parse_args()
    print("| row | train houses | frames | seeds (unseen) | seen SR | unseen SR | unseen SPL | dialogs / episode | dialog success | misled | turns / dialog |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    baselines = None
    for tree in args.trees:
        spec = json.loads((tree / "experiment.json").read_text())
        n_train = len([h for part in spec["train_houses"] for h in expand_houses(part)])
        runs = load_run_set(tree).runs
        cells: dict[tuple[str, str], list] = {}
        for r in sorted(runs, key=lambda r: r.seed):
            cells.setdefault((r.condition.name, r.method), []).append(r)
        for (condition, method), recs in cells.items():
            # a seed whose weights were never published has no unseen figure (docs/design.md §17)
            unseen = [json.loads((r.path / "unseen.json").read_text()) for r in recs if (r.path / "unseen.json").is_file()]

            def values(key: str) -> list[float]:
                return [v for u in unseen if (v := u.get(key)) is not None]

            frames = int(recs[0].frames[-1])
            print(f"| {label(method)} (`{condition}`) | {n_train} | {frames:,} | {len(recs)} ({len(unseen)}) | "
                  f"{_interval([final_value(r) for r in recs])} | "
                  f"{_interval(values('success_rate'))} | {_interval(values('spl'), 2)} | "
                  f"{_interval(values('dialogs_per_episode'), 1, rate=False)} | {_interval(values('dialog_success'))} | "
                  f"{_interval(values('misled_share'))} | {_interval(values('turns_per_dialog'), 1, rate=False)} |")
        if (tree / "baselines.json").is_file():
            baselines = json.loads((tree / "baselines.json").read_text())
    for name, entry in (baselines or {}).get("baselines", {}).items():
        u = entry["unseen"]

        def of(key: str) -> list[float]:
            return [v for s in u if (v := s.get(key)) is not None]

        row = f"upper reference (reads the truth): {name}" if name in REFERENCES else f"script: {name}"
        print(f"| {row} | — | — | {len(u)} ({len(u)}) | {_interval([s['success_rate'] for s in entry['seen']])} | "
              f"{_interval(of('success_rate'))} | {_interval(of('spl'), 2)} | {_interval(of('dialogs_per_episode'), 1, rate=False)} | "
              f"{_interval(of('dialog_success'))} | {_interval(of('misled_share'))} | {_interval(of('turns_per_dialog'), 1, rate=False)} |")


if __name__ == "__main__":
    main()
