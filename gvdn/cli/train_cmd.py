"""``gvdn train``: train one method on one house, one seed or a seed group (resumes).

Options: `gvdn.cli.parsers.train_args`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from gvdn.cli.common import config_overrides, sigterm_raises
from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, build_config, perception_override
from gvdn.experiments.grid import config_run_name
from gvdn.experiments.locks import LOCK_FILE, directory_locks
from gvdn.experiments.progress import RunProgress
from gvdn.experiments.runner import (
    abandon_unstarted,
    make_run_dir,
    prepare_run_dir,
    read_metrics,
    train_group,
)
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
    created = [p for out in outs for p in (out, *out.parents) if not p.exists()]
    unlocked = [out for out in outs if not os.path.lexists(out / LOCK_FILE)]
    try:
        with sigterm_raises():  # a SIGTERM during start-up cleans up as Ctrl-C does
            for out in outs:  # a file in the way is one line before the lock is tried
                make_run_dir(out)
            with directory_locks(outs, "training"):  # config.toml is written under the lock
                _train_locked(configs, outs, unlocked, progress=not args.no_progress)
    except BaseException:  # a failed start leaves no directory it made, even an empty one
        for p in sorted(set(created), key=lambda p: len(p.parts), reverse=True):
            if p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        raise
    for out in outs:
        print(f"{out}: {_last_row(out)}")
    return 0


def _train_locked(configs: list[ExperimentConfig], outs: list[Path], unlocked: list[Path],
                  progress: bool) -> None:  # fmt: skip
    """Write the configs and train, the directories locked; a start that fails removes the
    config.toml it wrote, and the lock file it made where nothing else is left (of
    ``unlocked``: the directories that had none)."""
    started: list[Path] = []
    try:
        for c, out in zip(configs, outs, strict=True):
            if prepare_run_dir(c, out):  # a mismatching directory fails first
                started.append(out)
        with RunProgress(configs[0], enabled=progress, seeds=len(configs)) as bar:
            train_group(configs, outs, progress=bar.update, announce=print)
    except BaseException:
        abandon_unstarted(started)
        for d in unlocked:  # removed while held: no other process can be using it
            if d.is_dir() and [p.name for p in d.iterdir()] == [LOCK_FILE]:
                (d / LOCK_FILE).unlink()
        raise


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
