"""``gvdn plot``: redraw every figure and RESULTS.md of a grid from its metrics.csv files alone."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "plot",
        help="redraw the figures and RESULTS.md of a grid of runs",
        description="Read the runs' metrics.csv files and draw Fig. 2 (success rate), Fig. 4 "
        "(successful dialogs), Figs. 5-6 (total cost), dialogs per episode, dialog turns and the "
        "final-success table as PNG and PDF into OUT/figures/, then write OUT/RESULTS.md. PATH is "
        "a grid directory (gvdn reproduce --out: run directories <method>__<house>__<seed> beside "
        "reproduce.json) or a results tree (runs under PATH/runs/, as docs/results/ commits them). "
        "With --publish TREE, the grid's evidence (each run's metrics.csv and config.toml, and "
        "reproduce.json; no checkpoints) is copied into TREE and the report drawn there.",
    )
    p.add_argument("path", metavar="PATH", help="a grid directory or a results tree")
    p.add_argument("--out", metavar="DIR", help="where figures/ and RESULTS.md go (default PATH)")
    p.add_argument("--publish", metavar="TREE", help="copy the evidence into TREE and draw there")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Plot and report."""
    from gvdn.errors import ConfigError
    from gvdn.experiments.evidence import draw, publish, runs_and_output
    from gvdn.experiments.report import REPORT_FILE, REPRODUCE_FILE

    path = Path(args.path)
    if not path.is_dir():
        raise ConfigError(f"{path}: no such directory")
    if args.publish and args.out:
        raise ConfigError("--publish draws into TREE; drop --out")
    if args.publish:
        out = Path(args.publish)
        figures = publish(path, out)
    else:
        out = Path(args.out) if args.out else runs_and_output(path)[1]
        figures = draw(path, out)
    print(f"{len(figures)} figures (PNG + PDF) in {out / 'figures'}; {out / REPORT_FILE}")
    source = out if args.publish else runs_and_output(path)[1]
    if not (source / REPRODUCE_FILE).exists():
        print(f"(no {REPRODUCE_FILE} in {source}: the report has no command line or wall time)")
    return 0
