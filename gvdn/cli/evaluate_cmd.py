"""``gvdn evaluate``: re-evaluate a run's saved checkpoint."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from gvdn.cli.common import positive_int, print_json, seed

if TYPE_CHECKING:
    from gvdn.dialog.replay import ReplayOperators


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "evaluate",
        help="re-evaluate a saved checkpoint",
        description="Load DIR/checkpoint.pt and evaluate the greedy policy (noise on) on the "
        "run's fixed evaluation episodes, or on --episodes freshly seeded ones; print the "
        "success rate with a 95 %% Wilson confidence interval.",
    )
    p.add_argument("run_dir", metavar="DIR", help="a run directory written by gvdn train")
    p.add_argument("--episodes", type=positive_int, help="number of episodes (default: the run's)")
    p.add_argument("--house", metavar="H[,H...]",
                   help="evaluate on these houses instead of the run's (houses it never saw: "
                   "the run's features must have a fixed size)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--operator-log",
        metavar="FILE",
        help="replay the human operators logged by `gvdn operator` as the operator "
        "(docs/operator.md, 'Replay'); the simulated operator answers what the log cannot",
    )
    p.add_argument("--replay-seed", type=seed, default=0, help="seed of the replay's draws")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate."""
    from gvdn.experiments.metrics import total_cost, wilson_interval
    from gvdn.experiments.runner import load_run

    trainer = load_run(args.run_dir)
    replay = _replay(args, trainer)
    if args.house:
        from gvdn.errors import ConfigError
        from gvdn.experiments.training import house_names

        if replay is not None:
            raise ConfigError("--operator-log replays the run's own house; drop --house")
        houses = house_names(args.house)
        result = trainer.evaluate_on(houses, args.episodes)
    else:
        houses = [h.name for h in trainer.houses]
        result = trainer.evaluate(args.episodes, operator=replay)
    n = len(result.success)
    k = int(result.success.sum())
    low, high = wilson_interval(k, n)
    summary = {
        "run": str(args.run_dir),
        "method": trainer.config.method,
        "house": ",".join(houses),
        "trained_on": trainer.config.house,
        "frames": trainer.frames,
        "episodes": n,
        "success_rate": k / n,
        "ci95": [round(low, 4), round(high, 4)],
        "mean_reward": float(result.reward.mean()),
        "mean_cost": float(total_cost(result.nav_steps, result.dialog_turns).mean()),
        "dialogs_per_episode": float(result.dialogs.mean()),
    }
    if replay is not None:
        summary["operator_log"] = str(args.operator_log)
        summary["replay"] = replay.stats.as_dict()
    if args.json:
        print_json(summary)
    else:
        print(
            f"{trainer.config.method} (trained on {trainer.config.house}) on {','.join(houses)} "
            f"at {trainer.frames} frames: "
            f"success rate {k / n:.3f} (95 % CI {low:.3f}–{high:.3f}, {n} episodes), "
            f"mean reward {summary['mean_reward']:.2f}, mean cost {summary['mean_cost']:.1f}, "
            f"dialogs per episode {summary['dialogs_per_episode']:.2f}"
        )
        if replay is not None:
            r = replay.stats
            print(
                f"operator replayed from {args.operator_log}: {r.replayed_turns} turns replayed, "
                f"{r.fallback_turns} answered by the simulated operator "
                f"({r.dialogs_with_fallback} of {r.dialogs} dialogs needed it)"
            )
    return 0


def _replay(args: argparse.Namespace, trainer: object) -> ReplayOperators | None:
    """The replay operator factory of ``--operator-log`` (None without it)."""
    if args.operator_log is None:
        return None
    from gvdn.dialog.operator_log import read_log
    from gvdn.dialog.replay import ReplayOperators
    from gvdn.errors import ConfigError

    config = trainer.config  # type: ignore[attr-defined]
    if config.spec.dialog == "none":
        raise ConfigError(f"--operator-log: {args.run_dir} is a {config.method} run; it never asks")
    replay = ReplayOperators(read_log(args.operator_log), seed=args.replay_seed)
    house = trainer.house  # type: ignore[attr-defined]
    if replay.dialogs_of(house) == 0:
        raise ConfigError(
            f"--operator-log: {args.operator_log} holds no answered dialog of {house.name} "
            f"(scan {house.scan})"
        )
    return replay
