"""``gvdn plot``: redraw every figure and RESULTS.md of one or more grids from their run files."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "plot",
        help="redraw the figures and RESULTS.md of grids of runs",
        description="Read the runs' metrics.csv, config.toml and dialogs.json files and draw "
        "Fig. 2 "
        "(success rate), Fig. 4 (successful dialogs), Figs. 5-6 (total cost), dialogs per episode, "
        "dialog turns, dialogs that name a wrong room and the final-success table as PNG and PDF "
        "into OUT/figures/ (OUT/figures/<world>/ per world), then write OUT/RESULTS.md. Each PATH "
        "is a grid directory (gvdn reproduce --out: run directories <method>__<house>__<seed> "
        "beside reproduce.json) or a results tree (runs under PATH/runs/<world>/, as docs/results/ "
        "commits them). A world is the runs' perception and features, from their config.toml. "
        "Several PATHs make one report covering every world (give --out or --publish). With "
        "--publish TREE, each grid's evidence (each run's metrics.csv, config.toml and "
        "dialogs.json, and reproduce.json; no checkpoints) is copied into TREE/runs/<world>/ "
        "and the report drawn there; each grid must hold one world.",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="grid directories or results trees")
    p.add_argument("--out", metavar="DIR", help="where figures/ and RESULTS.md go (default PATH)")
    p.add_argument("--publish", metavar="TREE", help="copy the evidence into TREE and draw there")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Plot and report."""
    from gvdn.errors import ConfigError
    from gvdn.experiments.evidence import publish
    from gvdn.experiments.report import REPORT_FILE, draw, load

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
        from gvdn.experiments.locks import directory_lock

        out = Path(args.publish)
        with directory_lock(out, "publishing"):  # two publishers would mix their copies
            figures = publish(paths, out)
            run_set = load([out])
    else:
        out = Path(args.out) if args.out else paths[0]
        figures = draw(paths, out)
        run_set = load(paths)
    print(f"{len(figures)} figures (PNG + PDF) in {out / 'figures'}; {out / REPORT_FILE}")
    for world in run_set.worlds:
        if not run_set.invocations.get(world.name) and not run_set.invocations.get(""):
            print(
                f"(no reproduce.json for world {world.name}: "
                "the report has no command line or wall time)"
            )
    return 0
