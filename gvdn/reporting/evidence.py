"""Published results and their evidence: a results tree, regenerated and compared.

A *results tree* is what a repository commits to back a report (``docs/results/``)::

    TREE/RESULTS.md                                     the report, written by `gvdn plot`
    TREE/figures/<condition>/                           every figure (PNG, PDF), final_success.md
    TREE/runs/<condition>/reproduce.json                the condition's commands and wall times
    TREE/runs/<condition>/<method>__<house>__<seed>/    metrics.csv, config.toml, dialogs.json

``<condition>`` is the run's perception and features (`gvdn.reporting.conditions`,
e.g. ``line-of-sight_scene``, ``annotated_semantic``). The first edition's layout, one
condition with ``TREE/runs/<run>/``, ``TREE/reproduce.json`` and ``TREE/figures/``, is still
read. A cross-house tree also holds ``TREE/experiment.json`` and each run's ``unseen.json``
(`gvdn.experiments.cross_house`; its report is `gvdn.reporting.cross_house_report`), and is
published from its one grid.

`publish` copies the evidence of one or more grids (never checkpoints) into a tree, each grid
into its condition's folder, and draws the report from the copy, so that what is published is
exactly what the copy regenerates. `check_tree` regenerates a tree into a scratch folder and
lists every difference from what was committed; the test suite runs it on every tree, so a
report can never drift from its evidence.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from gvdn.errors import ConfigError
from gvdn.experiments.cross_house import BASELINES_FILE, EXPERIMENT_FILE, UNSEEN_FILE
from gvdn.experiments.methods import method_order
from gvdn.experiments.policies import POLICY_FILE
from gvdn.experiments.storage import atomic_copy, atomic_write_text
from gvdn.reporting.report import draw
from gvdn.reporting.runs import (
    CONFIG_FILE,
    DIALOGS_FILE,
    METRICS_FILE,
    REPORT_FILE,
    REPRODUCE_FILE,
    RUNS_DIR,
    load_run_set,
)
from gvdn.world.files import SMALL_JSON_LIMIT, read_bytes, read_json, read_text

FIGURES_DIR = "figures"
EVIDENCE_FILES = (METRICS_FILE, CONFIG_FILE, DIALOGS_FILE, UNSEEN_FILE, POLICY_FILE)
"""what `publish` copies of each run when present (checkpoints are large and not evidence)"""
REQUIRED_FILES = (METRICS_FILE, CONFIG_FILE)
"""what every committed run must have (dialogs.json exists for methods that talk)"""
VOLATILE_LINE = re.compile(r"wall[ _](time|seconds)|\b\d{4}-\d{2}-\d{2}T\d{2}:\d{2}")
"""report lines that record dates or wall times: the only lines allowed to differ"""
README_TABLE = re.compile(
    r"<!-- results-table: (?P<source>\S+) -->\n(?P<table>.*?)<!-- /results-table -->", re.S
)
"""a README block that quotes a table of a RESULTS.md (the path is relative to the README)"""


def find_trees(root: Path) -> list[Path]:
    """Every results tree under ``root`` that has a RESULTS.md, sorted."""
    return sorted(p.parent for p in root.rglob(REPORT_FILE) if p.parent.is_dir())


def evidence_files(tree: Path) -> list[Path]:
    """Every file under the tree's ``runs/`` (what must be committed)."""
    runs = tree / RUNS_DIR
    return sorted(p for p in runs.rglob("*") if p.is_file()) if runs.is_dir() else []


def publish(grids: Sequence[Path], tree: Path) -> list[Path]:
    """Copy the evidence of ``grids`` into ``tree``, each into its condition, and draw from the
    copy.

    Each grid must hold runs of one condition. Its runs go to ``tree/runs/<condition>/`` and its
    reproduce.json invocations to ``tree/runs/<condition>/reproduce.json`` (the invocations of
    several grids of one condition are kept in order). Refuses a tree that holds runs not in the
    grids, so a published report never mixes in runs unnoticed. A condition folder of the tree
    itself may be one of the grids (to add a condition to a published tree: give its condition
    folders and the new grid). Returns the figure paths.
    """
    if not grids:
        raise ConfigError("no grid to publish")
    experiments = [g / EXPERIMENT_FILE for g in grids if (g / EXPERIMENT_FILE).is_file()]
    if experiments and len(experiments) != len(grids):
        raise ConfigError(f"{experiments[0].parent} is a cross-house grid: publish it with cross-house grids only")
    if len({_same_experiment(e) for e in experiments}) > 1:
        raise ConfigError("the cross-house grids differ in more than their runs' config and methods: "
                          "publish each on its own")  # fmt: skip
    plan: dict[tuple[str, str], Path] = {}
    invocations: dict[str, list[dict]] = {}
    for grid in grids:
        run_set = load_run_set(grid)
        if not run_set.runs:
            raise ConfigError(f"{grid}: no run directories with a metrics.csv to publish")
        conditions = run_set.conditions
        if len(conditions) != 1:
            names = ", ".join(cond.name for cond in conditions)
            raise ConfigError(
                f"{grid} holds runs of {len(conditions)} conditions ({names}); "
                "publish one grid per condition"
            )
        condition = conditions[0].name
        for run in run_set.runs:
            if (condition, run.path.name) in plan:
                raise ConfigError(
                    f"run {run.path.name} of condition {condition} is in two of the grids"
                )
            plan[(condition, run.path.name)] = run.path
        for recorded in run_set.invocations.values():
            invocations.setdefault(condition, []).extend(recorded)
    target = tree / RUNS_DIR
    present = (
        {p.parent.relative_to(target) for p in target.rglob(METRICS_FILE)}
        if target.is_dir()
        else set()
    )
    stale = sorted(str(p) for p in present - {Path(cond) / name for cond, name in plan})
    if stale:
        raise ConfigError(
            f"{target} holds runs not in the grids (e.g. {stale[0]}); publish every grid of the "
            "tree at once, or into an empty tree"
        )
    for (condition, name), run in sorted(plan.items()):
        for file in EVIDENCE_FILES:
            destination = target / condition / name / file
            if (run / file).is_file() and not (destination.exists() and destination.samefile(run / file)):
                atomic_copy(run / file, destination)  # a full disk leaves the old copy whole
    for condition, recorded in invocations.items():
        if recorded:
            text = json.dumps({"invocations": recorded}, indent=2) + "\n"
            atomic_write_text(target / condition / REPRODUCE_FILE, text)
    if experiments:
        atomic_write_text(tree / EXPERIMENT_FILE, _tree_experiment(experiments))
        scored = [g / BASELINES_FILE for g in grids if (g / BASELINES_FILE).is_file()]
        published = tree / BASELINES_FILE  # the scripted rows: the grids share their houses
        if scored and not (published.exists() and published.samefile(scored[0])):
            atomic_copy(scored[0], published)
    return draw([tree])


def _same_experiment(path: Path) -> str:
    """A cross-house grid's spec without its runs' config, methods and frames (several grids of
    one experiment may differ in their features or variant, each a condition of the published
    tree, a condition may hold some of the methods only, and train for its own budget)."""
    spec = read_json(path, SMALL_JSON_LIMIT, "experiment record")
    for key in ("config", "methods", "frames"):  # the report gives each condition's frames
        spec.pop(key, None)
    return json.dumps(spec, sort_keys=True)


def _tree_experiment(experiments: Sequence[Path]) -> str:
    """The published tree's experiment.json: the first grid's, with every grid's methods."""
    specs = [read_json(p, SMALL_JSON_LIMIT, "experiment record") for p in experiments]
    given = {m for spec in specs for m in spec.get("methods", [])}
    merged = dict(specs[0], methods=method_order(given))
    return json.dumps(merged, indent=1) + "\n"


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
    except lines that record dates or wall times; the figure files (in every condition's folder)
    are the same set, each regenerated and non-empty; every ``final_success.md`` matches exactly.
    """
    out: list[Difference] = []
    runs = tree / RUNS_DIR
    if not runs.is_dir():
        return [Difference(str(tree), f"no {RUNS_DIR}/ folder: the report has no evidence")]
    for run in sorted(p.parent for p in runs.rglob(METRICS_FILE)):
        for name in REQUIRED_FILES:
            if not (run / name).is_file():
                out.append(Difference(str(run), f"{name} missing"))
    draw([tree], scratch)
    out += _compare_reports(tree / REPORT_FILE, scratch / REPORT_FILE)
    out += _compare_figures(tree / FIGURES_DIR, scratch / FIGURES_DIR)
    return out


def _compare_reports(committed: Path, fresh: Path) -> list[Difference]:
    old = read_text(committed, SMALL_JSON_LIMIT, "report").splitlines()
    new = read_text(fresh, SMALL_JSON_LIMIT, "report").splitlines()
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
    old = _files(committed)
    new = _files(fresh)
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
            name.endswith(".md") and read_bytes(fresh / name, SMALL_JSON_LIMIT, "table") != read_bytes(committed / name, SMALL_JSON_LIMIT, "table")
        ):
            out.append(Difference(str(committed / name), "differs from the regenerated table"))
    return out


def _files(folder: Path) -> set[str]:
    """Paths of the files under ``folder``, relative to it."""
    if not folder.is_dir():
        return set()
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def readme_tables(readme: Path) -> Iterator[tuple[Path, str]]:
    """(the RESULTS.md it quotes, the table text) of each results-table block of a README."""
    for match in README_TABLE.finditer(read_text(readme, SMALL_JSON_LIMIT, "README")):
        yield readme.parent / match["source"], match["table"]


def check_readme_table(source: Path, table: str) -> list[Difference]:
    """Every row of a README table must be a line of the RESULTS.md it names, in order."""
    if not source.is_file():
        return [Difference(str(source), "named by a README results table, but missing")]
    lines = read_text(source, SMALL_JSON_LIMIT, "report").splitlines()
    rows = [row for row in table.strip().splitlines() if row.strip()]
    for start in range(len(lines) - len(rows) + 1):
        if lines[start : start + len(rows)] == rows:
            return []
    missing = [row for row in rows if row not in lines]
    detail = f"row {missing[0]!r} is not in it" if missing else "rows are not consecutive in it"
    return [Difference(str(source), f"the README table differs from it: {detail}")]
