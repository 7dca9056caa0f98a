"""Training frames/s of one seed, for comparing two commits side by side on one core.

Run it from each checkout with the same interpreter, alternating, e.g.::

    git worktree add /tmp/base 5f67511
    for d in /tmp/base .; do (cd $d && python /path/to/benchmarks/bench_train_side_by_side.py); done

It uses only what both the old training core (``Trainer(config)``) and the new one
(``GroupTrainer([config])``) offer, in the old world (annotated perception, ``semantic``
features) so that both do the same work, and prints one line per method.
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="nav-dqn,nav-rbd-a2c,gvdn-d,gvdn-a")
    parser.add_argument("--frames", type=int, default=50_000)
    parser.add_argument("--house", default="house-I")
    parser.add_argument("--cpu", type=int, default=min(os.sched_getaffinity(0)))
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.cpu})
    from gvdn.experiments.config import build_config

    try:  # the new core
        from gvdn.experiments.training import GroupTrainer

        def make(config: object) -> object:
            return GroupTrainer([config])

        old_world = {"task": {"visual": "semantic", "perception": {"mode": "annotated"}}}
    except ImportError:  # the training core before seed groups
        from gvdn.experiments.runner import Trainer

        def make(config: object) -> object:
            return Trainer(config)

        old_world = {}
    for method in args.methods.split(","):
        config = build_config(method=method, house=args.house, **old_world)
        trainer = make(config)
        start = time.perf_counter()
        while trainer.frames < args.frames:
            trainer.train_step()
            if trainer.frames % config.eval_every == 0:
                trainer.record_evaluation()
        print(f"{method} {trainer.frames / (time.perf_counter() - start):,.0f} frames/s")


if __name__ == "__main__":
    main()
