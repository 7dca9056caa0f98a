"""Score finished runs on unseen houses again, e.g. the published 8-house cross-house runs on
R2R's ``r2r-val-unseen`` (its committed episodes), without retraining:

    python benchmarks/rescore_unseen.py docs/results/cross-house/runs/line-of-sight_scene-no-appearance \
        --houses r2r-val-unseen --out docs/results/cross-house/r2r-rescored

Each run's record (unseen.json's fields: SR, SPL, per house, the dialogs' success, misled share
and turns) goes to ``OUT/<condition>/<run name>/unseen.json`` beside a copy of its config.toml
and metrics.csv, so the cross-house report (`gvdn plot`) reads the folder as a grid.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from gvdn.experiments.cross_house import write_unseen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("grids", nargs="+", type=Path, help="folders of run directories")
    parser.add_argument("--houses", default="r2r-val-unseen", help="the unseen houses (a set name)")
    parser.add_argument("--episodes", type=int, default=400, help="drawn episodes when --houses has no files")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    for grid in args.grids:
        for run in sorted(p for p in grid.iterdir() if (p / "metrics.csv").is_file()):
            target = args.out / grid.name / run.name
            if (target / "unseen.json").is_file():
                continue
            target.mkdir(parents=True, exist_ok=True)
            for name in ("config.toml", "metrics.csv", "vocabulary.json", "policy.pt", "checkpoint.pt"):
                if (run / name).is_file():
                    shutil.copyfile(run / name, target / name)
            record = write_unseen(target, (args.houses,), args.episodes)
            for name in ("policy.pt", "checkpoint.pt"):  # the weights stay where they were published
                (target / name).unlink(missing_ok=True)
            print(f"{run.name}: {record['success_rate']:.3f} SR, {record['spl']:.3f} SPL on {args.houses}", flush=True)


if __name__ == "__main__":
    main()
