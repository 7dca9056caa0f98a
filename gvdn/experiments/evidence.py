"""Published results and their evidence: a results tree, regenerated and compared.

A *results tree* is what a repository commits to back a report (``docs/results/``)::

    TREE/RESULTS.md                              the report, written by `gvdn plot`
    TREE/figures/                                every figure (PNG, PDF) and final_success.md
    TREE/reproduce.json                          the exact commands and wall times
    TREE/runs/<method>__<house>__<seed>/         each run's metrics.csv and config.toml

`publish` copies a grid's evidence (never its checkpoints) into a tree and draws the report
from the copy, so that what is published is exactly what the copy regenerates. `check_tree`
regenerates a tree into a scratch folder and lists every difference from what was committed;
the test suite runs it on every tree, so a report can never drift from its evidence.
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.experiments import cross_house
from gvdn.experiments.cross_house import EXPERIMENT_FILE
from gvdn.experiments.report import METRICS_FILE, REPORT_FILE, REPRODUCE_FILE, load_runs

RUNS_DIR = "runs"
FIGURES_DIR = "figures"
EVIDENCE_FILES = (METRICS_FILE, "config.toml", "dialogs.json", "unseen.json")
"""what `publish` copies of each run when present (checkpoints are large and not evidence)"""
REQUIRED_FILES = (METRICS_FILE, "config.toml")
"""what every committed run must have (dialogs.json exists for methods that talk)"""
VOLATILE_LINE = re.compile(r"wall[ _](time|seconds)|\b\d{4}-\d{2}-\d{2}T\d{2}:\d{2}")
"""report lines that record dates or wall times: the only lines allowed to differ"""
README_TABLE = re.compile(
    r"<!-- results-table: (?P<source>\S+) -->\n(?P<table>.*?)<!-- /results-table -->", re.S
)
"""a README block that quotes a table of a RESULTS.md (the path is relative to the README)"""


def is_tree(path: Path) -> bool:
    """Whether ``path`` is laid out as a results tree (it has a ``runs/`` folder)."""
    return (path / RUNS_DIR).is_dir()


def runs_and_output(path: Path) -> tuple[Path, Path]:
    """(directory holding the run directories, directory the report goes to) of a grid or tree.

    A grid (``gvdn reproduce --out``) holds its runs, reproduce.json and report in one folder;
    a tree keeps the runs under ``runs/`` and reproduce.json and the report beside them.
    """
    return (path / RUNS_DIR, path) if is_tree(path) else (path, path)


def find_trees(root: Path) -> list[Path]:
    """Every results tree under ``root`` that has a RESULTS.md, sorted."""
    return sorted(p.parent for p in root.rglob(REPORT_FILE) if p.parent.is_dir())


def publish(grid: Path, tree: Path) -> list[Path]:
    """Copy a grid's evidence into ``tree`` and draw its figures and report from the copy.

    Returns the figure paths. Refuses a tree that already holds runs other than the grid's, so
    a published report never mixes two grids unnoticed.
    """
    from gvdn.experiments.report import read_invocations

    runs = [r.path for r in load_runs(grid)]
    if not runs:
        raise ConfigError(f"{grid}: no run directories with a metrics.csv to publish")
    target = tree / RUNS_DIR
    names = {r.name for r in runs}
    present = [p.name for p in target.iterdir() if p.is_dir()] if target.is_dir() else []
    stale = sorted(set(present) - names)
    if stale:
        raise ConfigError(
            f"{target} holds runs not in {grid} (e.g. {stale[0]}); publish into an empty tree"
        )
    for run in runs:
        for name in EVIDENCE_FILES:
            if (run / name).is_file():
                (target / run.name).mkdir(parents=True, exist_ok=True)
                shutil.copyfile(run / name, target / run.name / name)
    if read_invocations(grid):
        shutil.copyfile(grid / REPRODUCE_FILE, tree / REPRODUCE_FILE)
    if (grid / EXPERIMENT_FILE).is_file():
        shutil.copyfile(grid / EXPERIMENT_FILE, tree / EXPERIMENT_FILE)
    return draw(tree)


def draw(path: Path, out: Path | None = None) -> list[Path]:
    """Draw the figures and RESULTS.md of a grid or tree (into ``out``, default its own)."""
    from gvdn.experiments.plots import plot_all
    from gvdn.experiments.report import read_invocations, render_report
    from gvdn.experiments.storage import atomic_write_text

    runs_dir, default_out = runs_and_output(path)
    out = out if out is not None else default_out
    figures = plot_all(runs_dir, out)
    relative = [str(p.relative_to(out)) for p in figures]
    experiment = cross_house.read_spec(default_out)
    if experiment is not None:
        text = cross_house.render(runs_dir, experiment, read_invocations(default_out))
    else:
        text = render_report(load_runs(runs_dir), read_invocations(default_out), relative)
    atomic_write_text(out / REPORT_FILE, text)
    return figures


@dataclass(frozen=True)
class Difference:
    """One way a regenerated tree differs from the committed one."""

    where: str
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}"


def check_tree(tree: Path, scratch: Path) -> list[Difference]:
    """Regenerate ``tree`` into ``scratch`` and list what differs from the committed files.

    Checked: every run directory has its evidence files; RESULTS.md matches line for line
    except lines that record dates or wall times; the figure files are the same set, each
    regenerated and non-empty; ``figures/final_success.md`` matches exactly.
    """
    out: list[Difference] = []
    runs = tree / RUNS_DIR
    if not runs.is_dir():
        return [Difference(str(tree), f"no {RUNS_DIR}/ folder: the report has no evidence")]
    for run in sorted(p.parent for p in runs.rglob(METRICS_FILE)):
        for name in REQUIRED_FILES:
            if not (run / name).is_file():
                out.append(Difference(str(run), f"{name} missing"))
    draw(tree, scratch)
    out += _compare_reports(tree / REPORT_FILE, scratch / REPORT_FILE)
    out += _compare_figures(tree / FIGURES_DIR, scratch / FIGURES_DIR)
    return out


def _compare_reports(committed: Path, fresh: Path) -> list[Difference]:
    old = committed.read_text(encoding="utf-8").splitlines()
    new = fresh.read_text(encoding="utf-8").splitlines()
    out = []
    if len(old) != len(new):
        out.append(
            Difference(str(committed), f"{len(old)} lines committed, {len(new)} regenerated")
        )
    for number, (a, b) in enumerate(zip(old, new, strict=False), start=1):
        if a != b and not (VOLATILE_LINE.search(a) and VOLATILE_LINE.search(b)):
            out.append(Difference(f"{committed}:{number}", f"committed {a!r}, regenerated {b!r}"))
    return out


def _compare_figures(committed: Path, fresh: Path) -> list[Difference]:
    old = {p.name for p in committed.iterdir()} if committed.is_dir() else set()
    new = {p.name for p in fresh.iterdir()} if fresh.is_dir() else set()
    out = [
        Difference(str(committed / n), "committed but not regenerated") for n in sorted(old - new)
    ]
    out += [
        Difference(str(committed / n), "regenerated but not committed") for n in sorted(new - old)
    ]
    for name in sorted(old & new):
        if (fresh / name).stat().st_size == 0:
            out.append(Difference(str(fresh / name), "regenerated empty"))
        elif (
            name.endswith(".md") and (fresh / name).read_bytes() != (committed / name).read_bytes()
        ):
            out.append(Difference(str(committed / name), "differs from the regenerated table"))
    return out


def readme_tables(readme: Path) -> Iterator[tuple[Path, str]]:
    """(the RESULTS.md it quotes, the table text) of each results-table block of a README."""
    for match in README_TABLE.finditer(readme.read_text(encoding="utf-8")):
        yield readme.parent / match["source"], match["table"]


def check_readme_table(source: Path, table: str) -> list[Difference]:
    """Every row of a README table must be a line of the RESULTS.md it names, in order."""
    if not source.is_file():
        return [Difference(str(source), "named by a README results table, but missing")]
    lines = source.read_text(encoding="utf-8").splitlines()
    rows = [row for row in table.strip().splitlines() if row.strip()]
    for start in range(len(lines) - len(rows) + 1):
        if lines[start : start + len(rows)] == rows:
            return []
    missing = [row for row in rows if row not in lines]
    detail = f"row {missing[0]!r} is not in it" if missing else "rows are not consecutive in it"
    return [Difference(str(source), f"the README table differs from it: {detail}")]
