"""``gvdn operator``: serve the page in which a person plays the remote operator (docs/design.md §10).

The robot is a trained run (``--robot RUN_DIR``), the rule-based robot (``rule``, the default)
or a person at this terminal (``terminal``); the ``rule`` robot is always offered besides.
Every dialog is appended to ``--log`` as one JSON line. See docs/operator.md. Options:
`gvdn.cli.parsers.operator_args`.
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import sys
from pathlib import Path

from platformdirs import user_data_dir

from gvdn.cli.parsers.operator_args import LOG_NAME
from gvdn.cli.terminal_robot import TerminalRobot
from gvdn.experiments.published import policy_names
from gvdn.dialog.operator_log import LogWriter
from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError, DependencyNotInstalled
from gvdn.web.robots import Robot, RuleRobot
from gvdn.web.run_robot import RunRobot

_web_missing: ImportError | None = None
"""why the [web] extra (FastAPI, uvicorn, sse-starlette) did not import, if it did not: this
module is imported only to run ``gvdn operator``, which then says what to install"""
try:
    from gvdn.web.app import ServerState, create_app
    from gvdn.web.guard import WILDCARDS, HostPolicy, is_loopback
    from gvdn.web.server import bind, serve
except ImportError as exc:
    _web_missing = exc


def default_log(robot: str) -> Path:  # noqa: ARG001  (every robot logs to the same place)
    """Where dialogs go without ``--log``: the user data directory (``$XDG_DATA_HOME/gvdn``,
    by default ``~/.local/share/gvdn`` on Linux; platformdirs' folder elsewhere), whoever plays
    the robot. Each logged dialog names its robot."""
    return Path(user_data_dir("gvdn")) / LOG_NAME


def run(args: argparse.Namespace) -> int:
    """Build the robots and the app, then serve until Ctrl-C."""
    if _web_missing is not None:
        raise DependencyNotInstalled(
            f"gvdn operator needs FastAPI, uvicorn and sse-starlette ({_web_missing.name} is "
            "missing): pip install 'gvdn[web]'"
        )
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


def _robot(spec: str) -> Robot:
    if spec == "rule":
        return RuleRobot()
    if spec == "terminal":
        return TerminalRobot()
    path = Path(spec)
    if not path.is_dir():
        named = policy_names()
        if spec not in named:
            raise ConfigError(f"--robot {spec!r}: not a run directory, a published policy's name "
                              "(gvdn policies), 'rule' or 'terminal'")  # fmt: skip
        path = named[spec]
    return RunRobot(path)
