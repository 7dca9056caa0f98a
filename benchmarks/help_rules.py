"""The visible judgements of a dialog's help, measured with the ask-new-viewpoint script
(docs/design.md §17): SR, SPL and the dialog counts on a set's committed episodes.

    python benchmarks/help_rules.py [--house r2r-val-unseen] [--seeds 3]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from gvdn.benchmark.baselines import score_baseline
from gvdn.dialog.visible import HELP_RULES
from gvdn.experiments.config import ExperimentConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--house", default="r2r-val-unseen")
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    base = ExperimentConfig()
    rows = [("oracle (ask-new-viewpoint-oracle)", "ask-new-viewpoint-oracle", base)]
    rows += [(rule, "ask-new-viewpoint", replace(base, trigger=replace(base.trigger, help=rule))) for rule in HELP_RULES]
    print("| judgement | SR | SPL | dialogs / episode | dialog success | misled |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, name, config in rows:
        r = score_baseline(name, args.house, seeds=range(args.seeds), config=config)
        d = r.dialog_summary()
        print(f"| {label} | {100 * r.success_rate:.1f} % | {r.mean('spl'):.3f} | {d['dialogs_per_episode']:.2f} "
              f"| {100 * d['dialog_success']:.0f} % | {100 * d['misled_share']:.0f} % |")
    r = score_baseline("ask-new-viewpoint", args.house, seeds=range(args.seeds), again=False)
    print(f"| none: once per viewpoint | {100 * r.success_rate:.1f} % | {r.mean('spl'):.3f} | "
          f"{r.dialog_summary()['dialogs_per_episode']:.2f} | | |")


if __name__ == "__main__":
    main()
