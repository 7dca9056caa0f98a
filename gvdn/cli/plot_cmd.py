"""``gvdn plot``: redraw every figure and RESULTS.md of a grid from its metrics.csv files alone."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the command."""
    p = sub.add_parser(
        "plot",
        help="redraw the figures and RESULTS.md of a grid of runs",
        description="Read RUNS_DIR/*/metrics.csv (run directories named <method>__<house>__<seed>, "
        "as gvdn reproduce writes them) and draw Fig. 2 (success rate), Fig. 4 (successful "
        "dialogs), Figs. 5-6 (total cost), dialogs per episode, dialog turns and the final-success "
        "table as PNG and PDF into OUT/figures/, then write OUT/RESULTS.md.",
    )
    p.add_argument("runs_dir", metavar="RUNS_DIR", help="a grid directory (gvdn reproduce --out)")
    p.add_argument("--out", metavar="DIR", help="where figures/ and RESULTS.md go (default RUNS_DIR)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Plot and report."""
    from gvdn.experiments.plots import plot_all
    from gvdn.experiments.report import REPRODUCE_FILE, load_runs, read_invocations, render_report
    from gvdn.experiments.storage import atomic_write_text

    runs_dir = Path(args.runs_dir)
    out = Path(args.out) if args.out else runs_dir
    figures = plot_all(runs_dir, out)
    relative = [str(p.relative_to(out)) for p in figures]
    text = render_report(load_runs(runs_dir), read_invocations(runs_dir), relative)
    report = out / "RESULTS.md"
    atomic_write_text(report, text)
    print(f"{len(figures)} figures (PNG + PDF) in {out / 'figures'}; {report}")
    if not (runs_dir / REPRODUCE_FILE).exists():
        print(f"(no {REPRODUCE_FILE} in {runs_dir}: the report has no command line or wall time)")
    return 0
