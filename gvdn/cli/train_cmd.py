"""``gvdn train``: train one method on one house with one seed (resumes an interrupted run)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.cli.common import add_data_dir, add_perception, positive_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    from gvdn.experiments.methods import METHODS

    p = sub.add_parser(
        "train",
        help="train one method (resumes an interrupted run)",
        description="Train one method on one house with one seed. Every --eval-every frames the "
        "greedy policy is evaluated on 100 fixed episodes (noise on), a row is appended to "
        "DIR/metrics.csv and a checkpoint written; re-running the same command resumes.",
    )
    p.add_argument("--method", choices=sorted(METHODS), help="method (default gvdn-a)")
    p.add_argument(
        "--house", help="house-I, house-II, a scan id or procedural-<seed> (default house-I)"
    )
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--frames", type=positive_int, help="navigation frames (default 1750000)")
    p.add_argument(
        "--eval-every", type=positive_int, help="frames between evaluations (default 5000)"
    )
    p.add_argument(
        "--eval-episodes", type=positive_int, help="episodes per evaluation (default 100)"
    )
    p.add_argument("--n-envs", type=positive_int, help="robots stepped together (default 20)")
    add_perception(p, "features and dialogs; default: the config's, line-of-sight")
    p.add_argument("--config", metavar="FILE", help="a TOML config; flags override it")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/METHOD__HOUSE__SEED)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_data_dir(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Train."""
    from gvdn.experiments.config import build_config, perception_override
    from gvdn.experiments.progress import RunProgress
    from gvdn.experiments.runner import prepare_run_dir, train

    config = build_config(
        args.config,
        method=args.method,
        house=args.house,
        seed=args.seed,
        frames=args.frames,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        n_envs=args.n_envs,
        data_dir=args.data_dir,
        task=perception_override(args.perception),
    )
    out = Path(args.out or f"runs/{config.method}__{config.house}__{config.seed}")
    prepare_run_dir(config, out)  # a mismatching run directory fails before any work
    with RunProgress(config, enabled=not args.no_progress) as bar:
        train(config, out, progress=bar.update)
    rows = _last_row(out)
    print(f"{out}: {rows}")
    return 0


def _last_row(out: Path) -> str:
    from gvdn.experiments.runner import read_metrics

    row = read_metrics(out)[-1]
    return (
        f"frames {row['frames']}, success rate {float(row['success_rate']):.2f}, "
        f"mean cost {float(row['mean_cost']):.1f}, {float(row['wall_seconds']):.0f} s"
    )
