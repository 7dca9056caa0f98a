"""Figures from synthetic metrics.csv files: every figure as PNG and PDF, one look per method."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from gvdn.cli import main
from gvdn.experiments.methods import METHODS
from gvdn.reporting.plots import STYLES, plot_all, plot_misled_dialogs, plot_success, save
from gvdn.reporting.runs import load_runs

from .synthetic_runs import ANNOTATED, LINE_OF_SIGHT, contrary, paper_like, write_grid

SEED = 0
FRAMES = np.arange(0, 300_001, 10_000)
EXPECTED = {"fig2_success_rate", "fig4_successful_dialogs", "fig5_total_cost_house-I",
            "fig6_total_cost_house-II", "dialogs_per_episode", "dialog_turns", "misled_dialogs",
            "final_success"}  # fmt: skip
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_grid(tmp_path_factory.mktemp("grid"), paper_like, seeds=(0, 1), frames=FRAMES)


def test_plot_all_writes_every_figure_as_png_and_pdf(grid: Path, tmp_path: Path) -> None:
    pngs = plot_all(grid, tmp_path)
    assert {p.stem for p in pngs} == EXPECTED
    for png in pngs:
        assert png.parent == tmp_path / "figures"
        assert png.read_bytes()[:8] == PNG_MAGIC
        assert png.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
    table = (tmp_path / "figures" / "final_success.md").read_text()
    assert all(f"| {m.label} |" in table for m in METHODS.values())


def test_every_method_has_its_own_look_and_the_papers_name(grid: Path) -> None:
    assert set(STYLES) == set(METHODS)
    looks = {(s["color"], s["linestyle"]) for s in STYLES.values()}
    assert len(looks) == len(METHODS)
    fig = plot_success(load_runs(grid))
    assert isinstance(fig, Figure)
    [legend] = fig.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == [m.label for m in METHODS.values()] + ["uniformly random policy"]
    for ax in fig.axes:
        assert ax.get_xlabel() == "training frames" and ax.get_ylabel() == "success rate"
        colors = {line.get_color() for line in ax.get_lines()}
        assert {s["color"] for s in STYLES.values()} <= colors
    assert [ax.get_title() for ax in fig.axes] == ["house-I", "house-II"]
    assert "2 seeds" in legend.get_title().get_text()


def test_random_policy_line_is_drawn_for_the_papers_houses_only(tmp_path: Path) -> None:
    root = write_grid(tmp_path, paper_like, methods=("gvdn-a",), houses=("house-I", "procedural-3"),
                      seeds=(0,), frames=FRAMES)  # fmt: skip
    fig = plot_success(load_runs(root))
    refs = [
        [line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() != "-"]
        for ax in fig.axes
    ]
    assert refs == [[pytest.approx(0.067)], []]
    paths = save(fig, tmp_path / "out", "fig")
    assert [p.name for p in paths] == ["fig.png", "fig.pdf"]


def test_the_final_success_legend_sits_below_the_panels(tmp_path: Path) -> None:
    """Inside a panel it covered the labels of bars near 100 %."""
    from gvdn.reporting.plots import plot_final_success

    root = write_grid(tmp_path, paper_like, methods=("nav-dqn", "gvdn-a"), houses=("house-I", "house-II"),
                      seeds=(0, 1), frames=FRAMES)  # fmt: skip
    fig = plot_final_success(load_runs(root))
    assert all(ax.get_legend() is None for ax in fig.axes)
    [legend] = fig.legends
    assert "6.7 % in house-I" in legend.get_texts()[0].get_text()


def test_gvdn_plot_redraws_from_metrics_alone(
    grid: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "redrawn"
    assert main(["plot", str(grid), "--out", str(out)]) == 0
    assert f"{len(EXPECTED)} figures" in capsys.readouterr().out
    assert (out / "RESULTS.md").read_text().count("![") == len(EXPECTED)
    assert len(list((out / "figures").glob("*.pdf"))) == len(EXPECTED)


def test_gvdn_plot_of_an_empty_or_missing_dir_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(tmp_path)]) == 2
    assert main(["plot", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "Traceback" not in err and "no run directories" in err


def test_two_conditions_get_a_figure_folder_each(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    write_grid(
        tree / "runs" / "line-of-sight_scene",
        paper_like,
        seeds=(0, 1),
        frames=FRAMES,
        condition=LINE_OF_SIGHT,
    )
    write_grid(
        tree / "runs" / "annotated_semantic",
        contrary,
        seeds=(0,),
        frames=FRAMES,
        condition=ANNOTATED,
    )
    pngs = plot_all(tree)
    by_condition = {
        name: {p.stem for p in pngs if p.parent.name == name}
        for name in ("line-of-sight_scene", "annotated_semantic")
    }
    assert by_condition == {"line-of-sight_scene": EXPECTED, "annotated_semantic": EXPECTED}
    assert len(pngs) == 2 * len(EXPECTED)
    for condition in by_condition:
        table = (tree / "figures" / condition / "final_success.md").read_text()
        assert "| GVDN-A |" in table


def test_misled_share_is_misled_over_dialogs_per_window(grid: Path) -> None:
    records = [
        r for r in load_runs(grid) if r.method == "gvdn-a" and r.house == "house-I" and r.seed == 0
    ]
    fig = plot_misled_dialogs(records, ["house-I"])
    [line] = [x for x in fig.axes[0].get_lines() if x.get_label() == "GVDN-A"]
    [run] = records
    misled, dialogs = run.column("misled_dialogs_in_window"), run.column("dialogs_in_window")
    keep = run.frames > 0
    expected = misled[keep] / dialogs[keep]
    assert line.get_xdata() == pytest.approx(run.frames[keep])
    assert line.get_ydata() == pytest.approx(expected)  # no smoothing over 30 evaluations


def test_a_house_set_is_named_by_its_size_in_titles_and_file_names(tmp_path: Path) -> None:
    """A multi-house run's house is ``A,B,C``: the panels and file names say "3 houses"."""
    root = write_grid(tmp_path, paper_like, methods=("nav-a2c",), houses=("house-I,house-II,procedural-3",),
                      seeds=(0,), frames=FRAMES)  # fmt: skip
    fig = plot_success(load_runs(root))
    assert [ax.get_title() for ax in fig.axes] == ["3 houses, one drawn per episode"]
    names = {p.stem for p in plot_all(root)}
    assert "total_cost_3-houses" in names
    assert not any("," in name for name in names)
