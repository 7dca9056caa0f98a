"""The ``gvdn`` command line: the one place that parses argv and configures logging.

Every command is a module of this package with ``add_parser(subparsers)`` and ``run(args)``;
a `GvdnError` becomes a one-line message on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from gvdn.errors import GvdnError

COMMANDS = (
    "houses",
    "perception",
    "data",
    "bench",
    "dialog",
    "operator",
    "train",
    "evaluate",
    "episodes",
    "reproduce",
    "plot",
    "demo",
)


class OneLineUsage(argparse.HelpFormatter):
    """A usage line that fits on one line: the positional and required arguments, then
    ``[options]`` (``--help`` lists them all). argparse's own lists every option and wraps it
    over several lines."""

    def _format_usage(self, usage, actions, groups, prefix):  # type: ignore[no-untyped-def]
        if usage is not None:
            return super()._format_usage(usage, actions, groups, prefix)
        shown = [a for a in actions if not a.option_strings or a.required]
        text = super()._format_usage(None, shown, [], prefix).rstrip("\n")
        if len(shown) < len(actions):
            text += " [options]"
        return " ".join(text.split()) + "\n\n"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    from gvdn import __version__

    parser = argparse.ArgumentParser(
        prog="gvdn",
        formatter_class=OneLineUsage,
        description="Goal-oriented vision-and-dialog navigation (GVDN): houses, environments, "
        "agents and the paper's experiments.",
    )
    parser.add_argument("--version", action="version", version=f"gvdn {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"gvdn.cli.{name}_cmd").add_parser(sub)
    _one_line_usage(parser)
    return parser


def _one_line_usage(parser: argparse.ArgumentParser) -> None:
    """Give every parser and subparser, however deep, the `OneLineUsage` formatter."""
    parser.formatter_class = OneLineUsage
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _one_line_usage(child)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.run(args) or 0)
    except GvdnError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        # a path from non-UTF-8 argv holds surrogates: escape them rather than fail to print
        line = f"gvdn {args.command}: error: {message}".encode("utf-8", "backslashreplace")
        print(line.decode("utf-8"), file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except KeyboardInterrupt:
        print(f"gvdn {args.command}: interrupted", file=sys.stderr)
        return 130
