"""The early-dialog goal of the TC-Bot rerun, over several early windows (issue 32, item 3).

The share of training dialogs that succeeded early in training, GVDN-D's / GVDN-A's of the
rerun (``runs/line-of-sight_scene_tcbot-dialog``) over the RBD method's in the same house
(Nav-RBD-DQN / Nav-RBD-A2C, ``runs/line-of-sight_scene``); the goal is a ratio >= 0.9. Each share
is the mean over seeds of successful / all training dialogs summed over the window's rows of
metrics.csv (``successful_dialogs_in_window``, ``dialogs_in_window``). The windows: the first
50,000 and 100,000 frames (the paper's ±100k decline window's width) and the first 10 % of
training (175,000 frames, the report's "early").

Usage: ``python benchmarks/early_dialog_ratio.py [--root docs/results] [--json]``
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from gvdn.provenance import source_commit

WINDOWS = (50_000, 100_000, 175_000)
PAIRS = (("gvdn-d", "nav-rbd-dqn"), ("gvdn-a", "nav-rbd-a2c"))


def share(folder: Path, method: str, house: str, end: int) -> float:
    """Mean over seeds of the share of training dialogs that succeeded in frames (0, end]."""
    out = []
    for path in sorted(folder.glob(f"{method}__{house}__*/metrics.csv")):
        with path.open(encoding="utf-8") as f:
            rows = [r for r in csv.DictReader(f) if 0 < float(r["frames"]) <= end]
        ok = sum(float(r["successful_dialogs_in_window"]) for r in rows)
        out.append(ok / max(1.0, sum(float(r["dialogs_in_window"]) for r in rows)))
    return float(np.mean(out))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path("docs/results"))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    runs = args.root / "runs"
    rows = []
    for ours, rbd in PAIRS:
        for house in ("house-I", "house-II"):
            for end in WINDOWS:
                a = share(runs / "line-of-sight_scene_tcbot-dialog", ours, house, end)
                b = share(runs / "line-of-sight_scene", rbd, house, end)
                rows.append({"method": ours, "house": house, "frames": end, "share": round(a, 4),
                             "rbd_share": round(b, 4), "ratio": round(a / b, 4)})  # fmt: skip
    if args.json:
        print(json.dumps({"commit": source_commit(), "rows": rows}, indent=1))
        return
    print("| method | house | first frames | share | the RBD method's | ratio (goal >= 0.9) |")
    print("|---|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['method']} | {r['house']} | {r['frames']:,} | {r['share']:.1%} | {r['rbd_share']:.1%} | {r['ratio']:.2f} |")


if __name__ == "__main__":
    main()
