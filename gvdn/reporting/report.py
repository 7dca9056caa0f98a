"""The report of a set of runs: every figure and RESULTS.md, drawn from the run files alone.

The parts live beside it in `gvdn.reporting` (runs, curves, stats, claims, dialogs,
dialog_tables, markdown, plots; a cross-house grid's report is `cross_house_report`); this
module puts them together for `gvdn plot` and `gvdn reproduce`. Its input is one or more grids
(``gvdn reproduce --out``) or results trees; several are merged into one report that covers
every condition they hold.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.experiments import cross_house
from gvdn.experiments.storage import atomic_write_text
from gvdn.reporting import cross_house_report
from gvdn.reporting.curves import FINAL_EVALS, final_value
from gvdn.reporting.markdown import render_report, write_report
from gvdn.reporting.plots import FIGURES_DIR, plot_run_set
from gvdn.reporting.runs import (
    REPORT_FILE,
    REPRODUCE_FILE,
    RunSet,
    label,
    load_run_set,
    load_runs,
    read_invocations,
    runs_root,
)

__all__ = ["FINAL_EVALS", "REPORT_FILE", "REPRODUCE_FILE", "draw", "final_value", "label", "load",
           "load_runs", "read_invocations", "render_report", "write_report"]  # fmt: skip

log = logging.getLogger(__name__)
FIGURE_SUFFIXES = (".png", ".pdf", ".md")


def load(paths: Sequence[Path]) -> RunSet:
    """The runs of every path in one set (a run may appear once per condition)."""
    if not paths:
        raise ConfigError("no grid or results tree given")
    run_set = load_run_set(paths[0])
    for path in paths[1:]:
        run_set = run_set.merged(load_run_set(path))
    return run_set


def draw(paths: Sequence[Path], out: Path | None = None) -> list[Path]:
    """Draw the figures and RESULTS.md of the runs under ``paths`` into ``out``; PNG paths.

    A cross-house grid or tree (one with an experiment.json) gets the cross-house report
    (`gvdn.reporting.cross_house_report.render`) beside the same figures.

    ``out`` defaults to the one path given. Figure files under ``out/figures`` that this
    drawing did not write (a layout or a method that is gone) are removed, so that a report
    redrawn in place shows exactly its runs.
    """
    if out is None:
        if len(paths) != 1:
            raise ConfigError(
                "several grids make one report: say where it goes (--out or --publish)"
            )
        out = paths[0]
    run_set = load(paths)
    if not run_set.runs:
        raise ConfigError(f"{', '.join(map(str, paths))}: no run directories with a metrics.csv")
    figures = plot_run_set(run_set, out)
    _remove_stale(out / FIGURES_DIR, figures)
    relative = [str(p.relative_to(out)) for p in figures]
    experiment = cross_house.read_spec(paths[0]) if len(paths) == 1 else None
    if experiment is not None:  # a cross-house grid or tree: its own report
        invocations = [inv for condition in run_set.invocations.values() for inv in condition]
        text = cross_house_report.render(runs_root(paths[0]), experiment, invocations)
    else:
        text = render_report(run_set, relative)
    atomic_write_text(out / REPORT_FILE, text)
    return figures


def _remove_stale(folder: Path, pngs: Sequence[Path]) -> None:
    written = {p for png in pngs for p in (png, png.with_suffix(".pdf"))}
    written |= {p.parent / "final_success.md" for p in pngs}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.suffix in FIGURE_SUFFIXES and path not in written:
            log.info("removing %s: not a figure of these runs", path)
            path.unlink()
    for sub in sorted((p for p in folder.rglob("*") if p.is_dir()), reverse=True):
        if not any(sub.iterdir()):
            sub.rmdir()
