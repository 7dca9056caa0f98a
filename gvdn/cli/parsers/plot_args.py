"""``gvdn plot``'s options; the command is `gvdn.cli.plot_cmd`."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "plot",
        help="redraw the figures and RESULTS.md of grids of runs",
        description="Read the runs' metrics.csv, config.toml and dialogs.json files and draw "
        "Fig. 2 "
        "(success rate), Fig. 4 (successful dialogs), Figs. 5-6 (total cost), dialogs per episode, "
        "dialog turns, dialogs that name a wrong room and the final-success table as PNG and PDF "
        "into OUT/figures/ (OUT/figures/<condition>/ per condition), then write OUT/RESULTS.md. "
        "Each PATH is a grid directory (gvdn reproduce --out: run directories "
        "<method>__<house>__<seed> beside reproduce.json) or a results tree (runs under "
        "PATH/runs/<condition>/, as docs/results/ commits them). A condition is the runs' "
        "perception and features, from their config.toml. Several PATHs make one report "
        "covering every condition (give --out or --publish). With "
        "--publish TREE, each grid's evidence (each run's metrics.csv, config.toml and "
        "dialogs.json, and reproduce.json; no checkpoints) is copied into TREE/runs/<condition>/ "
        "and the report drawn there; each grid must hold one condition.",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="grid directories or results trees")
    p.add_argument("--out", metavar="DIR", help="where figures/ and RESULTS.md go (default PATH)")
    p.add_argument("--publish", metavar="TREE", help="copy the evidence into TREE and draw there")
    p.set_defaults(run="gvdn.cli.plot_cmd:run")
