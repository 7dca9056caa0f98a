"""``gvdn evaluate``'s options; the command is `gvdn.cli.evaluate_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_operator_option, int_in, positive_int, seed
from gvdn.experiments.config import MAX_EVAL_EPISODES


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "evaluate",
        help="re-evaluate a saved checkpoint",
        description="Load DIR/checkpoint.pt (or a published DIR/policy.pt, also by its NAME in gvdn "
        "policies) and evaluate the "
        "greedy policy (noise on) on the run's fixed evaluation episodes, on N freshly seeded "
        "ones, or on the episodes of a benchmark file (gvdn episodes; gvdn/benchmark/episodes/); "
        "print success with a 95 % Wilson interval and SPL, navigation error and oracle success "
        "(docs/navigation.md §9); --json prints {\"episodes\": [...], \"summary\": {...}}.",
    )
    p.add_argument("run_dir", metavar="DIR|NAME", nargs="?",
                   help="a run directory written by gvdn train, or a published policy's name (gvdn policies)")
    p.add_argument("--baseline", metavar="NAME", help="a scripted baseline instead of a run: random, "
                   "ask-new-viewpoint, or the upper references ask-new-viewpoint-oracle and oracle-dialog "
                   "(gvdn.benchmark.baselines), on --house "
                   "(a named set such as r2r-val-unseen plays its committed episodes)")
    p.add_argument("--seeds", type=positive_int, default=3, help="with --baseline: seeds 0..N-1 (default 3)")
    p.add_argument("--episodes", type=_episodes, metavar="N|FILE|SET",
                   help="N fresh episodes, an episode file, or a named set's committed files "
                   "(r2r-val-unseen, r2r-test) (default: the run's own episodes); a file's "
                   "episodes each play their own noise seed")
    p.add_argument("--house", metavar="H[,H...]",
                   help="evaluate on these houses instead of the run's (houses it never saw: "
                   "the run's features must have a fixed size); a named set with committed "
                   "files (r2r-val-unseen, r2r-test) plays them, as the published figures do")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--trajectories", metavar="FILE",
                   help="also write the episodes' trajectories in R2R's layout, [{\"instr_id\", "
                   "\"trajectory\": [[viewpoint, heading, elevation], ...]}] (docs/benchmark.md), "
                   "for an external scorer")  # fmt: skip
    p.add_argument(
        "--operator-log",
        metavar="FILE",
        help="replay the human operators logged by `gvdn operator` as the operator "
        "(docs/operator.md, 'Replay'); the simulated operator answers what the log cannot",
    )
    p.add_argument("--replay-seed", type=seed, default=0, help="seed of the replay's draws")
    add_operator_option(p, "who answers the robot (default: the operator the run trained with)")
    p.set_defaults(run="gvdn.cli.evaluate_cmd:run")


def _episodes(text: str) -> int | str:
    """``--episodes``: a whole number of fresh episodes, or an episode file's path."""
    if text.strip().isdigit():
        return int_in(1, MAX_EVAL_EPISODES)(text)
    return text
