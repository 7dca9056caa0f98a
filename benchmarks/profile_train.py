"""Where a training run's time goes: CPU time per part of the loop, per training step.

Trains one method (a seed or a seed group) for the first ``--frames`` frames as
`gvdn bench --train` does, with the main parts of the loop wrapped by a timer of this thread's
CPU time (less disturbed than the wall clock by other processes on a shared core), and prints
each part's time per training step (one step = ``n_envs`` frames per seed). Parts nest:
``FusedTD.learn`` is inside ``DQNGroup.update``, ``FusedTD._step`` and ``FusedTD._targets``
inside it; ``DQNGroup.act`` inside ``Coordinator.decide``.

    GVDN_DATA_DIR=... python benchmarks/profile_train.py --method nav-dqn --frames 50000 [--seeds 10]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any


def _wrap(cls: type, name: str, totals: dict[str, float], calls: dict[str, int]) -> None:
    f: Callable[..., Any] = getattr(cls, name)
    label = f"{cls.__name__}.{name}"

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = time.thread_time()
        try:
            return f(*args, **kwargs)
        finally:
            totals[label] += time.thread_time() - start
            calls[label] += 1

    setattr(cls, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="nav-dqn")
    parser.add_argument("--house", default="house-I")
    parser.add_argument("--frames", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--cpu", type=int, default=min(os.sched_getaffinity(0)))
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.cpu})
    from gvdn.agents.a2c import A2CGroup
    from gvdn.agents.dqn import DQNGroup
    from gvdn.agents.fused import FusedTD
    from gvdn.agents.hierarchy import Coordinator
    from gvdn.dialog.batch import DialogBatch
    from gvdn.envs.batched import BatchedNavigation
    from gvdn.experiments.config import build_config
    from gvdn.experiments.training import GroupTrainer

    totals: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)
    for cls, names in [
        (DQNGroup, ("update", "act", "observe")),
        (FusedTD, ("learn", "_step", "_targets")),
        (A2CGroup, ("update", "act", "observe")),
        (BatchedNavigation, ("step", "observations", "reset")),
        (Coordinator, ("decide", "talk")),
        (DialogBatch, ("step",)),
        (GroupTrainer, ("record_evaluation",)),
    ]:
        for name in names:
            _wrap(cls, name, totals, calls)
    configs = [build_config(method=args.method, house=args.house, seed=s) for s in range(args.seeds)]
    trainer = GroupTrainer(configs)
    start = time.thread_time()
    while trainer.frames < args.frames:
        trainer.train_step()
        if trainer.frames % configs[0].eval_every == 0:
            trainer.record_evaluation()
    seconds = time.thread_time() - start
    steps = trainer.frames // configs[0].n_envs
    print(f"{args.method}, {args.seeds} seed(s), first {trainer.frames} frames: "
          f"{trainer.frames * args.seeds / seconds:,.0f} frames/s of CPU time, "
          f"{seconds / steps * 1e6:,.0f} µs per training step")  # fmt: skip
    for label in sorted(totals, key=lambda k: -totals[k]):
        print(f"  {label:<32} {totals[label] / steps * 1e6:9.1f} µs per step  ({calls[label]} calls)")


if __name__ == "__main__":
    main()
