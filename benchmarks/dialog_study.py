"""The dialog DQN alone on house-II, row by row: the table "What we tried" of docs/dialog.md §10.

Each row is a config under ``configs/dialog-study/`` (``O``: ``configs/tcbot-dialog.toml``, the
navigation loop's; ``N`` is ``configs/tcbot-dialog-alone.toml``), trained with
``gvdn dialog --train --house house-II --turns 100000 --seed S --probe-every 5000 --json`` for
seeds 0 and 1; the Stable-Baselines3 rows are ``benchmarks/bench_sb3_dialog.py``. Results are
kept as JSON in ``--out`` (a run whose JSON is there is not run again), then the table is
printed as Markdown.

Usage: ``python benchmarks/dialog_study.py --out runs/dialog-study [--rows A C L] [--table-only]``
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "configs" / "dialog-study"
ROWS = [
    ("A", "A_paper", "the paper's numbers: lr 1e-4, minibatches of 16, ≤ 20 steps per 20 dialogs (0.5 per turn), ε 1 → 0.05 over 30 %"),
    ("B", "B_paper_warm", "A + warm start (2,000 script dialogs)"),
    ("C", "C_sb3sched", "lr 1e-3, minibatches of 64, a step per 4 turns after every dialog, ε 1 → 0.05 over 10 % (SB3's)"),
    ("D", "D_sb3sched_warm", "C + warm start"),
    ("J", "J_warm_pretrain_loweps", "D with ε 0.1 → 0.01, and 2,000 minibatch steps on the warm start before the first turn"),
    ("F", "F_warm_greedy", "D, greedy (ε 0)"),
    ("L", "L_warm_greedy_seen", "F + inform_seen_only"),
    ("M", "M_warm_loweps_seen", "L with ε 0.1 → 0.01"),
    ("N", "N_warm_greedy_seen_refresh", "L + replay refresh every 500 dialogs (= configs/tcbot-dialog-alone.toml)"),
    ("O", "O_tcbot_dialog", "**configs/tcbot-dialog.toml**: N, updated every 20 dialogs with ≤ 20 steps"),
    ("SB3", "SB3", "Stable-Baselines3 2.9 DQN (`benchmarks/bench_sb3_dialog.py`)"),
    ("SB3+w", "SB3warm", "Stable-Baselines3, after the same warm start"),
]
PROBES = (5000, 20000, 50000)


def config_of(name: str) -> Path:
    return ROOT / "configs" / "tcbot-dialog.toml" if name == "O_tcbot_dialog" else STUDY / f"{name}.toml"


def run(name: str, seed: int, out: Path) -> None:
    """Train and probe one row's seed into ``out/<name>__s<seed>.json`` unless it is there."""
    target = out / f"{name}__s{seed}.json"
    if target.is_file():
        return
    if name.startswith("SB3"):
        cmd = [sys.executable, str(ROOT / "benchmarks" / "bench_sb3_dialog.py"), "--house", "house-II",
               "--turns", "100000", "--seed", str(seed)] + (["--warm-start", "2000"] if name == "SB3warm" else [])
    else:
        cmd = [sys.executable, "-m", "gvdn", "dialog", "--train", "--house", "house-II", "--turns", "100000",
               "--seed", str(seed), "--config", str(config_of(name)), "--probe-every", "5000", "--json"]
    text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    partial = target.with_suffix(".json.part")
    partial.write_text(text)
    partial.replace(target)  # a killed run leaves no half-written JSON to be taken as done


def cell(data: dict, turns: int) -> str:
    for p in data.get("probes", []):
        if p["turns"] == turns:
            return f"{p['success']} / {p['misled']}"
    return "—"


def table(out: Path, seeds: tuple[int, ...]) -> str:
    lines = ["| row | dialog DQN | seed | after 5k turns | 20k | 50k | 100k | unseen at 100k |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for key, name, text in ROWS:
        for i, seed in enumerate(seeds):
            path = out / f"{name}__s{seed}.json"
            if not path.is_file():
                continue
            d = json.loads(path.read_text())
            unseen = d.get("unseen", "—")
            lines.append(f"| {key if i == 0 else ''} | {text if i == 0 else ''} | {seed} | "
                         + " | ".join(cell(d, t) for t in PROBES)
                         + f" | **{d['success']} / {d['misled']}** | {unseen} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "dialog-study")
    parser.add_argument("--rows", nargs="+", help="row letters to run (default: every row)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--table-only", action="store_true", help="print the table of what is there")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.table_only:
        for key, name, _ in ROWS:
            if args.rows is None or key in args.rows:
                for seed in args.seeds:
                    run(name, seed, args.out)
    print(table(args.out, tuple(args.seeds)))


if __name__ == "__main__":
    main()
