"""The dialog analyses, recomputed here from the files (metrics.csv, dialogs.json) by hand."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from gvdn.experiments.dialog_record import DIALOGS_FILE
from gvdn.reporting import runs as runs_module
from gvdn.reporting.dialogs import NO_INFORM, contexts, greedy_rates, misled_rates
from gvdn.reporting.markdown import render_report
from gvdn.reporting.runs import group, load_run_set, load_runs

from .synthetic_runs import ANNOTATED, LINE_OF_SIGHT, contrary, paper_like, write_grid

FRAMES = np.arange(0, 200_001, 10_000)


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_grid(tmp_path_factory.mktemp("grid"), paper_like,
                      methods=("nav-rbd-a2c", "gvdn-a"),
                      houses=("house-I",), seeds=(0, 1, 2), frames=FRAMES, condition=LINE_OF_SIGHT,
                      dialogs=True)  # fmt: skip


def test_the_file_name_is_the_recorders() -> None:
    assert runs_module.DIALOGS_FILE == DIALOGS_FILE


def test_misled_rates_are_sums_over_the_first_and_last_tenth(grid: Path) -> None:
    recs = group(load_runs(grid))[("gvdn-a", "house-I")]
    early, late = misled_rates(recs)
    expected_early, expected_late = [], []
    for seed in (0, 1, 2):
        with (grid / f"gvdn-a__house-I__{seed}" / "metrics.csv").open() as f:
            rows = [{k: float(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
        first = [r for r in rows if 0 < r["frames"] <= 20_000]  # first 10 % of 200k
        last = [r for r in rows if r["frames"] >= 180_000]
        for part, out in ((first, expected_early), (last, expected_late)):
            out.append(
                sum(r["misled_dialogs_in_window"] for r in part)
                / sum(r["dialogs_in_window"] for r in part)
            )
    assert early.values == pytest.approx(expected_early)
    assert late.values == pytest.approx(expected_late)
    assert early.mean > late.mean  # paper_like: fewer wrong rooms as training goes on


def test_runs_without_the_misled_column_have_no_rate(grid: Path, tmp_path: Path) -> None:
    old = write_grid(
        tmp_path, paper_like, methods=("gvdn-a",), houses=("house-I",), seeds=(0,), frames=FRAMES
    )
    path = old / "gvdn-a__house-I__0" / "metrics.csv"
    rows = list(csv.DictReader(path.open()))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(
            f, [c for c in rows[0] if c != "misled_dialogs_in_window"], extrasaction="ignore"
        )
        writer.writeheader()
        writer.writerows(rows)
    early, late = misled_rates(load_runs(old))
    assert early.values == () and late.values == ()
    assert early.format() == "—"


def test_greedy_rates_are_shares_of_viewpoints_per_seed(grid: Path) -> None:
    recs = group(load_runs(grid))[("gvdn-a", "house-I")]
    rates = greedy_rates(recs)
    expected = {"policy_misled": [], "policy_success": [], "differs": []}
    for seed in (0, 1, 2):
        record = json.loads((grid / f"gvdn-a__house-I__{seed}" / DIALOGS_FILE).read_text())
        vps = record["houses"][0]["viewpoints"]
        expected["policy_misled"].append(np.mean([v["policy"]["misled"] for v in vps]))
        expected["policy_success"].append(np.mean([v["policy"]["success"] for v in vps]))
        first = [
            [a for a in v[s]["acts"] if a.startswith("inform(")][:1]
            for v in vps
            for s in ("policy", "script")
        ]
        expected["differs"].append(
            np.mean([first[2 * i] != first[2 * i + 1] for i in range(len(vps))])
        )
    for name, values in expected.items():
        assert getattr(rates, name).values == pytest.approx(values), name
    assert rates.dialogs == 18 and rates.script_misled.values == (0.0, 0.0, 0.0)
    assert greedy_rates(recs, "house-II") is None
    rbd = greedy_rates(group(load_runs(grid))[("nav-rbd-a2c", "house-I")])
    assert rbd.differs.values == (0.0, 0.0, 0.0)  # the RBD methods' dialog is the script


def test_contexts_count_first_informs_by_room(grid: Path) -> None:
    [found] = contexts(group(load_runs(grid))[("gvdn-a", "house-I")]).values()
    by_room = {c.room: c for c in found}
    kitchen = by_room["kitchen"]
    # seeds 0, 2: inform(sofa) at both kitchen viewpoints; seed 1: inform(stove), inform(pot)
    assert kitchen.n == 6
    assert kitchen.top("policy") == [
        ("inform(sofa)", pytest.approx(4 / 6)),
        ("inform(stove)", pytest.approx(2 / 6)),
    ]
    assert kitchen.top("script") == [("inform(stove)", 1.0)]
    assert kitchen.differs
    assert kitchen.novel() == [("inform(sofa)", 4), ("inform(pot)", 2)]
    assert kitchen.rate("policy", "misled") == pytest.approx(4 / 6)
    assert by_room["lounge"].rate("policy", "success") == 1.0
    assert by_room["lounge"].policy[0].first_inform != NO_INFORM


def test_the_report_has_every_dialog_analysis_for_both_conditions(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    write_grid(tree / "runs" / "line-of-sight_scene", paper_like, methods=("nav-rbd-a2c", "gvdn-a"),
               houses=("house-I",), seeds=(0, 1), frames=FRAMES, condition=LINE_OF_SIGHT,
               dialogs=True)  # fmt: skip
    write_grid(tree / "runs" / "annotated_semantic", contrary, methods=("nav-rbd-a2c", "gvdn-a"),
               houses=("house-I",), seeds=(0, 1), frames=FRAMES, condition=ANNOTATED,
               dialogs=True)  # fmt: skip
    text = render_report(load_run_set(tree))
    dialogs = text.split("\n## Dialogs\n")[1].split("\n## Per-condition detail")[0]
    sections = dialogs.split("\n### ")[1:]
    assert [s.splitlines()[0] for s in sections] == [
        "Dialogs that name a wrong room",
        "Dialogs per episode over training (the dialog-loop pitfall, docs/design.md §3)",
        "Successful dialogs per evaluation window (Fig. 4)",
        "What the learned dialog says that the script does not",
    ]
    for section in sections:
        conditions = [line for line in section.splitlines() if line.startswith("#### ")]
        assert conditions == ["#### line-of-sight perception, scene features",
                          "#### annotated perception, semantic features"]  # fmt: skip
    learned = sections[3]
    assert "| kitchen | 6 |" not in learned  # two seeds: 2 kitchen viewpoints × 2
    assert (
        "| kitchen | 4 | `inform(sofa)` 50 %, `inform(stove)` 50 % | `inform(stove)` 100 % | no |"
        in learned
    )
    assert (
        "| hallway | 4 | `inform(sofa)` 100 % | `inform(stair)` 100 % | **yes** | 0 % / 100 % "
        "| 100 % / 0 % |" in learned
    )
