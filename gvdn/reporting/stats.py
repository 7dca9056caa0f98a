"""Across seeds: means with 95 % intervals, differences with Welch intervals, and verdicts.

Seeds are the units: each run contributes one number (its final success, its AUC, ...).

* A mean over n seeds gets the Student-t interval ``mean ± t(0.975, n − 1) · s / √n`` (none
  with one seed).
* A difference of two means gets the Welch interval: standard errors ``s² / n`` per side,
  Welch–Satterthwaite degrees of freedom (not rounded), ``t(0.975, df)``.
* One new seed against n published ones gets the prediction interval
  ``mean ± t(0.975, n − 1) · s · √(1 + 1/n)``.
* A paired change (the same seed measured twice) gets the one-sample t-interval of the
  per-seed changes.
* With no spread at all (every seed of both sides equal) the interval is the difference itself.

Quantiles come from `scipy.stats.t`. The verdict of a claimed direction is **symmetric**:
*reproduced* when the 95 % interval of the difference excludes 0 on the claimed side,
*not reproduced* when it excludes 0 on the opposite side, and *inconclusive* otherwise, with
one seed, or without data. Several comparisons make one claim: reproduced when all are,
not reproduced when any is, else inconclusive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
LEVEL = 0.95


def t_quantile(df: float, level: float = LEVEL) -> float:
    """The two-sided Student t quantile for ``df`` degrees of freedom (inf for df <= 0)."""
    if not df > 0:
        return math.inf
    return float(stats.t.ppf(0.5 + level / 2, df))


@dataclass(frozen=True)
class Estimate:
    """A mean over seeds with its 95 % t-interval (None with one seed)."""

    values: tuple[float, ...]

    @property
    def n(self) -> int:
        """Seeds."""
        return len(self.values)

    @property
    def mean(self) -> float:
        """Mean over seeds."""
        return float(np.mean(self.values)) if self.values else math.nan

    @property
    def sd(self) -> float:
        """Sample standard deviation (nan with one seed)."""
        return float(np.std(self.values, ddof=1)) if self.n > 1 else math.nan

    @property
    def sem(self) -> float:
        """Standard error of the mean, `scipy.stats.sem` (nan with one seed)."""
        return float(stats.sem(self.values)) if self.n > 1 else math.nan

    @property
    def interval(self) -> tuple[float, float] | None:
        """95 % t-interval of the mean."""
        if self.n < 2:
            return None
        half = t_quantile(self.n - 1) * self.sem
        return (self.mean - half, self.mean + half)

    def format(self, digits: int = 2, percent: bool = False, upper: float | None = None) -> str:
        """``0.52 [0.44, 0.60]`` (or, for rates, ``52 % [44, 60]``); no interval with one seed.

        The interval is clipped to what the quantity can be: [0, 1] for rates (``percent``)
        and for measures bounded by 1 (``upper=1.0``: SPL), >= 0 for quantities that are never
        negative (costs, counts).
        """
        if not self.values:
            return "—"
        scale, unit = (100.0, " %") if percent else (1.0, "")
        d = 0 if percent else digits
        text = f"{self.mean * scale:.{d}f}{unit}"
        ci = self.interval
        if ci is not None:
            low, high = ci
            if min(self.values) >= 0:
                low = max(0.0, low)
            if percent:
                high = min(1.0, high)
            if upper is not None:
                high = min(upper, high)
            text += f" [{low * scale:.{d}f}, {high * scale:.{d}f}]"
        return text


def finite(values: Sequence[float]) -> Estimate:
    """An `Estimate` of the values that are numbers (NaN = a seed without data)."""
    return Estimate(tuple(float(v) for v in values if not math.isnan(v)))


def welch_interval(a: Estimate, b: Estimate) -> tuple[float, float] | None:
    """95 % Welch interval of ``mean(a) − mean(b)`` (None unless both have 2+ seeds)."""
    if a.n < 2 or b.n < 2:
        return None
    va, vb = a.sem**2, b.sem**2
    diff = a.mean - b.mean
    se = math.sqrt(va + vb)
    if se == 0.0:
        return (diff, diff)
    df = (va + vb) ** 2 / (va**2 / (a.n - 1) + vb**2 / (b.n - 1))
    half = t_quantile(df) * se
    return (diff - half, diff + half)


def prediction_interval(a: Estimate) -> tuple[float, float] | None:
    """95 % interval for *one more* seed drawn like ``a``'s:
    ``mean ± t(0.975, n − 1) · s · √(1 + 1/n)`` (None with fewer than 2 seeds).

    Whether a single new run (a retrain of one seed, say) looks like one more seed of a
    published group: about 1 in 20 such runs falls outside by chance."""
    if a.n < 2:
        return None
    half = t_quantile(a.n - 1) * a.sd * math.sqrt(1.0 + 1.0 / a.n)
    return (a.mean - half, a.mean + half)


def verdict(interval: tuple[float, float] | None, greater: bool = True) -> str:
    """The symmetric verdict of a claimed sign (``greater``: the difference is > 0)."""
    if interval is None or any(math.isnan(x) for x in interval):
        return INCONCLUSIVE
    low, high = interval
    above, below = low > 0, high < 0
    if above or below:
        return REPRODUCED if above == greater else NOT_REPRODUCED
    return INCONCLUSIVE


@dataclass(frozen=True)
class Comparison:
    """One checked direction: the two sides (or the paired changes), the interval, the verdict."""

    label: str
    verdict: str
    diff: float
    interval: tuple[float, float] | None
    a: Estimate
    b: Estimate | None
    """None for a paired comparison (``a`` holds the per-seed changes)"""
    digits: int = 3
    missing: str = ""
    """why there is no number ("no runs for one side")"""

    @property
    def numbers(self) -> str:
        """The key numbers: ``0.800 vs 0.350 (+0.450 [+0.400, +0.500])``, ``change −3.1 [...]``."""
        if self.missing:
            return self.missing
        d = self.digits
        ci = self.interval
        diff = f"{self.diff:+.{d}f}" + (
            f" [{ci[0]:+.{d}f}, {ci[1]:+.{d}f}]" if ci is not None else ", one seed"
        )
        if self.b is None:
            return f"change {diff}"
        return f"{self.a.mean:.{d}f} vs {self.b.mean:.{d}f} ({diff})"

    @property
    def evidence(self) -> str:
        """A sentence for the per-condition detail."""
        if self.missing:
            return self.missing
        d = self.digits
        ci = self.interval
        if self.b is not None:
            text = f"{self.a.mean:.{d}f} vs {self.b.mean:.{d}f} (difference {self.diff:+.{d}f}"
            seeds = f"{self.a.n} vs {self.b.n} seeds"
        else:
            text = f"change {self.diff:+.{d}f} (paired"
            seeds = f"{self.a.n} seeds"
        if ci is None:
            return text + f", {seeds}: one seed gives no interval)"
        text += f", 95 % CI [{ci[0]:+.{d}f}, {ci[1]:+.{d}f}], {seeds})"
        return text + (" — within noise" if self.verdict == INCONCLUSIVE else "")


def compare(
    label: str, a: Estimate, b: Estimate, *, greater: bool = True, digits: int = 3
) -> Comparison:
    """Check ``mean(a) > mean(b)`` (or ``<``) by the Welch interval of the difference."""
    if not a.values or not b.values:
        return Comparison(label, INCONCLUSIVE, math.nan, None, a, b, digits, "no runs for one side")
    ci = welch_interval(a, b)
    return Comparison(label, verdict(ci, greater), a.mean - b.mean, ci, a, b, digits)


def paired(
    label: str,
    before: Sequence[float],
    after: Sequence[float],
    *,
    greater: bool = True,
    digits: int = 3,
) -> Comparison:
    """Check ``after > before`` (or ``<``) seed by seed: the t-interval of the changes."""
    changes = finite([b - a for a, b in zip(before, after, strict=True)])
    if not changes.values:
        return Comparison(
            label,
            INCONCLUSIVE,
            math.nan,
            None,
            changes,
            None,
            digits,
            "no seed has both measurements",
        )
    ci = changes.interval
    return Comparison(label, verdict(ci, greater), changes.mean, ci, changes, None, digits)


def combine(verdicts: Sequence[str]) -> str:
    """All reproduced → reproduced; any not reproduced → not reproduced; else inconclusive."""
    if not verdicts:
        return INCONCLUSIVE
    if any(v == NOT_REPRODUCED for v in verdicts):
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return INCONCLUSIVE
