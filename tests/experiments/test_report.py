"""The paper's claims and RESULTS.md on synthetic grids built to reproduce each claim, to
contradict it, or to leave it within noise; the report's numbers are recomputed here from the
metrics files and its verdicts with scipy, independently of the report's code."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from gvdn.errors import ConfigError
from gvdn.reporting.claims import check_claims
from gvdn.reporting.curves import area_mean, smooth
from gvdn.reporting.markdown import render_report, write_report
from gvdn.reporting.runs import load_run_set, load_runs
from gvdn.reporting.stats import INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED

from .synthetic_runs import (
    ANNOTATED,
    LINE_OF_SIGHT,
    _columns,
    contrary,
    noisy_tie,
    paper_like,
    write_grid,
    write_reproduce,
)

SEED = 0
LOS_TITLE = "line-of-sight perception, scene features"
ANNOTATED_TITLE = "annotated perception, semantic features"


def _verdicts(root: Path) -> dict[str, str]:
    return {c.key: c.verdict for c in check_claims(load_runs(root))}


def test_auc_is_mean_success_over_training(tmp_path: Path) -> None:
    f = np.array([0, 1000, 2000])
    write_grid(
        tmp_path,
        lambda m, h, s, x: _columns(x, x / 2000, np.zeros(3), 1.0, np.zeros(3)),
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=f,
    )
    [run] = load_runs(tmp_path)
    assert area_mean(run) == pytest.approx(0.5)
    assert smooth(np.array([1.0, 3.0, 5.0]), 2) == pytest.approx([1.0, 2.0, 4.0])
    assert smooth(np.array([1.0, np.nan, 5.0]), 2) == pytest.approx([1.0, 1.0, 5.0])


# -- claims ---------------------------------------------------------------------------------


def test_paper_like_grid_reproduces_every_claim(tmp_path: Path) -> None:
    assert _verdicts(write_grid(tmp_path, paper_like)) == dict.fromkeys("abcde", REPRODUCED)


def test_contrary_grid_contradicts_every_claim(tmp_path: Path) -> None:
    assert _verdicts(write_grid(tmp_path, contrary)) == dict.fromkeys("abcde", NOT_REPRODUCED)


def test_gap_within_seed_noise_is_inconclusive(tmp_path: Path) -> None:
    root = write_grid(tmp_path, noisy_tie, houses=("house-I",))
    [a] = [c for c in check_claims(load_runs(root)) if c.key == "a"]
    assert a.verdict == INCONCLUSIVE
    assert all(x.verdict == INCONCLUSIVE and "within noise" in x.evidence for x in a.checks)


def test_one_contrary_comparison_makes_the_claim_not_reproduced(tmp_path: Path) -> None:
    def one_baseline_wins(
        method: str, house: str, seed: int, f: np.ndarray
    ) -> dict[str, np.ndarray]:
        cols = paper_like(method, house, seed, f)
        if method == "nav-rbd-a2c" and house == "house-II":
            cols = paper_like("gvdn-a", "house-II", seed, f)
            cols["success_rate"] = np.clip(cols["success_rate"] + 0.05, 0, 1)
        return cols

    claims = {c.key: c for c in check_claims(load_runs(write_grid(tmp_path, one_baseline_wins)))}
    a = claims["a"]
    assert a.verdict == NOT_REPRODUCED
    assert [x.label for x in a.checks if x.verdict == NOT_REPRODUCED] == [
        "house-II: GVDN-A > Nav-RBD-A2C"
    ]


def test_short_runs_scale_the_decline_point_and_say_so(tmp_path: Path) -> None:
    frames = np.arange(0, 100_001, 5000)

    def early_peak(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
        cols = paper_like(method, house, seed, f)
        cols["successful_dialogs_in_window"] = np.where(f > 0, 40 * np.exp(-f / 30_000) + seed, 0)
        return cols

    root = write_grid(tmp_path, early_peak, frames=frames)
    [d] = [c for c in check_claims(load_runs(root)) if c.key == "d"]
    assert d.verdict == REPRODUCED
    assert any("scaled to 42,857 frames" in note for note in d.notes)


@pytest.mark.parametrize("measure", ["auc", "final"])
def test_claim_verdicts_match_an_independent_welch_test(tmp_path: Path, measure: str) -> None:
    """Claim (a) recomputed from the metrics files with csv + scipy.stats.ttest_ind: its verdict
    on the AUC, and the final-success comparisons reported beside it."""
    root = write_grid(tmp_path / "tie", noisy_tie, houses=("house-I",))
    root2 = write_grid(tmp_path / "paper", paper_like, houses=("house-I",))

    def per_seed(grid: Path, method: str) -> list[float]:
        out = []
        for seed in (0, 1, 2):
            with (grid / f"{method}__house-I__{seed}" / "metrics.csv").open() as f:
                rows = list(csv.DictReader(f))
            frames = np.array([float(r["frames"]) for r in rows])
            success = np.array([float(r["success_rate"]) for r in rows])
            if measure == "final":
                out.append(float(np.mean(success[-5:])))
            else:  # the area under the curve over the frames it spans, divided by the span
                area = float(np.sum((success[1:] + success[:-1]) / 2 * np.diff(frames)))
                out.append(area / (frames[-1] - frames[0]))
        return out

    verdicts = set()
    for grid in (root, root2):
        [a] = [c for c in check_claims(load_runs(grid)) if c.key == "a"]
        checks = a.checks if measure == "auc" else a.beside
        for check, base in zip(
            checks, ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c"), strict=True
        ):
            ours, theirs = per_seed(grid, "gvdn-a"), per_seed(grid, base)
            test = stats.ttest_ind(ours, theirs, equal_var=False)
            if test.pvalue < 0.05:
                expected = REPRODUCED if np.mean(ours) > np.mean(theirs) else NOT_REPRODUCED
            else:
                expected = INCONCLUSIVE
            assert check.verdict == expected, check.label
            ci = test.confidence_interval(0.95)
            assert check.interval == pytest.approx((ci.low, ci.high))
            verdicts.add(expected)
    assert verdicts == {REPRODUCED, INCONCLUSIVE}


# -- the report -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_conditions(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tree by condition: the line-of-sight condition paper-like, the annotated one contrary."""
    tree = tmp_path_factory.mktemp("tree")
    write_grid(tree / "runs" / "line-of-sight_scene", paper_like, condition=LINE_OF_SIGHT,
               dialogs=True)  # fmt: skip
    write_grid(tree / "runs" / "annotated_semantic", contrary, condition=ANNOTATED, dialogs=True)
    write_reproduce(tree / "runs" / "line-of-sight_scene", "gvdn reproduce --out los")
    write_reproduce(
        tree / "runs" / "annotated_semantic", "gvdn reproduce --out ann", wall_seconds=600
    )
    return tree


def test_report_puts_both_conditions_side_by_side(two_conditions: Path) -> None:
    text = render_report(load_run_set(two_conditions))
    for needle in (
        "| line-of-sight perception, scene features | `line-of-sight_scene` | 36 | 6 × 2 × 3 |",
        "| annotated perception, semantic features | `annotated_semantic` | 36 |",
        "`gvdn reproduce --out los`",
        "90.0 min",
        "`gvdn reproduce --out ann`",
        "10.0 min",
        "6.7 %",
        "4.2 %",
        "95 % Student-t",
        "## Dialogs",
        "## Per-condition detail",
    ):
        assert needle in text, needle
    heading = "## The paper's claims, checked, condition by condition"
    table = text.split(heading)[1].split("## Dialogs")[0]
    header = f"| claim | {LOS_TITLE} | {ANNOTATED_TITLE} |"
    assert header in table
    short, full = table.split("Every comparison:")
    claim_rows = [line for line in full.splitlines() if line.startswith("| **(")]
    assert len(claim_rows) == 5
    # the summary above the full table repeats its verdict rows, and only those
    assert header in short
    assert [line for line in short.splitlines() if line.startswith("| ")][1:] == claim_rows
    for row in claim_rows:
        cells = row.split(" | ")
        assert cells[1].startswith("**reproduced**") and cells[2].startswith(
            "**not reproduced**"
        ), row
    row = next(
        line for line in table.splitlines() if line.startswith("| house-I: GVDN-A > Nav-DQN |")
    )
    assert re.search(
        r"\| reproduced: 0\.\d{3} vs 0\.\d{3} \(\+0\.\d{3} \[\+0\.\d{3}, \+0\.\d{3}\]\) \| "
        r"not reproduced: ",
        row,
    ), row
    headings = [
        line
        for line in text.splitlines()
        if line.endswith(" line-of-sight perception, scene features")
    ]
    assert headings == ["### line-of-sight perception, scene features"] * 2 + [
        "#### line-of-sight perception, scene features"
    ] * 4 + ["### line-of-sight perception, scene features"]
    # setup, success table; the four dialog analyses; the per-condition detail


def test_report_numbers_equal_the_metrics_files(two_conditions: Path) -> None:
    """Every final/AUC cell of the success table, recomputed here from metrics.csv."""
    text = render_report(load_run_set(two_conditions))
    block = text.split("## Final success rate")[1].split("## The paper's claims")[0]
    condition_tables = block.split("### ")[1:]
    assert [t.splitlines()[0] for t in condition_tables] == [
        "line-of-sight perception, scene features",
        "annotated perception, semantic features",
    ]
    for folder, table in zip(
        ("line-of-sight_scene", "annotated_semantic"), condition_tables, strict=True
    ):
        row = next(line for line in table.splitlines() if line.startswith("| GVDN-A |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        finals, aucs = [], []
        for seed in (0, 1, 2):
            with (
                two_conditions / "runs" / folder / f"gvdn-a__house-I__{seed}" / "metrics.csv"
            ).open() as f:
                rows = list(csv.DictReader(f))
            x = np.array([float(r["frames"]) for r in rows])
            y = np.array([float(r["success_rate"]) for r in rows])
            finals.append(y[-5:].mean())
            aucs.append(float(np.sum((y[1:] + y[:-1]) / 2 * np.diff(x)) / (x[-1] - x[0])))
        for cell, values in ((cells[1], finals), (cells[2], aucs)):
            low, high = stats.t.interval(0.95, 2, loc=np.mean(values), scale=stats.sem(values))
            expected = (
                f"{np.mean(values) * 100:.0f} % [{max(0, low) * 100:.0f}, {min(1, high) * 100:.0f}]"
            )
            assert cell == expected


def test_a_single_condition_grid_still_reports(tmp_path: Path) -> None:
    root = write_grid(tmp_path / "grid", paper_like)
    write_reproduce(root, "gvdn reproduce --out grid")
    path = write_report(root, figures=["figures/fig2_success_rate.png"])
    text = path.read_text()
    assert path == root / "RESULTS.md"
    assert "| condition not recorded (runs without config.toml) | `unrecorded` | 36 |" in text
    assert "![fig2_success_rate](figures/fig2_success_rate.png)" in text
    claims = text.split("## The paper's claims")[1].split("## Dialogs")[0]
    assert "**not reproduced**" not in claims.split("| claim |")[1]
    assert "**inconclusive**" not in claims.split("| claim |")[1]


def test_report_without_runs_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no runs"):
        render_report(load_run_set(tmp_path))
    with pytest.raises(ConfigError, match="no such directory"):
        load_runs(tmp_path / "missing")


def test_runs_that_record_spl_get_it_beside_success_and_a_figure(tmp_path: Path) -> None:
    from gvdn.cli import main

    from .synthetic_runs import paper_like, write_grid

    def with_spl(method: str, house: str, seed: int, f: np.ndarray) -> dict[str, np.ndarray]:
        cols = paper_like(method, house, seed, f)
        cols["spl"] = 0.8 * cols["success_rate"]  # a path a quarter longer than the shortest
        return cols

    grid = write_grid(tmp_path / "grid", with_spl, methods=("nav-dqn", "gvdn-a"),
                      houses=("house-I",), seeds=(0, 1))  # fmt: skip
    assert main(["plot", str(grid)]) == 0
    report = (grid / "RESULTS.md").read_text()
    assert "| method | house-I final | house-I SPL | house-I AUC | seeds |" in report
    row = next(line for line in report.splitlines() if line.startswith("| Nav-DQN |"))
    final, spl = row.split(" | ")[1:3]
    assert float(spl.split()[0]) == pytest.approx(0.8 * float(final.split()[0]) / 100, abs=0.011)
    assert (grid / "figures" / "spl.png").is_file()


def test_the_tcbot_reruns_caveats_stand_beside_the_claims_they_bear_on() -> None:
    """The published TC-Bot rerun: its refresh dialogs off the frame budget, its warm start from
    the script, its 10× learning rate and its borrowed baselines, read from the runs' configs."""
    from gvdn.reporting.runs import load_run_set

    run_set = load_run_set(Path(__file__).resolve().parents[2] / "docs" / "results")
    [condition] = [cond for cond in run_set.conditions if cond.variant == "tcbot-dialog"]
    claims = {c.key: c for c in check_claims(run_set.of(condition), run_set.borrowed(condition))}
    a, b = " ".join(claims["a"].caveats), " ".join(claims["b"].caveats)
    for text in (a, b):
        assert "100 greedy dialogs after every 500 training dialogs, 20 % more dialogs" in text
        assert "2,000 dialogs of the RBD script" in text and "lr 0.001 (paper 0.0001, ×10)" in text
    assert any("not rerun" in c for c in claims["e"].caveats)
    assert claims["c"].caveats == []
    assert claims["a"].verdict == REPRODUCED  # on the AUC: 8 of 8
    base_condition = condition.base
    base = {c.key: c for c in check_claims(run_set.of(base_condition),
                                           run_set.borrowed(base_condition))}  # fmt: skip
    assert base["a"].verdict == NOT_REPRODUCED and not base["a"].caveats


def test_a_short_run_says_so_in_its_header_and_beside_its_claims(tmp_path: Path) -> None:
    root = write_grid(tmp_path, paper_like, frames=np.arange(0, 100_001, 5000))
    write_reproduce(root, "gvdn reproduce --quick --out runs/reproduce-quick")
    text = render_report(load_run_set(root))
    assert text.startswith("# Results of a quick run\n")
    note = next(line for line in text.splitlines() if line.startswith("**This is a quick run"))
    assert "100,000 frames per run at most, not the paper's 1,750,000" in note
    assert text.count(note) == 2  # under the title and under the claims' rule
    full = write_grid(tmp_path / "full", paper_like)  # 1.75 M frames: no note
    assert render_report(load_run_set(full)).startswith("# Results\n")


def test_calls_that_trained_nothing_are_one_line_not_the_provenance(tmp_path: Path) -> None:
    from gvdn.reporting.markdown import invocation_lines

    def call(command: str, trained: int, skipped: int, wall: float) -> dict:
        return {"command": command, "started": "2026-01-01T00:00:00+00:00", "wall_seconds": wall,
                "backend": "local", "workers": 1, "runs": {"trained": trained, "skipped": skipped, "failed": 0}}

    trained, again = call("gvdn reproduce --out a", 3, 0, 3600), call("gvdn reproduce --out a", 0, 3, 0.0)
    lines = invocation_lines([trained, again, again])
    assert len(lines) == 2 and "wall time 60.0 min" in lines[0] and "runs trained 3" in lines[0]
    assert lines[1].startswith("- 2 calls that found every run complete and trained nothing: ")
    [only] = invocation_lines([again])
    assert only.startswith("- no recorded call trained these runs") and "wall time" not in only
