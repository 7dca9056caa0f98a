"""Across-seed statistics against an independent computation with scipy.stats.

Each interval is recomputed by a different scipy route (``t.interval``, ``ttest_ind`` with
``equal_var=False``, ``ttest_1samp``) on synthetic data, and each verdict against the rule
stated through p-values: reproduced when the two-sided test rejects at 5 % with the claimed
sign, not reproduced when it rejects with the opposite sign, inconclusive otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from gvdn.reporting.stats import (
    INCONCLUSIVE,
    NOT_REPRODUCED,
    REPRODUCED,
    Estimate,
    combine,
    compare,
    paired,
    prediction_interval,
    t_quantile,
    welch_interval,
)

SEED = 0


def _scipy_verdict(p: float, diff: float, greater: bool) -> str:
    if p >= 0.05:
        return INCONCLUSIVE
    return REPRODUCED if (diff > 0) == greater else NOT_REPRODUCED


def test_t_quantiles_are_scipys_beyond_the_old_table() -> None:
    assert t_quantile(2) == pytest.approx(4.302652729911275)
    assert t_quantile(45) == pytest.approx(2.014103388880846)  # the old table said 1.96
    assert t_quantile(7.3) == pytest.approx(stats.t.ppf(0.975, 7.3))  # Welch df: not rounded
    assert t_quantile(0) == math.inf


def test_mean_interval_is_scipys_t_interval() -> None:
    rng = np.random.default_rng(SEED)
    for n in (2, 3, 10, 40):
        values = rng.normal(0.5, 0.1, n)
        expected = stats.t.interval(0.95, n - 1, loc=values.mean(), scale=stats.sem(values))
        assert Estimate(tuple(values)).interval == pytest.approx(expected)
    assert Estimate((0.3,)).interval is None
    assert Estimate((0.4, 0.5, 0.6)).format(percent=True) == "50 % [25, 75]"


def test_every_interval_is_clipped_to_what_its_measure_can_take() -> None:
    """SR within 0–100 %, SPL within 0–1 (a quick report's SPL interval once reached 1.07)."""
    spl = Estimate((0.80, 0.99, 1.0))
    assert spl.interval is not None and spl.interval[1] > 1.0
    assert spl.format(2, upper=1.0).endswith(", 1.00]")
    assert Estimate((0.80, 0.99, 1.0)).format(percent=True).endswith(", 100]")
    assert Estimate((0.0, 0.01, 0.2)).format(2).startswith("0.07 [0.00,")


def test_welch_interval_and_verdict_match_ttest_ind_on_random_data() -> None:
    rng = np.random.default_rng(SEED)
    seen = set()
    for _ in range(300):
        na, nb = rng.integers(2, 12, size=2)
        gap, noise = rng.normal(0, 0.1), rng.uniform(0.01, 0.3)
        a, b = rng.normal(0.5 + gap, noise, na), rng.normal(0.5, noise * rng.uniform(0.3, 3), nb)
        test = stats.ttest_ind(a, b, equal_var=False)
        ci = test.confidence_interval(0.95)
        assert welch_interval(Estimate(tuple(a)), Estimate(tuple(b))) == pytest.approx(
            (ci.low, ci.high)
        )
        for greater in (True, False):
            got = compare("x", Estimate(tuple(a)), Estimate(tuple(b)), greater=greater).verdict
            assert got == _scipy_verdict(test.pvalue, a.mean() - b.mean(), greater)
            seen.add(got)
    assert seen == {REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE}


def test_prediction_interval_is_the_pooled_t_test_of_one_new_seed() -> None:
    """One new value lies inside exactly when scipy's pooled two-sample t-test of it against the
    n seeds does not reject at 5 % (the single value adds no variance, so df = n − 1); and new
    draws from the same distribution fall inside 95 % of the time."""
    rng = np.random.default_rng(SEED)
    inside = []
    for _ in range(2000):
        n = int(rng.integers(2, 11))
        seeds, new = rng.normal(0.5, 0.1, n), float(rng.normal(0.5, 0.1))
        low, high = prediction_interval(Estimate(tuple(seeds)))  # type: ignore[misc]
        p = stats.ttest_ind(seeds, [new], equal_var=True).pvalue
        if abs(p - 0.05) > 1e-9:
            assert (low <= new <= high) == (p >= 0.05)
        inside.append(low <= new <= high)
    assert 0.94 < np.mean(inside) < 0.96
    assert prediction_interval(Estimate((0.3,))) is None


def test_paired_change_matches_ttest_1samp() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(100):
        before = rng.normal(20, 3, 5)
        after = before + rng.normal(rng.normal(0, 2), 2, 5)
        test = stats.ttest_1samp(after - before, 0.0)
        ci = test.confidence_interval(0.95)
        result = paired("x", list(before), list(after), greater=False)
        assert result.interval == pytest.approx((ci.low, ci.high))
        assert result.verdict == _scipy_verdict(test.pvalue, float((after - before).mean()), False)


def test_a_difference_within_noise_against_the_claim_is_inconclusive_not_contrary() -> None:
    """The old rule called any mean on the wrong side "not reproduced"; it is noise here."""
    a, b = Estimate((0.48, 0.60, 0.38)), Estimate((0.52, 0.41, 0.62))
    assert a.mean < b.mean
    assert stats.ttest_ind(a.values, b.values, equal_var=False).pvalue > 0.5
    result = compare("x", a, b)
    assert result.verdict == INCONCLUSIVE
    assert "within noise" in result.evidence


def test_verdict_is_symmetric_in_the_claimed_direction() -> None:
    high, low = Estimate((0.8, 0.81, 0.79)), Estimate((0.5, 0.52, 0.48))
    assert compare("x", high, low).verdict == REPRODUCED
    assert compare("x", low, high).verdict == NOT_REPRODUCED
    assert compare("x", low, high, greater=False).verdict == REPRODUCED
    assert compare("x", high, low, greater=False).verdict == NOT_REPRODUCED
    assert compare("x", Estimate((0.6,)), Estimate((0.5,))).verdict == INCONCLUSIVE  # one seed
    assert compare("x", Estimate((0.3,)), Estimate((0.5,))).verdict == INCONCLUSIVE  # one seed
    assert compare("x", Estimate(()), low).verdict == INCONCLUSIVE
    assert compare("x", Estimate((0.5, 0.5)), Estimate((0.5, 0.5))).verdict == INCONCLUSIVE


def test_key_numbers_show_means_difference_and_interval() -> None:
    result = compare("x", Estimate((0.8, 0.81, 0.79)), Estimate((0.5, 0.52, 0.48)))
    low, high = result.interval
    assert result.numbers == f"0.800 vs 0.500 (+0.300 [{low:+.3f}, {high:+.3f}])"
    assert "3 vs 3 seeds" in result.evidence
    assert paired("y", [3.0, 4.0], [1.0, 1.5], greater=False, digits=1).numbers.startswith(
        "change -2.2 ["
    )


def test_combining_comparisons() -> None:
    assert combine([REPRODUCED, REPRODUCED]) == REPRODUCED
    assert combine([REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE]) == NOT_REPRODUCED
    assert combine([REPRODUCED, INCONCLUSIVE]) == INCONCLUSIVE
    assert combine([]) == INCONCLUSIVE
