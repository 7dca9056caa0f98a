"""Training frames/s of one seed (or a seed group), for comparing two commits side by side on one core.

Run it from each checkout with the same interpreter, alternating, e.g.::

    git worktree add /tmp/base df50b9d
    for d in /tmp/base . /tmp/base .; do (cd $d && PYTHONPATH=$PWD python /path/to/benchmarks/bench_train_side_by_side.py); done

It uses only what both the old training core (``Trainer(config)``) and the new one
(``GroupTrainer([config])``) offer, and prints one line per method. By default it trains in the
old world (annotated perception, ``semantic`` features) so that a core from before line-of-sight perception
does the same work; ``--world default`` trains the current defaults (what the published grid
trained), ``--seeds N`` N seeds as one seed group (frames summed over the seeds),
``--houses`` each method on each house (the grid's cells), and ``--json`` prints
``{"commit", "seeds", "frames", "cells": [{"method", "house", "frames_per_s", "seconds"}]}``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="nav-dqn,nav-rbd-a2c,gvdn-d,gvdn-a")
    parser.add_argument("--frames", type=int, default=50_000, help="frames per seed")
    parser.add_argument("--house", default="house-I")
    parser.add_argument("--houses", help="comma-separated houses (overrides --house)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 as one seed group")
    parser.add_argument("--world", choices=("old", "default"), default="old")
    parser.add_argument("--cpu", type=int, default=min(os.sched_getaffinity(0)))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.cpu})
    from gvdn.experiments.config import build_config

    try:  # the new core
        from gvdn.experiments.training import GroupTrainer

        def make(configs: list[object]) -> object:
            return GroupTrainer(configs)

        old_world = {"task": {"visual": "semantic", "perception": {"mode": "annotated"}}}
    except ImportError:  # the training core before seed groups
        from gvdn.experiments.runner import Trainer

        def make(configs: list[object]) -> object:
            if len(configs) != 1:
                raise SystemExit("error: this core trains one seed at a time")
            return Trainer(configs[0])

        old_world = {}
    world = old_world if args.world == "old" else {}
    cells = []
    for house in (args.houses or args.house).split(","):
        for method in args.methods.split(","):
            configs = [build_config(method=method, house=house, seed=s, **world) for s in range(args.seeds)]
            trainer = make(configs)
            start = time.perf_counter()
            while trainer.frames < args.frames:
                trainer.train_step()
                if trainer.frames % configs[0].eval_every == 0:
                    trainer.record_evaluation()
            seconds = time.perf_counter() - start
            rate = trainer.frames * args.seeds / seconds
            cells.append({"method": method, "house": house, "frames_per_s": round(rate, 1),
                          "seconds": round(seconds, 3)})  # fmt: skip
            if not args.json:
                print(f"{method} {house} {rate:,.0f} frames/s", flush=True)
    if args.json:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
        print(json.dumps({"commit": commit, "seeds": args.seeds, "frames": args.frames, "cells": cells}))


if __name__ == "__main__":
    main()
