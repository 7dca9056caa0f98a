"""``gvdn operator``'s options; the command is `gvdn.cli.operator_cmd`."""

from __future__ import annotations

import argparse

from gvdn.cli.common import add_data_dir, int_in, port, seconds

LOG_NAME = "operator_log.jsonl"
"""the log's file name in its default folder, the user data directory: never the current
directory nor a run directory, either of which may be inside a checkout (the published runs
under docs/results/ are)"""

MAX_STEP_DELAY = 60.0
"""--step-delay's upper bound (s): a longer pause between moves is a typo, not a choice"""
MAX_IDLE_TIMEOUT = 7 * 24 * 3600.0
"""--idle-timeout's upper bound (s): a week"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "operator",
        help="serve a web page in which you play the remote operator",
        description="Start a local web server whose page lets a person play the remote "
        "operator: the robot describes what it sees, the person finds its room on the house "
        "plan and the robot gets directions planned from there. Prints the URL. The same JSON "
        "API serves scripts (docs/operator.md).",
    )
    p.add_argument(
        "--house", help="house-I, house-II or a scan id (default: the run's, else house-I)"
    )
    p.add_argument(
        "--robot",
        default="rule",
        metavar="RUN_DIR|NAME|rule|terminal",
        help="who plays the robot: a trained run directory (gvdn-* or nav-rbd-*) or a published "
        "policy's name (gvdn policies), the "
        "rule-based robot, or a person at this terminal (default: rule)",
    )
    p.add_argument("--target", metavar="CATEGORY", help="target of new episodes (default: drawn)")
    p.add_argument(
        "--port", type=port, default=8765, help="TCP port, 0 = any free one (default: 8765)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1)")
    p.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also answer requests that reach the server by this host name (repeatable); "
        "besides it takes the --host address, and for a loopback or wildcard --host the "
        "loopback names (and for a wildcard the machine's names and any IP address)",
    )
    p.add_argument(
        "--log",
        metavar="FILE",
        help=f"JSONL file every dialog is appended to (default: {LOG_NAME} in the user "
        "data directory, $XDG_DATA_HOME/gvdn or ~/.local/share/gvdn on Linux)",
    )
    p.add_argument(
        "--step-delay",
        type=seconds(MAX_STEP_DELAY),
        default=0.2,
        metavar="SECONDS",
        help="pause after each robot move, so a person sees it moving (default: 0.2)",
    )
    p.add_argument(
        "--idle-timeout",
        type=seconds(MAX_IDLE_TIMEOUT, positive=True),
        default=3600.0,
        metavar="SECONDS",
        help="abandon an episode whose operator stays silent this long (default: 3600)",
    )
    p.add_argument("--header-timeout", type=seconds(300, positive=True), default=10.0,
                   metavar="SECONDS", help="close a connection whose request line and headers "
                   "have not arrived within this (408; default: 10)")  # fmt: skip
    p.add_argument("--body-timeout", type=seconds(300, positive=True), default=30.0,
                   metavar="SECONDS", help="close a connection whose body has not arrived this "
                   "long after its headers (default: 30)")  # fmt: skip
    p.add_argument("--max-connections", type=int_in(1, 100_000), default=1000, metavar="N",
                   help="answer connections beyond this many open ones 503 and close them "
                   "(default: 1000)")  # fmt: skip
    add_data_dir(p)
    p.set_defaults(run="gvdn.cli.operator_cmd:run")
