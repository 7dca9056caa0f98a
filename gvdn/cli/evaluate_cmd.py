"""``gvdn evaluate``: re-evaluate a run's saved checkpoint (or score a scripted baseline).

Options: `gvdn.cli.parsers.evaluate_args`.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

from gvdn.benchmark import read_episodes
from gvdn.benchmark.baselines import baseline_record, score_baseline
from gvdn.benchmark.run_policy import evaluate_policy
from gvdn.benchmark.trajectories import write_trajectories
from gvdn.cli.common import operator_overrides, print_json
from gvdn.dialog.operator_log import read_log
from gvdn.dialog.replayed_operator import ReplayOperators
from gvdn.errors import ConfigError, DataError
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.evaluation import EvalResult, episode_records
from gvdn.experiments.metrics import total_cost, wilson_interval
from gvdn.experiments.policies import Policy, load_policy
from gvdn.provenance import source_commit
from gvdn.world.episode_sets import SET_SPLITS
from gvdn.world.house_sets import expand_houses


def run(args: argparse.Namespace) -> int:
    """Evaluate."""
    if (args.run_dir is None) == (args.baseline is None):
        raise ConfigError("give a run directory or --baseline NAME")
    if args.baseline is not None:
        return _baseline(args)
    policy = load_policy(args.run_dir)
    _answer_with(policy, args)
    replay = _replay(args, policy)
    if isinstance(args.episodes, str) and args.episodes in SET_SPLITS:  # --episodes SET: its files
        if args.house and args.house != args.episodes:
            raise ConfigError(f"--episodes {args.episodes} names the houses: drop --house {args.house}")
        args.house, args.episodes = args.episodes, None
    if isinstance(args.episodes, str):
        return _benchmark(args, policy, replay)
    if args.house:
        if replay is not None:
            raise ConfigError("--operator-log replays the run's own house; drop --house")
        houses = expand_houses(args.house)
        result = policy.evaluate_on(args.house, args.episodes)
    else:
        houses = [h.name for h in policy.houses]
        result = policy.evaluate(args.episodes, operator=replay)
    n = len(result.success)
    k = int(result.success.sum())
    low, high = wilson_interval(k, n)
    summary: dict[str, Any] = {
        "run": str(args.run_dir),
        "method": policy.config.method,
        "house": ",".join(houses),
        "trained_on": policy.config.house,
        "frames": policy.frames,
        "episodes": n,
        "success_rate": k / n,
        "ci95": [round(low, 4), round(high, 4)],
        "mean_reward": float(result.reward.mean()),
        "mean_cost": float(total_cost(result.nav_steps, result.dialog_turns).mean()),
        "dialogs_per_episode": float(result.dialogs.mean()),
        **{k: result.mean(k) for k in ("spl", "navigation_error_m", "oracle_success")},
        **result.dialog_summary(),
    }
    summary["operator"] = "replayed" if replay is not None else policy.config.operator.mode
    if replay is not None:
        summary["operator_log"] = str(args.operator_log)
        summary["replay"] = replay.stats.as_dict()
    records = _records(result)
    if args.trajectories:
        write_trajectories(records, args.trajectories)
    if args.json:
        print_json({"commit": source_commit(), "episodes": records, "summary": summary})
    else:
        print(
            f"{policy.config.method} (trained on {policy.config.house}) on {','.join(houses)} "
            f"at {policy.frames} frames: "
            f"success rate {k / n:.3f} (95 % CI {low:.3f}–{high:.3f}, {n} episodes), "
            f"SPL {summary['spl']:.3f}, navigation error {summary['navigation_error_m']:.2f} m, "
            f"oracle success {summary['oracle_success']:.3f}, "
            f"mean reward {summary['mean_reward']:.2f}, mean cost {summary['mean_cost']:.1f}, "
            f"dialogs per episode {summary['dialogs_per_episode']:.2f}"
            + _dialog_words(summary)
        )
        if replay is not None:
            r = replay.stats
            print(
                f"operator replayed from {args.operator_log}: {r.replayed_turns} turns replayed, "
                f"{r.fallback_turns} answered by the simulated operator "
                f"({r.dialogs_with_fallback} of {r.dialogs} dialogs needed it)"
            )
    return 0


def _answer_with(policy: Policy, args: argparse.Namespace) -> None:
    """``--operator``: the run's agents face that operator (its mode and, for ``person``,
    TC-Bot's noise); the run's vocabulary stays, since its dialog agent was built on it."""
    fields = operator_overrides(args)
    if not fields:
        return
    if args.operator_log is not None:
        raise ConfigError("--operator-log is the operator: drop --operator")
    config = policy.config
    policy.config = replace(config, operator=replace(config.operator, **fields))


def _dialog_words(summary: dict[str, float]) -> str:
    """``, dialogs succeeded 0.76, misled 0.12, 4.2 turns each`` (empty without dialogs)."""
    if summary["dialog_success"] != summary["dialog_success"]:
        return ""
    return (f", dialogs succeeded {summary['dialog_success']:.2f}, misled {summary['misled_share']:.2f}, "
            f"{summary['turns_per_dialog']:.1f} turns each")  # fmt: skip


def _baseline(args: argparse.Namespace) -> int:
    """``--baseline NAME``: a scripted policy on ``--house`` by the evaluation path of runs."""
    if not args.house:
        raise ConfigError("--baseline needs --house (a house, houses joined by commas, or a set: r2r-val-unseen)")
    if args.trajectories:
        raise ConfigError("--trajectories writes a run's episodes; --baseline prints its summary only")
    if args.operator_log or isinstance(args.episodes, str):
        raise ConfigError("--baseline plays the simulated operator on --house's episodes: drop --operator-log and --episodes FILE")
    config = None
    fields = operator_overrides(args)
    if fields:  # --operator person: the script faces the person-like operator
        config = ExperimentConfig()
        config = replace(config, operator=replace(config.operator, **fields))
    result = score_baseline(args.baseline, args.house, seeds=range(args.seeds), episodes=args.episodes,
                            config=config)  # fmt: skip
    record = baseline_record(result, args.seeds, expand_houses(args.house))
    k, n = int(result.success.sum()), len(result.success)
    low, high = wilson_interval(k, n)
    summary = {"baseline": args.baseline, "house": args.house, "seeds": args.seeds,
               "episodes": record["episodes"], "success_rate": k / n, "ci95": [round(low, 4), round(high, 4)],
               **{k: result.mean(k) for k in ("spl", "navigation_error_m", "oracle_success")},
               "operator": config.operator.mode if config else "simulated",
               **result.dialog_summary(), "per_seed": record["seeds"]}  # fmt: skip
    if args.json:
        print_json({"summary": summary})
        return 0
    print(f"{args.baseline} on {args.house} ({args.seeds} seeds x {record['episodes']} episodes): success rate "
          f"{k / n:.3f} (95 % CI {low:.3f}–{high:.3f}), SPL {summary['spl']:.3f}, "
          f"dialogs per episode {summary['dialogs_per_episode']:.2f}" + _dialog_words(summary))  # fmt: skip
    return 0


def _replay(args: argparse.Namespace, policy: Policy) -> ReplayOperators | None:
    """The replay operator factory of ``--operator-log`` (None without it)."""
    if args.operator_log is None:
        return None
    config = policy.config
    if config.spec.dialog == "none":
        raise ConfigError(f"--operator-log: {args.run_dir} is a {config.method} run; it never asks")
    replay = ReplayOperators(read_log(args.operator_log), seed=args.replay_seed)
    house = policy.house
    try:
        replay.check_rooms(house)
    except DataError as exc:
        raise DataError(f"--operator-log: {args.operator_log}: {exc}") from None
    if replay.dialogs_of(house) == 0:
        raise ConfigError(
            f"--operator-log: {args.operator_log} holds no answered dialog of {house.name} "
            f"(scan {house.scan})"
        )
    return replay


def _records(result: EvalResult) -> list[dict[str, object]]:
    """One record per episode of an `EvalResult` (the fields of `gvdn.benchmark.EpisodeRecord`;
    the noise seed only for a file's episodes: drawn ones share the evaluation's stream)."""
    return [{k: v for k, v in record.items() if k != "noise_seed" or v is not None}
            for record in episode_records(result)]  # fmt: skip


def _benchmark(args: argparse.Namespace, policy: Policy, replay: object) -> int:
    """``--episodes FILE``: the run's agents on a benchmark file (`gvdn.benchmark.run_policy`)."""
    if replay is not None or args.house:
        raise ConfigError("--episodes FILE fixes the house and the operator: drop --house and --operator-log")
    episodes = read_episodes(args.episodes)
    out = evaluate_policy(policy, [episodes])
    if args.trajectories:
        write_trajectories(out["episodes"], args.trajectories)
    config = policy.config
    out["summary"] = {"run": str(args.run_dir), "method": config.method, "house": episodes.house,
                      "split": episodes.split, "episodes_file": str(args.episodes),
                      "frames": policy.frames, **out["summary"]}  # fmt: skip
    if args.json:
        print_json({"commit": source_commit(), **out})
        return 0
    s = out["summary"]
    print(f"{config.method} on {episodes.house} ({episodes.split}, {s['episodes']} episodes of "
          f"{args.episodes}): success {s['success']['mean']:.3f} (95 % CI {s['success']['ci95'][0]:.3f}–"
          f"{s['success']['ci95'][1]:.3f}), SPL {s['spl']['mean']:.3f}, navigation error "
          f"{s['navigation_error_m']['mean']:.2f} m, oracle success {s['oracle_success']['mean']:.3f}")  # fmt: skip
    return 0
