"""The dialog DQN's act on rows of mixed seeds, side by side: a copy of the network per row
(the path of networks up to `PER_ROW_PARAMETERS`) against each seed's network on its padded
block of rows (larger ones), at the size of a dialog network over R2R's 61 train houses
(978 categories: 3,956 state inputs, 60 hidden, 1,000 actions; 3 seeds).

    python benchmarks/bench_dialog_act.py [--rows 30] [--repeat 200]

Prints the calls per second of both paths in one process and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from gvdn.agents.dqn import DQNConfig, DQNGroup


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=30, help="dialog rows per call (10 robots x 3 seeds)")
    parser.add_argument("--repeat", type=int, default=200)
    parser.add_argument("--inputs", type=int, default=3956)
    parser.add_argument("--actions", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    agent = DQNGroup(args.inputs, args.actions, DQNConfig(hidden=60), [0, 1, 2])
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((args.rows, args.inputs)).astype(np.float32)
    seeds = rng.integers(3, size=args.rows)
    import gvdn.agents.dqn as dqn

    rates = {}
    for name, limit in (("a network copy per row", 10**12), ("per seed, padded", 0)):
        dqn.PER_ROW_PARAMETERS = limit
        agent.q_values(obs, seeds)
        start = time.perf_counter()
        for _ in range(args.repeat):
            agent.q_values(obs, seeds)
        rates[name] = args.repeat / (time.perf_counter() - start)
        print(f"{name:<24} {rates[name]:>8.1f} calls/s ({args.rows} rows, {agent.q.flat.shape[1]:,} parameters per seed)")
    print(f"ratio {rates['per seed, padded'] / rates['a network copy per row']:.1f}x")


if __name__ == "__main__":
    main()
