"""The ``gvdn`` command line: the one place that parses argv and configures logging.

Each command has two modules. ``gvdn.cli.parsers.<name>_args`` holds its
``add_parser(subparsers)``: its options, help texts and argparse checks, importing argparse and light helpers only
(`gvdn.cli.common`, `gvdn.cli.parsers.defaults`), since every ``gvdn`` call, ``--help``
included, builds the whole parser. ``gvdn.cli.<name>_cmd`` holds its body, ``run(args)``, with
its imports (torch, the trainer, ...) at the top. A parser names its body by a string,
``set_defaults(run="gvdn.cli.<name>_cmd:run")`` (an action of ``gvdn data`` names
``run_download`` or ``run_where``), and `main` imports that module only after parsing, so
only the command that runs pays for its imports (tests/test_cli_imports.py checks that
building the parser imports no torch, matplotlib, FastAPI nor the trainer).

A `GvdnError` becomes a one-line message on stderr and exit status 2; Ctrl-C exits 130 and a
SIGTERM that a command turned into `Terminated` 143, each after the command's clean-up.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Callable, Iterable, Sequence

from gvdn import __version__
from gvdn.cli.parsers import (
    bench_args,
    data_args,
    demo_args,
    dialog_args,
    episodes_args,
    evaluate_args,
    houses_args,
    operator_args,
    perception_args,
    plot_args,
    policies_args,
    reproduce_args,
    train_args,
)
from gvdn.errors import GvdnError, Terminated

PARSERS = (houses_args, perception_args, data_args, bench_args, dialog_args, operator_args,
           train_args, evaluate_args, policies_args, episodes_args, reproduce_args, plot_args,
           demo_args)  # fmt: skip
"""the commands' parser modules, in the order ``gvdn --help`` lists them"""

COMMANDS = tuple(p.__name__.rpartition(".")[2].removesuffix("_args") for p in PARSERS)
"""the commands' names"""

Run = Callable[[argparse.Namespace], int | None]
"""a command's body: the exit status (None: 0)"""


class OneLineUsage(argparse.HelpFormatter):
    """A usage line that fits on one line: the positional and required arguments, then
    ``[options]`` (``--help`` lists them all). argparse's own lists every option and wraps it
    over several lines."""

    def _format_usage(
        self,
        usage: str | None,
        actions: Iterable[argparse.Action],
        groups: Iterable[argparse._MutuallyExclusiveGroup],
        prefix: str | None,
    ) -> str:
        if usage is not None:
            return super()._format_usage(usage, actions, groups, prefix)
        every = list(actions)
        shown = [a for a in every if not a.option_strings or a.required]
        text = super()._format_usage(None, shown, [], prefix).rstrip("\n")
        if len(shown) < len(every):
            text += " [options]"
        return " ".join(text.split()) + "\n\n"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand (light: see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog="gvdn",
        formatter_class=OneLineUsage,
        description="Goal-oriented vision-and-dialog navigation (GVDN): houses, environments, "
        "agents and the paper's experiments.",
    )
    parser.add_argument("--version", action="version", version=f"gvdn {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in PARSERS:
        command.add_parser(sub)
    _one_line_usage(parser)
    return parser


def _one_line_usage(parser: argparse.ArgumentParser) -> None:
    """Give every parser and subparser, however deep, the `OneLineUsage` formatter."""
    parser.formatter_class = OneLineUsage
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _one_line_usage(child)


def resolve(target: str) -> Run:
    """The body a parser names, ``"gvdn.cli.train_cmd:run"``: its module is imported now."""
    module, _, name = target.partition(":")
    run: Run = getattr(importlib.import_module(module), name)
    return run


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(resolve(args.run)(args) or 0)
    except GvdnError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        # a path from non-UTF-8 argv holds surrogates: escape them rather than fail to print
        line = f"gvdn {args.command}: error: {message}".encode("utf-8", "backslashreplace")
        print(line.decode("utf-8"), file=sys.stderr)
        return exc.exit_status
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except KeyboardInterrupt:
        print(f"gvdn {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"gvdn {args.command}: terminated", file=sys.stderr)
        return 143
