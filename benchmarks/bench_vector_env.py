"""The vector env against ``SyncVectorEnv`` of single envs, side by side in one run.

Both are built by ``gymnasium.make_vec("gvdn/Navigation-v0", num_envs=N, ...)`` (modes
``vector_entry_point`` and ``sync``, both SAME_STEP autoreset, noise on, no dialog) and stepped
with the same pre-drawn uniformly random actions; the measurements alternate ``--rounds``
times so that both see the same machine load, and the median frames per second (robot steps)
of each and their ratio are printed (docs/benchmarks.md)::

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/bench_vector_env.py \\
        --num-envs 64 1024 --rounds 5 [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

import gvdn  # noqa: F401


def frames_per_s(envs: gym.vector.VectorEnv, seconds: float) -> float:
    """Robot steps a second over at least ``seconds`` (actions cycled from 16 pre-drawn)."""
    rng = np.random.default_rng(0)
    actions = [rng.integers(envs.single_action_space.n, size=envs.num_envs) for _ in range(16)]
    envs.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while True:
        for a in actions:
            envs.step(a)
        steps += len(actions)
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps * envs.num_envs / elapsed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--house", default="house-I")
    p.add_argument("--num-envs", type=int, nargs="+", default=[64, 1024])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    out = []
    for n in args.num_envs:
        made = {
            "vector": gym.make_vec("gvdn/Navigation-v0", num_envs=n, vectorization_mode="vector_entry_point",
                                   house=args.house),
            "sync": gym.make_vec("gvdn/Navigation-v0", num_envs=n, vectorization_mode="sync", house=args.house,
                                 vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}),
        }  # fmt: skip
        figures: dict[str, list[float]] = {k: [] for k in made}
        for _ in range(args.rounds):
            for name, envs in made.items():
                figures[name].append(frames_per_s(envs, args.seconds))
        row = {"num_envs": n, **{f"{k}_frames_per_s": round(statistics.median(v)) for k, v in figures.items()}}
        row["ratio"] = round(row["vector_frames_per_s"] / row["sync_frames_per_s"], 1)
        out.append(row)
        if not args.json:
            print(f"num_envs {n:5d}: vector {row['vector_frames_per_s']:>12,} frames/s   "
                  f"SyncVectorEnv {row['sync_frames_per_s']:>10,} frames/s   ratio {row['ratio']}x", flush=True)  # fmt: skip
    if args.json:
        print(json.dumps({"house": args.house, "rounds": args.rounds, "results": out}))


if __name__ == "__main__":
    main()
