"""``gvdn train``: train one method on one house, one seed or a seed group (resumes)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.cli.common import (
    add_data_dir,
    add_perception,
    add_tcbot_options,
    int_in,
    seed_list,
    tcbot_overrides,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    from gvdn.experiments.config import MAX_EVAL_EPISODES, MAX_FRAMES, MAX_N_ENVS
    from gvdn.experiments.config import ExperimentConfig as D  # the defaults, so help cannot drift
    from gvdn.experiments.methods import METHODS

    p = sub.add_parser(
        "train",
        help="train one method (resumes an interrupted run)",
        description="Train one method on one house with one seed (--seed) or with many seeds at "
        "once in one process (--seeds: a seed group, every seed's robots stepped and networks "
        "computed as one batch, each seed with its own random streams and its own run directory "
        "OUT/<method>__<house>__<seed>). Every --eval-every frames the greedy policy is "
        f"evaluated on {D.eval_episodes} fixed episodes (noise on), a row is appended to "
        "metrics.csv and a checkpoint written; re-running the same command resumes.",
    )
    p.add_argument("--method", metavar="METHOD", help=f"{', '.join(sorted(METHODS))}, or one with our "
                   f"extensions, e.g. gvdn-a+memory (default {D.method})")  # fmt: skip
    p.add_argument(
        "--house", help=f"house-I, house-II, a scan id or procedural-<seed> (default {D.house})"
    )
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, help=f"random seed (default {D.seed})")
    seeds.add_argument("--seeds", type=seed_list, metavar="SEEDS",
                       help="a seed group: N (seeds 0..N-1), A-B or A,B,C; needs --out")  # fmt: skip
    p.add_argument("--frames", type=int_in(1, MAX_FRAMES), help=f"navigation frames (default {D.frames})")
    p.add_argument(
        "--eval-every",
        type=int_in(1, MAX_FRAMES),
        help=f"frames between evaluations (default {D.eval_every})",
    )
    p.add_argument(
        "--eval-episodes",
        type=int_in(1, MAX_EVAL_EPISODES),
        help=f"episodes per evaluation (default {D.eval_episodes})",
    )
    p.add_argument(
        "--n-envs", type=int_in(1, MAX_N_ENVS), help=f"robots per seed stepped together (default {D.n_envs})"
    )
    add_perception(p, "features and dialogs; default: the config's, line-of-sight")
    add_tcbot_options(p.add_argument_group("TC-Bot's training of the dialog agent (gvdn-d, gvdn-a)"))
    p.add_argument("--config", metavar="FILE", help="a TOML config; flags override it")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/METHOD__HOUSE__SEED); "
                   "with --seeds the directory that holds one run directory per seed")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_data_dir(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Train."""
    from gvdn.errors import ConfigError
    from gvdn.experiments.config import build_config, perception_override
    from gvdn.experiments.grid import config_run_name
    from gvdn.experiments.progress import RunProgress
    from gvdn.experiments.runner import abandon_unstarted, prepare_run_dir, train_group

    def config(seed: int | None) -> object:
        return build_config(args.config, method=args.method, house=args.house, seed=seed,
                            frames=args.frames, eval_every=args.eval_every,
                            eval_episodes=args.eval_episodes, n_envs=args.n_envs,
                            data_dir=args.data_dir, task=perception_override(args.perception),
                            **tcbot_overrides(args))  # fmt: skip

    if args.seeds:
        if not args.out:
            raise ConfigError("--seeds needs --out DIR (one run directory per seed goes there)")
        configs = [config(s) for s in args.seeds]
        outs = [Path(args.out) / config_run_name(c) for c in configs]  # type: ignore[arg-type]
    else:
        configs = [config(args.seed)]
        c = configs[0]
        outs = [Path(args.out) if args.out else Path("runs") / config_run_name(c)]  # type: ignore[arg-type]
    _load_houses(configs[0])  # a bad house fails before a run directory or a bar appears
    started: list[Path] = []  # the run directories this command created: a failed start leaves none
    created = [p for out in outs for p in (out, *out.parents) if not p.exists()]
    try:
        for c, out in zip(configs, outs, strict=True):
            if prepare_run_dir(c, out):  # type: ignore[arg-type]  # a mismatching directory fails first
                started.append(out)
        with RunProgress(configs[0], enabled=not args.no_progress, seeds=len(configs)) as bar:  # type: ignore[arg-type]
            train_group(configs, outs, progress=bar.update)  # type: ignore[arg-type]
    except BaseException:
        abandon_unstarted(started)
        for p in sorted(set(created), key=lambda p: len(p.parts), reverse=True):
            if p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        raise
    for out in outs:
        print(f"{out}: {_last_row(out)}")
    return 0


def _load_houses(config: object) -> None:
    """Load the config's houses (cached for the trainer): an unknown or broken one is a
    one-line error before anything is written or drawn."""
    from gvdn.envs.setup import resolve_house
    from gvdn.world.house_sets import expand_houses

    for name in expand_houses(config.house):  # type: ignore[attr-defined]
        resolve_house(name, config.data_dir or None)  # type: ignore[attr-defined]


def _last_row(out: Path) -> str:
    from gvdn.experiments.runner import read_metrics

    row = read_metrics(out)[-1]
    return (
        f"frames {row['frames']}, success rate {float(row['success_rate']):.2f}, "
        f"mean cost {float(row['mean_cost']):.1f}, {float(row['wall_seconds']):.0f} s"
    )
