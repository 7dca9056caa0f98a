"""Every published policy of a results tree on the committed benchmark episodes (docs/benchmark.md).

For each run directory holding a ``policy.pt`` under ``ROOT``: its agents (central policy greedy,
the operator's commands followed, the rule trigger or its dialog DQN) on
``gvdn/benchmark/episodes/<house>_<split>.json``, 500 episodes, exactly as
``gvdn evaluate RUN --episodes FILE --json`` plays them. Writes the summaries as JSON (atomically)
(every metric of the summary) and prints a Markdown table: success with its 95 % Wilson
interval, SPL and cost per episode.

    python benchmarks/policy_benchmark.py docs/results/policies --split test \\
        --out docs/results/policies/benchmark_test.json
    python benchmarks/policy_benchmark.py docs/results/policies --table-only \\
        --out docs/results/policies/benchmark_test.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from gvdn.benchmark import read_episodes
from gvdn.benchmark.run_policy import evaluate_run
from gvdn.experiments.policies import POLICY_FILE, load_policy
from gvdn.experiments.storage import atomic_write_text
from gvdn.provenance import source_commit

EPISODES = Path(__file__).resolve().parents[1] / "gvdn" / "benchmark" / "episodes"
METHODS = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")


def evaluate_tree(root: Path, split: str) -> list[dict[str, Any]]:
    """The benchmark summary of every policy under ``root``."""
    rows = []
    for path in sorted(root.rglob(POLICY_FILE)):
        run = path.parent
        policy = load_policy(run)
        episodes = read_episodes(EPISODES / f"{policy.config.house}_{split}.json")
        started = time.perf_counter()
        summary = evaluate_run(policy, episodes)["summary"]
        rows.append({"condition": run.parent.name, "run": run.name, "method": policy.config.method,
                     "house": episodes.house, "split": split, "frames": policy.frames,
                     "seconds": round(time.perf_counter() - started, 1), **summary})  # fmt: skip
        print(f"{run.parent.name}/{run.name}: success {summary['success']['mean']:.3f}, "
              f"SPL {summary['spl']['mean']:.3f}", flush=True)  # fmt: skip
    return rows


def condition_of(row: dict[str, Any]) -> str:
    """A row's condition (the runs' folder); rows written before the rename call it "world"."""
    return str(row["condition"] if "condition" in row else row["world"])


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per condition and method, the two houses side by side."""
    houses = sorted({r["house"] for r in rows})
    measures = ("success", "SPL", "cost")
    head = ["condition", "method"] + [f"{h} {q}" for h in houses for q in measures]
    lines = ["| " + " | ".join(head) + " |", "|---|---|" + "---:|" * (len(head) - 2)]
    by_key = {(condition_of(r), r["method"], r["house"]): r for r in rows}
    for condition in sorted({condition_of(r) for r in rows}):
        for method in (m for m in METHODS if any((condition, m, h) in by_key for h in houses)):
            cells = []
            for h in houses:
                r = by_key.get((condition, method, h))
                if r is None:
                    cells += ["—"] * 3
                    continue
                s, (low, high) = r["success"]["mean"], r["success"]["ci95"]
                cells += [f"{s:.3f} [{low:.3f}, {high:.3f}]", f"{r['spl']['mean']:.3f}",
                          f"{r['cost']['mean']:.1f}"]  # fmt: skip
            lines.append(f"| `{condition}` | {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="a results tree (or any folder of runs)")
    parser.add_argument("--split", choices=("val", "test"), default="test")
    parser.add_argument("--out", type=Path, help="write the summaries here as JSON")
    parser.add_argument("--table-only", action="store_true", help="print the table of --out")
    args = parser.parse_args()
    if args.table_only:
        if args.out is None:
            parser.error("--table-only reads --out")
        print(table(json.loads(args.out.read_text())["rows"]))
        return
    rows = evaluate_tree(args.root, args.split)
    if args.out is not None:
        atomic_write_text(args.out, json.dumps({"split": args.split, "commit": source_commit(), "rows": rows}, indent=1) + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()
