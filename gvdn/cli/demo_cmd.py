"""``gvdn demo``: one narrated episode of a trained agent and a top-down map (the paper's Fig. 3)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.cli.common import add_data_dir, add_perception, int_in
from gvdn.cli.common import seed as seed_arg


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    from gvdn.experiments.demo import DEMO_FRAMES, DEMO_METHOD

    p = sub.add_parser(
        "demo",
        help="one narrated episode of a trained agent, with a map picture",
        description="Load a run's checkpoint (--run) or, without one, first train a small "
        f"{DEMO_METHOD} run ({DEMO_FRAMES:,} frames, reused if present) into OUT; then play one greedy "
        "episode with action noise on, print every step (marking executed operator commands) and "
        "each dialog in natural language, and save a top-down map of the house with the path, "
        "the dialogs, the start and the target as OUT/demo_<house>_<target>_seed<S>.png "
        "(the narration beside it as .txt).",
    )
    p.add_argument("--run", dest="run_dir", metavar="DIR", help="a run directory (gvdn train / gvdn reproduce)")
    p.add_argument("--house", help="house to train on without --run (default house-I)")
    p.add_argument("--target", help="target category or index (default: drawn by --seed)")
    p.add_argument("--seed", type=seed_arg, help="seed of the start pose and the action noise (default: the first "
                   "of 0-19 whose episode succeeds with a dialog, as the paper's example does; said so)")  # fmt: skip
    p.add_argument("--out", metavar="DIR", help="where the picture goes (default runs/demo)")
    p.add_argument("--method", choices=["gvdn-d", "gvdn-a"], help=f"method to train without --run (default {DEMO_METHOD})")
    p.add_argument("--frames", type=int_in(1, 10**12), help=f"frames to train without --run (default {DEMO_FRAMES:,})")
    add_perception(p, "training without --run; a run keeps its own")
    add_data_dir(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Train if needed, play, narrate, draw."""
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
