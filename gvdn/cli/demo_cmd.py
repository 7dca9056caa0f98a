"""``gvdn demo``: one narrated episode of a trained agent and a top-down map (the paper's Fig. 3).

Options: `gvdn.cli.parsers.demo_args`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.experiments.demo import (
    DEMO_FRAMES,
    DEMO_METHOD,
    narrate,
    pick_episode,
    run_episode,
    save_demo,
    train_demo_run,
)
from gvdn.experiments.policies import load_policy


def run(args: argparse.Namespace) -> int:
    """Train if needed, play, narrate, draw."""
    out = Path(args.out or "runs/demo")
    if args.run_dir:
        if args.method or args.frames or args.perception:
            raise ConfigError("--method, --frames and --perception are for training without --run")
        run_dir = Path(args.run_dir)
    else:
        house = args.house or "house-I"
        method, frames = args.method or DEMO_METHOD, args.frames or DEMO_FRAMES
        print(f"no --run given: training {method} on {house} for {frames:,} frames first "
              f"(reused if already there) into {out}")  # fmt: skip
        run_dir = train_demo_run(house, out, method=method, frames=frames, data_dir=args.data_dir,
                                 perception=args.perception)  # fmt: skip
    policy = load_policy(run_dir)
    if args.run_dir and args.house and args.house != policy.config.house:
        raise ConfigError(f"{run_dir} was trained on {policy.config.house}, not {args.house}")
    if args.seed is None:
        episode, seed, why = pick_episode(policy, args.target)
        print(f"episode chosen by {why} (--seed S plays another)")
    else:
        episode, seed = run_episode(policy, args.target, args.seed), args.seed
    print(narrate(episode))
    png, text = save_demo(episode, out, seed)
    print(f"map: {png}\nnarration: {text}")
    return 0
