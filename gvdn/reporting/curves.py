"""Per-run summaries of a metric curve, and curves lined up across seeds.

* **final** value of a run = mean of its last `FINAL_EVALS` (5) evaluations;
* **AUC** = area under the curve over the frames it spans, divided by that span (for the
  success rate: the mean success over training, 1.0 = successful from the first frame);
* **window means** average the rows whose frames fall in a part of training (early = the first
  10 %, late = the last 10 %, around a point), skipping the row at frame 0, which counts no
  training for the columns summed over a window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gvdn.reporting.runs import RunRecord

FINAL_EVALS = 5
"""evaluations averaged into a run's final value"""
EARLY_FRACTION = 0.1
"""the first 10 % of training is the "early" level"""
LATE_FRACTION = 0.1
"""the last 10 % of training is the "late" level"""


def final_value(record: RunRecord, column: str = "success_rate", last: int = FINAL_EVALS) -> float:
    """Mean of a column over the run's last ``last`` evaluations."""
    return float(record.column(column)[-last:].mean())


def area_mean(record: RunRecord, column: str = "success_rate") -> float:
    """Area under a column's curve over the frames it spans, divided by that span."""
    x, y = record.frames, record.column(column)
    if len(x) < 2 or x[-1] <= x[0]:
        return float(y.mean())
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))


def budget(records: Sequence[RunRecord]) -> float:
    """The last evaluated frame of the longest run."""
    return max(float(r.frames[-1]) for r in records)


def window_rows(record: RunRecord, low: float, high: float) -> NDArray[np.bool_]:
    """Rows after training started whose frames lie in [low, high]."""
    x = record.frames
    return (x > 0) & (x >= low) & (x <= high)


def window_mean(record: RunRecord, column: str, low: float, high: float) -> float:
    """Mean of a column over `window_rows` (NaN when none, or the column is missing)."""
    if not record.has(column):
        return math.nan
    rows = window_rows(record, low, high)
    values = record.column(column)[rows]
    values = values[~np.isnan(values)]
    return float(values.mean()) if values.size else math.nan


def window_ratio(
    record: RunRecord, numerator: str, denominator: str, low: float, high: float
) -> float:
    """sum(numerator) / sum(denominator) over `window_rows` (NaN without data or a zero sum)."""
    if not (record.has(numerator) and record.has(denominator)):
        return math.nan
    rows = window_rows(record, low, high)
    top, bottom = record.column(numerator)[rows], record.column(denominator)[rows]
    keep = ~(np.isnan(top) | np.isnan(bottom))
    total = float(bottom[keep].sum())
    return float(top[keep].sum()) / total if total > 0 else math.nan


def early_span(records: Sequence[RunRecord]) -> tuple[float, float]:
    """Frames of the first `EARLY_FRACTION` of training."""
    return (0.0, budget(records) * EARLY_FRACTION)


def late_span(records: Sequence[RunRecord]) -> tuple[float, float]:
    """Frames of the last `LATE_FRACTION` of training."""
    end = budget(records)
    return (end * (1.0 - LATE_FRACTION), end)


def smooth(values: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """Trailing moving average over ``window`` points (shorter at the start; NaNs skipped)."""
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values
    present = ~np.isnan(values)
    c = np.cumsum(np.insert(np.where(present, values, 0.0), 0, 0.0))
    n = np.cumsum(np.insert(present.astype(float), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(0, idx - window)
    count = n[idx] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (c[idx] - c[lo]) / count, np.nan)


def smoothing_window(n_points: int) -> int:
    """Evaluations per moving-average window: about 35 independent points per curve."""
    return max(1, n_points // 35)


def seed_matrix(
    records: Sequence[RunRecord], column: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(frames, values[seed, frame]) on the frames every seed has evaluated."""
    common = records[0].frames
    for r in records[1:]:
        common = np.intersect1d(common, r.frames)
    rows = [r.column(column)[np.searchsorted(r.frames, common)] for r in records]
    return common, np.array(rows)


def seed_mean_curve(
    records: Sequence[RunRecord], column: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(frames, smoothed mean over seeds) of a column."""
    frames, values = seed_matrix(records, column)
    return frames, smooth(values.mean(axis=0), smoothing_window(len(frames)))


def frames_to_reach(records: Sequence[RunRecord], threshold: float) -> float | None:
    """First frame at which the seed-mean (smoothed) success curve reaches ``threshold``."""
    frames, curve = seed_mean_curve(records, "success_rate")
    hits = np.flatnonzero(curve >= threshold)
    return float(frames[hits[0]]) if hits.size else None
