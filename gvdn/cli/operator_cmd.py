"""``gvdn operator``: serve the page in which a person plays the remote operator (docs/design.md §10).

The robot is a trained run (``--robot RUN_DIR``), the rule-based robot (``rule``, the default)
or a person at this terminal (``terminal``); the ``rule`` robot is always offered besides.
Every dialog is appended to ``--log`` as one JSON line. See docs/operator.md.
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import sys
from pathlib import Path

from gvdn.cli.common import add_data_dir, int_in, port, seconds
from gvdn.errors import ConfigError, DependencyNotInstalled

LOG_NAME = "operator_log.jsonl"
"""the log's file name in its default folder, the user data directory: never the current
directory nor a run directory, either of which may be inside a checkout (the published runs
under docs/results/ are)"""

MAX_STEP_DELAY = 60.0
"""--step-delay's upper bound (s): a longer pause between moves is a typo, not a choice"""
MAX_IDLE_TIMEOUT = 7 * 24 * 3600.0
"""--idle-timeout's upper bound (s): a week"""


def default_log(robot: str) -> Path:  # noqa: ARG001  (every robot logs to the same place)
    """Where dialogs go without ``--log``: the user data directory (``$XDG_DATA_HOME/gvdn``,
    by default ``~/.local/share/gvdn`` on Linux; platformdirs' folder elsewhere), whoever plays
    the robot. Each logged dialog names its robot."""
    from platformdirs import user_data_dir

    return Path(user_data_dir("gvdn")) / LOG_NAME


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
        metavar="RUN_DIR|rule|terminal",
        help="who plays the robot: a trained run directory (gvdn-* or nav-rbd-*), the "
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
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Build the robots and the app, then serve until Ctrl-C."""
    try:
        from gvdn.web.app import ServerState, create_app
        from gvdn.web.guard import WILDCARDS, HostPolicy, is_loopback
        from gvdn.web.server import bind, serve
    except ImportError as exc:
        raise DependencyNotInstalled(
            f"gvdn operator needs FastAPI, uvicorn and sse-starlette ({exc.name} is missing): "
            "pip install 'gvdn[web]'"
        ) from None
    from gvdn.dialog.operator_log import LogWriter
    from gvdn.envs.setup import resolve_house
    from gvdn.web.robots import RuleRobot

    robot = _robot(args.robot)
    house = robot.house
    if house is None:
        house = resolve_house(args.house or "house-I", args.data_dir)
    elif args.house and args.house not in (house.name, house.scan):
        raise ConfigError(f"--house {args.house} differs from the run's house {house.name}")
    robots = {robot.name: robot}
    robots.setdefault("rule", RuleRobot())
    if args.target is not None:
        names = [t.category for t in robot.targets(house)]
        if args.target not in names:
            raise ConfigError(
                f"--target {args.target!r} is not a target in {house.name}: "
                f"use one of {', '.join(names)}"
            )
    log_path = (Path(args.log) if args.log else default_log(args.robot)).resolve()
    if not args.log:  # the default folder may not exist yet; a --log FILE's is the user's
        log_path.parent.mkdir(parents=True, exist_ok=True)
    log_writer = LogWriter(log_path)
    log_writer.check()
    state = ServerState(
        house,
        robots,
        robot.name,
        log_writer,
        args.target,
        step_delay=args.step_delay,
        idle_timeout=args.idle_timeout,
        hosts=HostPolicy.for_bind(args.host, args.allow_host),
    )
    sock = bind(args.host, args.port)

    def ready(url: str) -> None:
        print(
            f"gvdn operator: open {url} (house {house.name}, robot {robot.name}); "
            f"dialogs are appended to {log_path}; Ctrl-C stops",
            flush=True,
        )
        if not is_loopback(args.host):
            port = sock.getsockname()[1]
            where = (f"every interface; other machines open http://{socket.getfqdn()}:{port}/"
                     if args.host in WILDCARDS else args.host)  # fmt: skip
            print(
                f"gvdn operator: warning: listening on {where}, not only this machine",
                file=sys.stderr,
            )

    with contextlib.suppress(KeyboardInterrupt):  # uvicorn re-raises Ctrl-C after shutting down
        serve(create_app(state), sock, ready, header_timeout=args.header_timeout,
              body_timeout=args.body_timeout, max_connections=args.max_connections)
    print("gvdn operator: stopped", flush=True)
    return 0


def _robot(spec: str):
    from gvdn.web.robots import RuleRobot

    if spec == "rule":
        return RuleRobot()
    if spec == "terminal":
        from gvdn.cli.terminal_robot import TerminalRobot

        return TerminalRobot()
    path = Path(spec)
    if not path.is_dir():
        raise ConfigError(f"--robot {spec!r}: not a run directory, 'rule' or 'terminal'")
    from gvdn.web.run_robot import RunRobot

    return RunRobot(path)
