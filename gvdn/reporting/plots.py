"""The paper's Figures 2, 4, 5, 6 and our own dialog figures, from metrics.csv files alone.

Functions, not scripts: each ``plot_*`` returns a matplotlib `Figure` (built without pyplot,
so importing this module changes no global backend), `save` writes it as PNG and PDF, and
`plot_all` draws everything for a grid or a results tree, one set of figures per condition
(``figures/<condition>/`` when the runs are filed by condition). Every method has one colour, line
style and name (the paper's, `MethodSpec.label`) in every figure; the colours follow the paper's
(GVDN-A blue, GVDN-D red, Nav-RBD-DQN yellow, Nav-RBD-A2C grey solid, Nav-DQN grey dotted,
Nav-A2C green). Curves are the mean over seeds with a min–max band, after a trailing moving
average over `smoothing_window` evaluations (stated in each legend).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import EngFormatter, PercentFormatter

from gvdn.errors import ConfigError
from gvdn.experiments.storage import atomic_write_bytes, atomic_write_text, figure_bytes
from gvdn.reporting.claims import DECLINE_FRAMES, estimate
from gvdn.reporting.curves import seed_matrix, smooth, smoothing_window
from gvdn.reporting.dialogs import DIALOG_METHODS
from gvdn.reporting.markdown import success_table
from gvdn.reporting.runs import (
    RANDOM_SUCCESS,
    RunRecord,
    RunSet,
    group,
    houses_of,
    label,
    load_run_set,
    methods_of,
)

FIGURES_DIR = "figures"
STYLES: dict[str, dict[str, Any]] = {
    "nav-dqn": {"color": "#8c8c8c", "linestyle": ":", "linewidth": 2.2},
    "nav-a2c": {"color": "#2ca02c", "linestyle": "-", "linewidth": 1.6},
    "nav-rbd-dqn": {"color": "#e0a100", "linestyle": "-", "linewidth": 1.6},
    "nav-rbd-a2c": {"color": "#4d4d4d", "linestyle": "-", "linewidth": 1.6},
    "gvdn-d": {"color": "#d62728", "linestyle": "-", "linewidth": 1.8},
    "gvdn-a": {"color": "#1f77b4", "linestyle": "-", "linewidth": 1.8},
}
"""one look per method, the same in every figure"""
FRAMES_LABEL = "training frames"
TRAINING_COLUMNS = frozenset({"successful_dialogs_in_window", "dialogs_in_window", "mean_dialog_turns",
                              "episodes_in_window", "dialogs_per_episode", "train_success_rate",
                              "misled_dialogs_in_window", "misled_share"})  # fmt: skip
"""columns counted over the window before an evaluation: the row at frame 0 has no window"""
PANEL_SIZE_IN = (5.2, 3.8)
MISLED_SHARE = "misled_share"
"""a derived column: misled_dialogs_in_window / dialogs_in_window"""


def style(method: str) -> dict[str, Any]:
    """Colour, line style and width of a method (grey for an unknown one)."""
    return STYLES.get(method, {"color": "#999999", "linestyle": "--", "linewidth": 1.4})


def house_title(house: str) -> str:
    """A panel's title: the house, or for runs over a house set (``A,B,C``) how many houses."""
    return house if "," not in house else f"{house.count(',') + 1} houses, one drawn per episode"


def house_slug(house: str) -> str:
    """A house in a file name: the house, or ``<n>-houses`` for a house set."""
    return house if "," not in house else f"{house.count(',') + 1}-houses"


def _suptitle(fig: Figure, text: str, **kwargs: Any) -> None:
    """The figure's title, wrapped to its width (a one-panel figure is narrow)."""
    fig.suptitle(text, wrap=True, **kwargs)


def _figure(n_rows: int, n_cols: int) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(PANEL_SIZE_IN[0] * n_cols, PANEL_SIZE_IN[1] * n_rows + 0.9), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, squeeze=False))
    return fig, axes


def _frames_axis(ax: Axes) -> None:
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    ax.set_xlabel(FRAMES_LABEL)
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.set_xlim(left=0)


def draw_curves(ax: Axes, records: Sequence[RunRecord], methods: Sequence[str], house: str, column: str) -> int:
    """Mean-over-seeds curves with min–max bands; return the smoothing window used."""
    runs = group(records)
    window = 1
    for method in methods:
        recs = runs.get((method, house), [])
        if not recs:
            continue
        frames, values = seed_matrix(recs, column)
        if column in TRAINING_COLUMNS and len(frames) > 1 and frames[0] == 0:
            frames, values = frames[1:], values[:, 1:]
        window = smoothing_window(len(frames))
        smoothed = np.array([smooth(v, window) for v in values])
        look = style(method)
        with warnings.catch_warnings():  # a frame where no seed has a value stays a gap
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, low, high = (np.nanmean(smoothed, axis=0), np.nanmin(smoothed, axis=0),
                               np.nanmax(smoothed, axis=0))  # fmt: skip
        ax.plot(frames, mean, label=label(method), **look)
        if len(recs) > 1:
            ax.fill_between(frames, low, high, color=look["color"], alpha=0.15, linewidth=0)
    return window


def _seeds_text(records: Sequence[RunRecord], methods: Sequence[str]) -> str:
    counts = sorted({len(v) for (m, _), v in group(records).items() if m in methods})
    seeds = "/".join(map(str, counts)) or "0"
    band = "; band: min–max over seeds" if counts and max(counts) > 1 else ""
    return f"mean over {seeds} seed{'s' if seeds != '1' else ''}{band}"


def _legend(fig: Figure, axes: np.ndarray, records: Sequence[RunRecord], methods: Sequence[str], window: int,
            every: float, extra: Sequence[Line2D] = ()) -> None:  # fmt: skip
    handles = [Line2D([], [], label=label(m), **style(m)) for m in methods]
    note = _seeds_text(records, methods)
    if window > 1:
        note += ";\n" if fig.get_figwidth() < 2 * PANEL_SIZE_IN[0] else "; "
        note += f"moving average over {window} evaluations ({window * every:,.0f} frames)"
    entries = [*handles, *extra]
    fits = max(2, int(fig.get_figwidth() / 2.3))  # legend entries per row that fit the width
    fig.legend(handles=entries, loc="outside lower center", ncol=min(fits, len(entries)),
               title=note, frameon=False, fontsize="medium", title_fontsize="small")  # fmt: skip


def _eval_every(records: Sequence[RunRecord]) -> float:
    steps = [float(np.median(np.diff(r.frames))) for r in records if len(r.frames) > 1]
    return float(np.median(steps)) if steps else 0.0


def _random_line(ax: Axes, house: str, annotate: bool = True) -> Line2D | None:
    ref = RANDOM_SUCCESS.get(house)
    if ref is None:
        return None
    ax.axhline(ref, color="black", linestyle=(0, (1, 2)), linewidth=1.0)
    if annotate:
        ax.annotate(f"random {ref * 100:.1f} %", (1.0, ref), xycoords=("axes fraction", "data"),
                    xytext=(-4, 3), textcoords="offset points", ha="right", va="bottom", fontsize="small",
                    bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1})  # fmt: skip
    return Line2D([], [], color="black", linestyle=(0, (1, 2)), linewidth=1.0,
                  label=f"uniformly random policy{'' if annotate else f' ({ref * 100:.1f} %)'}")


def plot_success(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """Fig. 2: success-rate learning curves, one panel per house, random policy dotted."""
    houses = list(houses or houses_of(records))
    methods = methods_of(records)
    fig, axes = _figure(1, len(houses))
    window, extra = 1, []
    for ax, house in zip(axes[0], houses, strict=True):
        window = draw_curves(ax, records, methods, house, "success_rate")
        line = _random_line(ax, house)
        extra = [line] if line is not None else extra
        ax.set_title(house_title(house))
        ax.set_ylabel("success rate")
        ax.set_ylim(0, 1)
        ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
        _frames_axis(ax)
    _suptitle(fig, "Fig. 2 — Success rate during training (greedy evaluation on fixed episodes, noise on)")
    _legend(fig, axes, records, methods, window, _eval_every(records), extra)
    return fig


def _curves_by_house(
    records: Sequence[RunRecord], methods: Sequence[str], houses: Sequence[str], column: str,
    ylabel: str, **ylim: float,
) -> tuple[Figure, Any, int]:
    """One panel per house of ``column``'s learning curves; returns the figure, its axes and
    the smoothing window (for the legend)."""
    fig, axes = _figure(1, len(houses))
    window = 1
    for ax, house in zip(axes[0], houses, strict=True):
        window = draw_curves(ax, records, methods, house, column)
        ax.set_title(house_title(house))
        ax.set_ylabel(ylabel)
        ax.set_ylim(**ylim)
        _frames_axis(ax)
    return fig, axes, window


def plot_spl(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """SPL learning curves (success weighted by path length, docs/navigation.md §9), one panel
    per house, for the runs that record it."""
    houses = list(houses or houses_of(records))
    records = [r for r in records if r.has("spl")]
    methods = methods_of(records)
    fig, axes, window = _curves_by_house(records, methods, houses, "spl", "SPL", bottom=0, top=1)
    _suptitle(fig, "SPL during training (greedy evaluation on fixed episodes, noise on)")
    _legend(fig, axes, records, methods, window, _eval_every(records), [])
    return fig


def plot_successful_dialogs(records: Sequence[RunRecord], houses: Sequence[str] | None = None,
                            methods: Sequence[str] = ("nav-rbd-a2c", "gvdn-a")) -> Figure:  # fmt: skip
    """Fig. 4: successful dialogs during training, per evaluation window, one panel per house."""
    houses = list(houses or houses_of(records))
    present = [m for m in methods if m in methods_of(records)]
    fig, axes = _figure(1, len(houses))
    every = _eval_every(records)
    window = 1
    mark = None
    for ax, house in zip(axes[0], houses, strict=True):
        window = draw_curves(ax, records, present, house, "successful_dialogs_in_window")
        ax.set_title(house_title(house))
        ax.set_ylabel(f"successful dialogs per {every:,.0f} frames")
        _frames_axis(ax)
        ax.set_ylim(bottom=0)
        if ax.get_xlim()[1] > DECLINE_FRAMES:
            ax.axvline(DECLINE_FRAMES, color="black", linestyle="--", linewidth=0.8)
            mark = Line2D([], [], color="black", linestyle="--", linewidth=0.8,
                          label="750k frames (paper: decline after)")  # fmt: skip
    for ax in axes[0]:
        ax.sharey(axes[0][0]) if ax is not axes[0][0] else None
    _suptitle(fig, "Fig. 4 — Successful dialogs during training")
    _legend(fig, axes, records, present, window, every, [mark] if mark else [])
    return fig


def plot_cost(records: Sequence[RunRecord], house: str, figure_number: int | None = None) -> Figure:
    """Figs. 5–6: total cost per evaluation episode (2 per navigation step, 1 per dialog turn)."""
    methods = methods_of(records)
    fig, axes = _figure(1, 1)
    ax = axes[0][0]
    window = draw_curves(ax, records, methods, house, "mean_cost")
    ax.set_ylabel("total cost per episode (cost units)")
    ax.set_ylim(bottom=0)
    _frames_axis(ax)
    ax.set_title("2 units per navigation step + 1 unit per dialog turn", fontsize="medium")
    prefix = f"Fig. {figure_number} — " if figure_number else ""
    _suptitle(fig, f"{prefix}Total cost per episode, {house_title(house)}")
    fig.set_size_inches(7.5, 5.2)
    _legend(fig, axes, records, methods, window, _eval_every(records))
    return fig


def plot_dialogs_per_episode(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """Ours: dialogs per episode in training and in greedy evaluation (the docs/design.md §3 pitfall)."""
    houses = list(houses or houses_of(records))
    methods = [m for m in DIALOG_METHODS if m in methods_of(records)]
    fig, axes = _figure(2, len(houses))
    window = 1
    rows = (("dialogs_per_episode", "dialogs per episode\n(training, per window)"),
            ("eval_dialogs_per_episode", "dialogs per episode\n(greedy evaluation)"))  # fmt: skip
    for r, (column, ylabel) in enumerate(rows):
        for ax, house in zip(axes[r], houses, strict=True):
            window = draw_curves(ax, records, methods, house, column)
            ax.set_title(f"{house_title(house)}: {'training' if r == 0 else 'greedy evaluation'}")
            ax.set_ylabel(ylabel)
            ax.set_ylim(bottom=0)
            _frames_axis(ax)
    _suptitle(fig, "Dialogs per episode over training (a policy can loop on the dialog action)")
    _legend(fig, axes, records, methods, window, _eval_every(records))
    return fig


def plot_dialog_turns(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """Ours: mean turns per dialog during training, per house."""
    houses = list(houses or houses_of(records))
    methods = [m for m in DIALOG_METHODS if m in methods_of(records)]
    fig, axes, window = _curves_by_house(
        records, methods, houses, "mean_dialog_turns", "turns per dialog (training)", bottom=0
    )
    _suptitle(fig, "Mean dialog turns during training (at most 20 per dialog)")
    _legend(fig, axes, records, methods, window, _eval_every(records))
    return fig


def plot_final_success(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """Ours: the final-success table as bars (mean over seeds, 95 % t-interval, seeds as dots)."""
    houses = list(houses or houses_of(records))
    methods = methods_of(records)
    runs = group(records)
    fig, axes = _figure(1, len(houses))
    refs: list[str] = []
    line = None
    for ax, house in zip(axes[0], houses, strict=True):
        for i, method in enumerate(methods):
            est = estimate(runs.get((method, house), []))
            if not est.values:
                continue
            color = style(method)["color"]
            ax.bar(i, est.mean, width=0.7, color=color, alpha=0.85)
            ci = est.interval
            if ci is not None:
                low, high = max(0.0, ci[0]), min(1.0, ci[1])
                ax.errorbar(i, est.mean, yerr=[[est.mean - low], [high - est.mean]], color="black",
                            capsize=4, linewidth=1)  # fmt: skip
            ax.scatter(np.full(est.n, i) + np.linspace(-0.15, 0.15, est.n), est.values, s=12,
                       color="white", edgecolors="black", linewidths=0.6, zorder=3)  # fmt: skip
            top = max(ci[1] if ci is not None else 0.0, max(est.values))  # above the bar and its dots
            ax.annotate(f"{est.mean * 100:.0f} %", (i, min(top, 1.0)), xytext=(0, 4), textcoords="offset points",
                        ha="center", va="bottom", fontsize="small")  # fmt: skip
        if (ref := _random_line(ax, house, annotate=False)) is not None:
            line = ref
            refs.append(f"{RANDOM_SUCCESS[house] * 100:.1f} % in {house}")
        ax.set_xticks(range(len(methods)), [label(m) for m in methods], rotation=30, ha="right")
        ax.set_ylim(0, 1.08)
        ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
        ax.set_ylabel("final success rate")
        ax.set_title(house_title(house))
        ax.grid(True, axis="y", alpha=0.3, linewidth=0.6)
    if line is not None:  # below the panels: inside, it would cover the bars' labels near 100 %
        line.set_label(f"uniformly random policy ({', '.join(refs)})")
        fig.legend(handles=[line], loc="outside lower center", frameon=False, fontsize="small")
    _suptitle(fig, "Final success rate: mean of the last 5 evaluations, mean over seeds\n"
                 "(error bar: 95 % t-interval over seeds; dots: single seeds)", fontsize="large")  # fmt: skip
    return fig


def save(fig: Figure, out_dir: str | Path, name: str) -> list[Path]:
    """Write ``name.png`` (150 dpi) and ``name.pdf``; return both paths.

    The PDF carries no creation date, so redrawing committed figures from the same evidence
    gives the same bytes and leaves ``git status`` clean. Each is drawn in memory and written
    atomically: a full disk leaves the old figure whole, never a cut one.
    """
    out = Path(out_dir)
    paths = [out / f"{name}.png", out / f"{name}.pdf"]
    for path, options in zip(paths, ({"dpi": 150}, {"metadata": {"CreationDate": None}}), strict=True):
        atomic_write_bytes(path, figure_bytes(fig, path.suffix[1:], **options))
    return paths


def plot_misled_dialogs(records: Sequence[RunRecord], houses: Sequence[str] | None = None) -> Figure:
    """Ours: the share of training dialogs whose operator settled on a wrong room, per window."""
    houses = list(houses or houses_of(records))
    shares = [with_ratio(r, MISLED_SHARE, "misled_dialogs_in_window", "dialogs_in_window")
              for r in records if r.method in DIALOG_METHODS and r.has("misled_dialogs_in_window")]  # fmt: skip
    methods = [m for m in DIALOG_METHODS if m in methods_of(shares)]
    fig, axes = _figure(1, len(houses))
    window = 1
    for ax, house in zip(axes[0], houses, strict=True):
        window = draw_curves(ax, shares, methods, house, MISLED_SHARE)
        ax.set_title(house_title(house))
        ax.set_ylabel("training dialogs that misled")
        ax.set_ylim(0, 1)
        ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
        _frames_axis(ax)
    _suptitle(fig, "Training dialogs that name a wrong room")
    _legend(fig, axes, shares, methods, window, _eval_every(records))
    return fig


def with_ratio(record: RunRecord, name: str, numerator: str, denominator: str) -> RunRecord:
    """A copy of the run with a column ``numerator / denominator`` per row (NaN where 0)."""
    top, bottom = record.column(numerator), record.column(denominator)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(bottom > 0, top / np.where(bottom > 0, bottom, 1.0), np.nan)
    return replace(record, data={**record.data, name: ratio})


def condition_figures(records: Sequence[RunRecord]) -> list[tuple[str, Figure]]:
    """(file stem, figure) of every figure of one condition's runs."""
    houses = houses_of(records)
    figures: list[tuple[str, Figure]] = [("fig2_success_rate", plot_success(records, houses))]
    if any(r.has("spl") and np.isfinite(r.column("spl")).any() for r in records):
        figures.append(("spl", plot_spl(records, houses)))
    if any(r.method in ("nav-rbd-a2c", "gvdn-a") for r in records):
        figures.append(("fig4_successful_dialogs", plot_successful_dialogs(records, houses)))
    for house in houses:
        number = {"house-I": 5, "house-II": 6}.get(house)
        name = f"fig{number}_total_cost_{house}" if number else f"total_cost_{house_slug(house)}"
        figures.append((name, plot_cost(records, house, number)))
    if any(r.method in DIALOG_METHODS for r in records):
        figures.append(("dialogs_per_episode", plot_dialogs_per_episode(records, houses)))
        figures.append(("dialog_turns", plot_dialog_turns(records, houses)))
        if any(r.method in DIALOG_METHODS and r.has("misled_dialogs_in_window") for r in records):
            figures.append(("misled_dialogs", plot_misled_dialogs(records, houses)))
    figures.append(("final_success", plot_final_success(records, houses)))
    return figures


def plot_all(path: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Draw every figure of the runs under ``path`` (a grid or a results tree); PNG paths.

    The figures go to ``out_dir/figures/`` (default: ``path``), or to
    ``out_dir/figures/<condition>/`` when the runs are filed by condition or span several
    conditions.
    """
    run_set = load_run_set(path)
    return plot_run_set(run_set, Path(out_dir if out_dir is not None else path))


def plot_run_set(run_set: RunSet, out: Path) -> list[Path]:
    """`plot_all` for runs already loaded."""
    if not run_set.runs:
        raise ConfigError(f"{out}: no run directories with a metrics.csv")
    pngs = []
    for condition in run_set.conditions:
        records = run_set.of(condition)
        target = out / FIGURES_DIR
        if run_set.figures_by_condition:
            target = target / condition.name
        for name, fig in condition_figures(records):
            if run_set.figures_by_condition:
                _suptitle(fig, f"{fig.get_suptitle()}\n{condition.title}")
            pngs.append(save(fig, target, name)[0])
        atomic_write_text(target / "final_success.md", success_table(records) + "\n")
    return pngs
