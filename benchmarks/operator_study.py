"""Every dialog of house-II against each operator (issue 33; docs/dialog.md §11).

Two measurements per robot:

1. **The page, with a scripted person** (the issue's protocol): ``gvdn operator``'s JSON API on
   house-II, episodes of seeds 1000..1000+N-1; the person names a room only when the objects
   the robot said so far fit exactly one room of the page's plan, and otherwise asks for more
   (`gvdn.web.client.narrowing_operator`). Counted from the operator log: dialogs, successful
   ones, robot turns per dialog, and the share of robot turns that repeat a sentence the robot
   already said in that dialog. The rule robot's log is kept (``operator_log_rule.jsonl``): it
   is the replayed operator of step 2.
2. **Evaluation against the three operators** (`gvdn evaluate RUN --episodes N --operator
   simulated|person`, ``--operator-log``): N fresh episodes drawn as a run's are (500 by default); the rule dialog is the
   ``ask-new-viewpoint`` script (`gvdn evaluate --baseline`), which a replay cannot play.

Usage: ``python benchmarks/operator_study.py --out docs/results/person-dialog --robot LABEL=RUN_DIR ...``
(``--page-episodes 20``; the rule robot is always measured). Writes ``operators.json`` and
``operators.md`` (the Markdown tables of docs/dialog.md §11) and prints the tables.
``--by-seed FILE RUN_DIR...`` measures step 2 alone, simulated and person-like, for every run
directory given (every seed of a grid), into FILE (e.g. ``operators_by_seed.json``).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

HOUSE = "house-II"
FIRST_SEED = 1000


def repeat_counts(robot_acts: list[str]) -> int:
    """Robot turns that repeat an act said earlier in the same dialog."""
    return len(robot_acts) - len(set(robot_acts))


def page_study(robot_spec: str, episodes: int, log: Path) -> dict[str, Any]:
    """Play ``episodes`` episodes through the page's API with the scripted person."""
    import uvicorn

    from gvdn.dialog.operator_log import LogWriter, read_log
    from gvdn.envs.setup import resolve_house
    from gvdn.web.app import ServerState, create_app
    from gvdn.web.client import OperatorClient, narrowing_operator, play
    from gvdn.web.robots import RuleRobot
    from gvdn.web.server import bind, url_of, uvicorn_config

    if robot_spec == "rule":
        robot: Any = RuleRobot()
    else:
        from gvdn.web.run_robot import RunRobot

        robot = RunRobot(robot_spec)
    house = robot.house or resolve_house(HOUSE, None)
    log.unlink(missing_ok=True)
    robots = {robot.name: robot}
    robots.setdefault("rule", RuleRobot())
    state = ServerState(house, robots, robot.name, LogWriter(log), step_delay=0.0)
    sock = bind("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn_config(create_app(state), log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    try:
        client = OperatorClient(url_of(sock))
        person = narrowing_operator(client.request("GET", f"/api/houses/{HOUSE}/plan"))
        for seed in range(FIRST_SEED, FIRST_SEED + episodes):
            play(client, HOUSE, person, seed=seed)
    finally:
        server.should_exit = True
        thread.join(timeout=20)
    dialogs = [d.record for d in read_log(log)] if log.exists() else []  # no dialog: no log
    robot_turns = [[t["act"] for t in d["turns"] if t["speaker"] == "robot"] for d in dialogs]
    n_turns = sum(len(t) for t in robot_turns)
    return {
        "episodes": episodes,
        "dialogs": len(dialogs),
        "successful": sum(bool(d["success"]) for d in dialogs),
        "turns_per_dialog": n_turns / len(dialogs) if dialogs else None,
        "repeated_share": sum(repeat_counts(t) for t in robot_turns) / n_turns if n_turns else None,
    }


def _summary(result: Any) -> dict[str, Any]:
    return {"success_rate": result.success_rate, **result.dialog_summary()}


def evaluate_run(run_dir: str, log: Path, episodes: int) -> dict[str, Any]:
    """The run against the simulated, the person-like and the replayed operator."""
    from gvdn.cli.common import operator_overrides
    from gvdn.dialog.operator_log import read_log
    from gvdn.dialog.replayed_operator import ReplayOperators
    from gvdn.experiments.policies import load_policy

    out: dict[str, Any] = {}
    for mode in ("simulated", "person"):
        policy = load_policy(run_dir)
        fields = operator_overrides(argparse.Namespace(operator=mode))
        policy.config = replace(policy.config, operator=replace(policy.config.operator, **fields))
        out[mode] = _summary(policy.evaluate(episodes))
    policy = load_policy(run_dir)
    replay = ReplayOperators(read_log(log), seed=0)
    out["replayed"] = {**_summary(policy.evaluate(episodes, operator=replay)), **replay.stats.as_dict()}
    out["vocabulary"] = policy.config.operator.vocabulary
    out["trained_with"] = policy.config.operator.mode
    return out


def evaluate_rule(episodes: int) -> dict[str, Any]:
    """The ask-new-viewpoint script (the rule dialog) against the simulated and person-like operator."""
    from gvdn.benchmark.baselines import score_baseline
    from gvdn.cli.common import operator_overrides
    from gvdn.experiments.config import ExperimentConfig

    out: dict[str, Any] = {}
    for mode in ("simulated", "person"):
        config = ExperimentConfig()
        fields = operator_overrides(argparse.Namespace(operator=mode))
        config = replace(config, operator=replace(config.operator, **fields))
        out[mode] = _summary(score_baseline("ask-new-viewpoint", HOUSE, seeds=[0], config=config, episodes=episodes))
    out["vocabulary"] = "objects"
    return out


def _pct(x: float | None) -> str:
    return "—" if x is None or x != x else f"{100 * x:.0f} %"


def tables(study: dict[str, Any]) -> str:
    """The two Markdown tables of docs/dialog.md §11."""
    lines = ["| robot | vocabulary | page: dialogs | successful | robot turns / dialog | repeated sentences |",
             "|---|---|---:|---:|---:|---:|"]
    for label, row in study["robots"].items():
        p = row["page"]
        if p is None:
            continue
        turns = "—" if p["turns_per_dialog"] is None else f"{p['turns_per_dialog']:.1f}"
        lines.append(f"| {label} | {row['eval'].get('vocabulary', '—')} | {p['dialogs']} | {p['successful']} "
                     f"({_pct(p['successful'] / p['dialogs'] if p['dialogs'] else None)}) | "
                     f"{turns} | {_pct(p['repeated_share'])} |")
    lines += ["", "| robot | operator | episode success | dialogs / episode | dialog success | misled | "
              "turns / dialog | repeated sentences |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for label, row in study["robots"].items():
        for mode in ("simulated", "person", "replayed"):
            e = row["eval"].get(mode)
            if e is None:
                continue
            turns = e["turns_per_dialog"]
            if mode == "replayed":  # how much of it the log answered
                mode = f"replayed ({e['replayed_turns']:,} of {e['replayed_turns'] + e['fallback_turns']:,} turns from the log)"
            lines.append(f"| {label} | {mode} | {_pct(e['success_rate'])} | {e['dialogs_per_episode']:.1f} | "
                         f"{_pct(e['dialog_success'])} | {_pct(e['misled_share'])} | "
                         f"{'—' if turns != turns else f'{turns:.1f}'} | {_pct(e['repeated_share'])} |")
    return "\n".join(lines)


def by_seed(out: Path, run_dirs: list[str], episodes: int) -> dict[str, Any]:
    """Each run against the simulated and the person-like operator (``--by-seed``)."""
    from gvdn.cli.common import operator_overrides
    from gvdn.experiments.policies import load_policy
    from gvdn.experiments.storage import atomic_write_text

    study: dict[str, Any] = {"command": f"python benchmarks/operator_study.py --out {out.parent} --by-seed "
                                        f"{out} --episodes {episodes} RUN_DIR...", "runs": {}}  # fmt: skip
    for run_dir in run_dirs:
        row: dict[str, Any] = {}
        for mode in ("simulated", "person"):
            policy = load_policy(run_dir)
            fields = operator_overrides(argparse.Namespace(operator=mode))
            policy.config = replace(policy.config, operator=replace(policy.config.operator, **fields))
            row[mode] = {k: round(v, 4) for k, v in _summary(policy.evaluate(episodes)).items()}
        study["runs"][Path(run_dir).name] = row
        print(f"{run_dir}: done", file=sys.stderr)
    atomic_write_text(out, json.dumps(study, indent=1) + "\n")
    return study


def rewrite_tables(out: Path) -> None:
    """``operators.md`` again from ``operators.json`` (``--table-only``)."""
    (out / "operators.md").write_text(tables(json.loads((out / "operators.json").read_text())) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--robot", action="append", default=[], metavar="LABEL=RUN_DIR")
    parser.add_argument("--page-episodes", type=int, default=20)
    parser.add_argument("--episodes", type=int, default=500, help="evaluation episodes (drawn as a run's are)")
    parser.add_argument("--table-only", action="store_true", help="rewrite operators.md from operators.json")
    parser.add_argument("--by-seed", type=Path, metavar="FILE", help="step 2 for each RUN_DIR into FILE")
    parser.add_argument("runs", nargs="*", metavar="RUN_DIR", help="with --by-seed: the run directories")
    args = parser.parse_args(argv)
    if args.by_seed:
        print(json.dumps(by_seed(args.by_seed, args.runs, args.episodes), indent=1))
        return 0
    if args.table_only:
        rewrite_tables(args.out)
        print((args.out / "operators.md").read_text(), end="")
        return 0
    from gvdn.provenance import source_commit

    args.out.mkdir(parents=True, exist_ok=True)
    rule_log = args.out / "operator_log_rule.jsonl"
    study: dict[str, Any] = {"commit": source_commit(), "house": HOUSE, "page_seeds":
                             [FIRST_SEED, FIRST_SEED + args.page_episodes - 1], "episodes": args.episodes,
                             "robots": {}}  # fmt: skip
    study["robots"]["the rule robot (RBD)"] = {"page": page_study("rule", args.page_episodes, rule_log),
                                              "eval": evaluate_rule(args.episodes)}  # fmt: skip
    for spec in args.robot:
        label, run_dir = spec.split("=", 1)
        log = args.out / "page_logs" / Path(run_dir).parent.name / (Path(run_dir).name + ".jsonl")
        log.parent.mkdir(parents=True, exist_ok=True)  # runs of two conditions share run names
        page = page_study(run_dir, args.page_episodes, log)
        study["robots"][label] = {"run": run_dir, "page": page,
                                  "eval": evaluate_run(run_dir, rule_log, args.episodes)}  # fmt: skip
        print(f"{label}: done", file=sys.stderr)
    tmp = args.out / "operators.json.tmp"
    tmp.write_text(json.dumps(study, indent=1) + "\n")
    tmp.replace(args.out / "operators.json")
    (args.out / "operators.md").write_text(tables(study) + "\n")
    print(tables(study))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
