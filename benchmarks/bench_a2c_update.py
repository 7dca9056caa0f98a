"""A2C's update: the written-out gradients (``a2c.gradients = "fused"``) against autograd's.

Both backends update identical A2C groups on the same rollouts, of the size the across-houses
runs train with (docs/experiments.md: 183 inputs, 64 hidden units, 6 actions, 10 robots per
seed, 5 steps a rollout, 3 seeds), interleaved so that the machine's noise falls on both; the
median time per update of each, and their ratio, are printed (docs/benchmarks.md, "A2C's
update"). The update is one part of a training step: `gvdn bench --train` times the whole.

    python benchmarks/bench_a2c_update.py [--updates 400] [--seeds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace

import numpy as np

from gvdn.agents.a2c import A2CConfig, A2CGroup
from gvdn.agents.base import Transitions
from gvdn.agents.torch_setup import set_torch_determinism


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=400)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--robots", type=int, default=10, help="robots per seed")
    parser.add_argument("--obs-dim", type=int, default=183)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    set_torch_determinism()
    config = A2CConfig()
    groups = {name: A2CGroup(args.obs_dim, 6, replace(config, gradients=name), list(range(args.seeds)))
              for name in ("fused", "autograd")}  # fmt: skip
    rng = np.random.default_rng(0)
    n = args.seeds * args.robots
    seeds = np.repeat(np.arange(args.seeds), args.robots)
    times: dict[str, list[float]] = {name: [] for name in groups}
    for u in range(args.updates):
        for _ in range(config.n_steps):
            step = Transitions(
                seeds=seeds, obs=rng.standard_normal((n, args.obs_dim)).astype(np.float32),
                actions=rng.integers(6, size=n), rewards=rng.standard_normal(n),
                next_obs=rng.standard_normal((n, args.obs_dim)).astype(np.float32),
                terminated=rng.random(n) < 0.05, truncated=np.zeros(n, dtype=bool),
                learn=np.ones(n, dtype=bool), chosen=rng.random(n) < 0.9,
            )  # fmt: skip
            for g in groups.values():
                g.observe(step)
        order = list(groups) if u % 2 == 0 else list(groups)[::-1]
        for name in order:
            started = time.perf_counter()
            groups[name].update()
            times[name].append(time.perf_counter() - started)
    medians = {name: statistics.median(t[10:]) for name, t in times.items()}  # the first 10 warm up
    record = {"updates": args.updates, "seeds": args.seeds, "robots_per_seed": args.robots, "obs_dim": args.obs_dim,
              "median_ms": {k: round(v * 1e3, 4) for k, v in medians.items()},
              "autograd_over_fused": round(medians["autograd"] / medians["fused"], 3)}  # fmt: skip
    if args.json:
        print(json.dumps(record, indent=1))
        return
    print(f"A2C update, {args.seeds} seeds x {args.robots} robots x {config.n_steps} steps, {args.obs_dim} inputs: "
          f"fused {record['median_ms']['fused']:.3f} ms, autograd {record['median_ms']['autograd']:.3f} ms "
          f"(autograd / fused = {record['autograd_over_fused']:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
