"""``gvdn train``: train one method on one house, one seed or a seed group (resumes).

Options: `gvdn.cli.parsers.train_args`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.cli.common import config_overrides
from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, build_config, perception_override
from gvdn.experiments.grid import config_run_name
from gvdn.experiments.progress import RunProgress
from gvdn.experiments.runner import abandon_unstarted, prepare_run_dir, read_metrics, train_group
from gvdn.world.house_sets import expand_houses


def run(args: argparse.Namespace) -> int:
    """Train."""

    def config(seed: int | None) -> ExperimentConfig:
        return build_config(args.config, **config_overrides(
            args, method=args.method, house=args.house, seed=seed, frames=args.frames,
            eval_every=args.eval_every, eval_episodes=args.eval_episodes, n_envs=args.n_envs,
            data_dir=args.data_dir, task=perception_override(args.perception)))

    if args.seeds:
        if not args.out:
            raise ConfigError("--seeds needs --out DIR (one run directory per seed goes there)")
        configs = [config(s) for s in args.seeds]
        outs = [Path(args.out) / config_run_name(c) for c in configs]
    else:
        configs = [config(args.seed)]
        c = configs[0]
        outs = [Path(args.out) if args.out else Path("runs") / config_run_name(c)]
    _load_houses(configs[0])  # a bad house fails before a run directory or a bar appears
    started: list[Path] = []  # the run directories this command created: a failed start leaves none
    created = [p for out in outs for p in (out, *out.parents) if not p.exists()]
    try:
        for c, out in zip(configs, outs, strict=True):
            if prepare_run_dir(c, out):  # a mismatching directory fails first
                started.append(out)
        with RunProgress(configs[0], enabled=not args.no_progress, seeds=len(configs)) as bar:
            train_group(configs, outs, progress=bar.update, announce=print)
    except BaseException:
        abandon_unstarted(started)
        for p in sorted(set(created), key=lambda p: len(p.parts), reverse=True):
            if p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        raise
    for out in outs:
        print(f"{out}: {_last_row(out)}")
    return 0


def _load_houses(config: ExperimentConfig) -> None:
    """Load the config's houses (cached for the trainer): an unknown or broken one is a
    one-line error before anything is written or drawn."""
    for name in expand_houses(config.house):
        resolve_house(name, config.data_dir or None)


def _last_row(out: Path) -> str:
    row = read_metrics(out)[-1]
    return (
        f"frames {row['frames']}, success rate {float(row['success_rate']):.2f}, "
        f"mean cost {float(row['mean_cost']):.1f}, {float(row['wall_seconds']):.0f} s"
    )
