"""``gvdn plot``: redraw every figure and RESULTS.md of one or more grids from their run files.

Options: `gvdn.cli.parsers.plot_args`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.experiments.locks import directory_lock
from gvdn.reporting.evidence import publish
from gvdn.reporting.report import REPORT_FILE, draw, load


def run(args: argparse.Namespace) -> int:
    """Plot and report."""
    paths = [Path(p) for p in args.paths]
    for path in paths:
        if not path.is_dir():
            raise ConfigError(f"{path}: no such directory")
    if args.publish and args.out:
        raise ConfigError("--publish draws into TREE; drop --out")
    if len(paths) > 1 and not (args.publish or args.out):
        raise ConfigError(
            "several grids make one report: say where it goes (--out DIR or --publish TREE)"
        )
    if args.publish:
        out = Path(args.publish)
        with directory_lock(out, "publishing"):  # two publishers would mix their copies
            figures = publish(paths, out)
            run_set = load([out])
    else:
        out = Path(args.out) if args.out else paths[0]
        figures = draw(paths, out)
        run_set = load(paths)
    print(f"{len(figures)} figures (PNG + PDF) in {out / 'figures'}; {out / REPORT_FILE}")
    for condition in run_set.conditions:
        if not run_set.invocations.get(condition.name) and not run_set.invocations.get(""):
            print(
                f"(no reproduce.json for condition {condition.name}: "
                "the report has no command line or wall time)"
            )
    return 0
