"""Stable-Baselines3's DQN on ``gvdn/Dialog-v0``, probed as ``gvdn dialog --train`` probes ours.

The off-the-shelf reference of docs/dialog.md §10: SB3's DQN with the paper's dialog network
(one hidden layer of 60 units), γ 0.9, and lr 1e-3 and minibatches of 64 (SB3's other settings
are its defaults: Adam, Huber loss, one step every 4 turns, target every 10,000 turns, ε from 1
to 0.05 over the first 10 %, a buffer of a million), trained for ``--turns`` turns on the same
environment as ``gvdn dialog --train`` (same perception, targets and operator), optionally after
``--warm-start`` dialogs of the RBD script in its buffer. Then its greedy dialog from every
probe viewpoint, beside the script's and the ceiling's, printed as the same JSON.
Stable-Baselines3 is not a dependency of gvdn: ``.venv/bin/pip install stable-baselines3``.

Usage: ``python benchmarks/bench_sb3_dialog.py --house house-II --turns 100000 --seed 0``
"""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

import gvdn  # noqa: F401  (registers the environments)
from gvdn.envs.setup import resolve_house
from gvdn.experiments.config import build_config
from gvdn.experiments.dialog_alone import DialogProblem
from gvdn.provenance import source_commit


class SB3Agent:
    """An SB3 model behind the `Agent` interface the probe uses (greedy, one seed)."""

    n_seeds = 1

    def __init__(self, model: Any) -> None:
        self.model = model

    def act(self, obs: NDArray[np.float32], seeds: Any, explore: bool, progress: float,
            context: Any = None) -> NDArray[np.int64]:  # fmt: skip
        actions, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(actions, dtype=np.int64).reshape(-1)


def warm_start(model: Any, problem: DialogProblem, dialogs: int, seed: int) -> int:
    """Put ``dialogs`` RBD-script dialogs (from the env's start distribution) in SB3's buffer."""
    from gvdn.agents.rule_dialog import RuleDialogAgent
    from gvdn.experiments.dialog_schedule import OfflineDialogs
    from gvdn.experiments.evaluation import evaluation_set

    c = problem.config
    offline = OfflineDialogs(problem.rules, c.operator, c.dialog_rewards, problem.house.vocabulary,
                             c.task.perception)  # fmt: skip
    targets, poses = evaluation_set(problem.rules.world, np.random.default_rng(seed), dialogs)
    script = RuleDialogAgent(problem.house, 1, c.rule_dialog, perception=c.task.perception)
    played = offline.play(script, 0, targets, poses, None)
    for i in range(len(played.actions)):
        model.replay_buffer.add(played.states[i][None], played.next_states[i][None],
                                np.array([played.actions[i]]), np.array([played.rewards[i]]),
                                np.array([played.done[i]]), [{}])  # fmt: skip
    return len(played.actions)


def main() -> None:
    """Train, probe, print."""
    from stable_baselines3 import DQN

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--house", default="house-II")
    parser.add_argument("--turns", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--warm-start", type=int, default=0, metavar="DIALOGS")
    parser.add_argument("--probe-every", type=int, default=0, metavar="TURNS")
    args = parser.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    torch.set_num_threads(1)
    house = resolve_house(args.house, None)
    problem = DialogProblem.build(house, build_config(seed=args.seed))
    env = problem.env()
    model = DQN("MlpPolicy", env, learning_rate=1e-3, batch_size=64, gamma=0.9,
                policy_kwargs={"net_arch": [60]}, seed=args.seed, device="cpu")  # fmt: skip
    stored = warm_start(model, problem, args.warm_start, args.seed) if args.warm_start else 0
    probes = []
    done = 0
    step = args.probe_every or args.turns
    while done < args.turns:
        chunk = min(step, args.turns - done)
        model.learn(total_timesteps=chunk, reset_num_timesteps=done == 0)
        done += chunk
        if args.probe_every:
            counts = problem.probe(SB3Agent(model))
            probes.append({"turns": done, "success": counts["success"], "misled": counts["misled"]})
    result = {"house": house.name, "turns": args.turns, "seed": args.seed,
              **problem.probe(SB3Agent(model)), "agent": "stable-baselines3 DQN",
              "warm_start_turns": stored, "commit": source_commit()}  # fmt: skip
    if probes:
        result["probes"] = probes
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
