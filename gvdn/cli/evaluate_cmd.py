"""``gvdn evaluate``: not yet available."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser("evaluate", help="(not yet available)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Not yet available."""
    raise SystemExit("gvdn evaluate: not yet available")
