"""Training throughput of our nav-dqn next to Stable-Baselines3's DQN on the same environment.

SB3 trains on ``gymnasium.make("gvdn/Navigation-v0")`` (house-I, noise 0.1, 5 actions) with the
paper's network (one hidden layer of 100 units), γ 0.9 and an 8000-transition buffer; its other
settings are SB3's defaults (one minibatch of 32 every 4 steps). Ours is `gvdn train`'s loop.
Both run on one core. Stable-Baselines3 is not a dependency of gvdn:
``.venv/bin/pip install stable-baselines3 torch==2.13.0`` first.

Usage: ``python benchmarks/bench_sb3_dqn.py [--frames 100000] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import torch

import gvdn  # noqa: F401  (registers the environments)
from gvdn.experiments.train_throughput import training_frames_per_s
from gvdn.provenance import source_commit


def sb3_dqn_frames_per_s(frames: int, house: str = "house-I") -> dict[str, float]:
    """Train SB3's DQN for ``frames`` environment steps; return its throughput."""
    from stable_baselines3 import DQN

    env = gym.make("gvdn/Navigation-v0", house=house)
    model = DQN(
        "MlpPolicy",
        env,
        gamma=0.9,
        buffer_size=8000,
        learning_starts=1000,
        policy_kwargs={"net_arch": [100]},
        seed=0,
        device="cpu",
    )
    start = time.perf_counter()
    model.learn(total_timesteps=frames)
    elapsed = time.perf_counter() - start
    return {"frames": frames, "frames_per_s": round(frames / elapsed, 1)}


def main() -> None:
    """Measure both and print them side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--house", default="house-I")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    torch.set_num_threads(1)
    ours = training_frames_per_s("nav-dqn", args.house, args.frames)
    theirs = sb3_dqn_frames_per_s(args.frames, args.house)
    result = {"house": args.house, "gvdn_nav_dqn": ours, "sb3_dqn": theirs, "commit": source_commit()}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"training throughput on {args.house}, one core, {args.frames} frames each")
        print(f"  gvdn nav-dqn (gvdn train)      {ours['frames_per_s']:>10,.0f} frames/s")
        print(f"  Stable-Baselines3 DQN          {theirs['frames_per_s']:>10,.0f} frames/s")


if __name__ == "__main__":
    main()
