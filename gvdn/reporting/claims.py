"""The paper's five claims (a)–(e), checked per house on one condition's runs with `stats`.

(a) GVDN-A's AUC above each of the four baselines' (its final success beside: every method
ends at 97–100 % in the line-of-sight conditions, a ceiling at which final success cannot separate
them, so the verdict rests on the area under the curve, which can); (b) GVDN-D's AUC above
Nav-RBD-DQN's and GVDN-A's above Nav-RBD-A2C's, with the frames each needs to reach half the
pair's best final success; (c) every method's AUC lower in house-II than in house-I;
(d) successful dialogs of Nav-RBD-A2C and GVDN-A lower over the last 10 % of training than
around 750k frames, paired by seed; (e) total cost averaged over training: GVDN-D below
Nav-DQN and Nav-RBD-DQN, GVDN-A and Nav-RBD-A2C below Nav-A2C.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from gvdn.agents.dialog_dqn import DialogDQNConfig
from gvdn.experiments.config import PAPER_FRAMES, read_config
from gvdn.reporting.curves import (
    area_mean,
    budget,
    final_value,
    frames_to_reach,
    late_span,
    seed_mean_curve,
    window_mean,
)
from gvdn.reporting.runs import RunRecord, group, houses_of, label, methods_of
from gvdn.reporting.stats import (
    INCONCLUSIVE,
    Comparison,
    Estimate,
    combine,
    compare,
    finite,
    paired,
)

DECLINE_FRAMES = 750_000
"""paper §3.3: "After 750,000 training frames, the successful dialogs decrease" """
DECLINE_WINDOW = 100_000
"""± frames around the decline point averaged as the "before" level (scaled for short runs)"""
BASELINES = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c")
DECLINE_METHODS = ("nav-rbd-a2c", "gvdn-a")
"""the four experiments of Fig. 4: these two methods in both houses"""
COST_PAIRS = (
    ("gvdn-d", "nav-dqn"),
    ("gvdn-d", "nav-rbd-dqn"),
    ("gvdn-a", "nav-a2c"),
    ("nav-rbd-a2c", "nav-a2c"),
)
"""paper §3.3: "GVDN-D ... lower cost than Nav-DQN and Nav-RBD-DQN. Similarly, GVDN-A and
Nav-RBD-A2C has lower cost than Nav-A2C" """

Runs = dict[tuple[str, str], list[RunRecord]]


@dataclass
class Claim:
    """One claim of the paper, its verdict on our numbers and the comparisons behind it."""

    key: str
    statement: str
    measure: str
    checks: list[Comparison] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    beside: list[Comparison] = field(default_factory=list)
    """the same comparisons on a second measure, reported but not deciding the verdict"""
    beside_measure: str = ""
    caveats: list[str] = field(default_factory=list)
    """what departs from the paper's setup and bears on this claim (`caveats_of`)"""

    @property
    def verdict(self) -> str:
        """The combined verdict of the checks."""
        return combine([c.verdict for c in self.checks])


def estimate(
    records: Sequence[RunRecord], stat: str = "final", column: str = "success_rate"
) -> Estimate:
    """A per-run statistic (``final`` or ``auc``) of a column, over the given runs."""
    fn = final_value if stat == "final" else area_mean
    return Estimate(tuple(fn(r, column) for r in records))


def check_claims(records: Sequence[RunRecord], borrowed: Sequence[RunRecord] = ()) -> list[Claim]:
    """The five claims (a)–(e) on the runs of one condition (``borrowed``: those of its runs a
    variant condition takes from its base condition), each with the caveats that bear on it."""
    runs = group(records)
    houses = houses_of(records)
    claims = [
        claim_gvdn_a_best(runs, houses),
        claim_learns_faster(runs, houses),
        claim_house_ii_harder(runs, methods_of(records)),
        claim_dialogs_decline(runs, houses),
        claim_lower_cost(runs, houses),
    ]
    by_key = {c.key: c for c in claims}
    for keys, text in caveats_of(records, borrowed):
        for k in keys:
            by_key[k].caveats.append(text)
    return claims


CLAIM_METHODS = {"a": ("gvdn-a", *BASELINES), "b": ("gvdn-d", "gvdn-a", "nav-rbd-dqn", "nav-rbd-a2c"),
                 "c": (), "d": DECLINE_METHODS, "e": ("gvdn-d", "gvdn-a", *BASELINES)}  # fmt: skip
"""the methods each claim compares ((c) compares each method with itself)"""
LEARNING_CLAIMS = ("a", "b")
"""the claims on how fast and how well the methods learn, which a change of what the dialog
DQN learns from bears on"""


def caveats_of(records: Sequence[RunRecord], borrowed: Sequence[RunRecord] = ()) -> list[tuple[tuple[str, ...], str]]:
    """(the claims it bears on, the caveat) for each way the condition's runs depart from the
    paper's setup, read from the runs' config.toml: the dialog DQN's departures from paper A.2
    (the replay refresh, with the extra dialogs it plays; the warm start; a learning rate or
    minibatch other than the paper's), and runs borrowed from another condition."""
    out: list[tuple[tuple[str, ...], str]] = []
    lent = {r.path for r in borrowed}
    learners = sorted({r.path for r in records if r.method in ("gvdn-d", "gvdn-a") and r.path not in lent})
    configs = [read_config(p / "config.toml").dialog_dqn for p in learners if (p / "config.toml").is_file()]
    if configs:
        dq, paper = configs[0], DialogDQNConfig()
        if any(c != dq for c in configs[1:]):
            out.append((LEARNING_CLAIMS,
                        "the learned-dialog runs of this condition differ in their dialog DQN"))
        if dq.refresh_every_dialogs:
            share = dq.refresh_dialogs / dq.refresh_every_dialogs
            out.append((LEARNING_CLAIMS, (
                f"the replay refresh plays {dq.refresh_dialogs} greedy dialogs after every "
                f"{dq.refresh_every_dialogs} training dialogs, {share * 100:.0f} % more dialogs (and a refill of "
                f"{dq.refresh_dialogs} more at each new best), outside the frame budget: per frame, "
                "the learned dialog gets more experience than the paper's")))  # fmt: skip
        if dq.warm_start_dialogs:
            out.append((LEARNING_CLAIMS, (
                f"the warm start fills the dialog DQN's replay with {dq.warm_start_dialogs:,} dialogs "
                "of the RBD script before training (no frames spent): the learned dialog starts by "
                "imitating the script that Nav-RBD-DQN and Nav-RBD-A2C use")))  # fmt: skip
        changed = [f"{k} {v:g} (paper {getattr(paper, k):g}, ×{v / getattr(paper, k):g})"
                   for k, v in (("lr", dq.lr), ("batch_size", dq.batch_size)) if v != getattr(paper, k)]  # fmt: skip
        if changed:
            out.append((LEARNING_CLAIMS, "the dialog DQN's " + ", ".join(changed)))
        other = [k for k, v in asdict(dq).items()
                 if v != getattr(paper, k) and k not in ("lr", "batch_size", "refresh_every_dialogs",
                                                         "warm_start_dialogs")]  # fmt: skip
        if other:
            shown = ", ".join(f"{k} = {getattr(dq, k)!r} (paper {getattr(paper, k)!r})" for k in other)
            out.append((LEARNING_CLAIMS, f"the dialog DQN's other departures from paper A.2: {shown}"))
    if borrowed:
        names = sorted({r.method for r in borrowed}, key=lambda m: list(CLAIM_METHODS["e"]).index(m)
                       if m in CLAIM_METHODS["e"] else 99)  # fmt: skip
        keys = tuple(k for k, ms in CLAIM_METHODS.items() if set(ms) & set(names))
        base = borrowed[0].condition.name
        out.append((keys, (
            f"{', '.join(label(m) for m in names)}: the runs of `{base}`, not rerun: trained by other "
            f"invocations (its reproduce.json), with the code of their day, "
            "not this condition's")))  # fmt: skip
    return out


def _runs(runs: Runs, method: str, house: str) -> list[RunRecord]:
    return runs.get((method, house), [])


def claim_gvdn_a_best(runs: Runs, houses: list[str]) -> Claim:
    """(a) GVDN-A's AUC is above every baseline's, in each house; final success beside.

    Fig. 2's curves are what the claim reads, and final success cannot separate methods that
    all end at 97–100 % (the line-of-sight conditions): the verdict is the AUC's."""
    claim = Claim(
        "a",
        "GVDN-A performed consistently better than the four baselines (Fig. 2)",
        "AUC of the success curve (mean success over training), per house; final success "
        "(mean of the last 5 evaluations) beside, which does not decide: where every method "
        "ends at 97–100 % it cannot separate them",
        beside_measure="final success",
    )
    for house in houses:
        ours = _runs(runs, "gvdn-a", house)
        for base in BASELINES:
            theirs = _runs(runs, base, house)
            name = f"{house}: GVDN-A > {label(base)}"
            claim.checks.append(compare(name, estimate(ours, "auc"), estimate(theirs, "auc")))
            claim.beside.append(compare(name, estimate(ours), estimate(theirs)))
    return claim


def claim_learns_faster(runs: Runs, houses: list[str]) -> Claim:
    """(b) GVDN-D / GVDN-A learn faster than Nav-RBD-DQN / Nav-RBD-A2C (AUC)."""
    claim = Claim(
        "b",
        "GVDN-D and GVDN-A are respectively learning faster than Nav-RBD-DQN and "
        "Nav-RBD-A2C (Fig. 2)",
        "AUC of the success curve (mean success over training)",
    )
    for house in houses:
        for ours, theirs in (("gvdn-d", "nav-rbd-dqn"), ("gvdn-a", "nav-rbd-a2c")):
            a_runs, b_runs = _runs(runs, ours, house), _runs(runs, theirs, house)
            claim.checks.append(
                compare(
                    f"{house}: {label(ours)} > {label(theirs)}",
                    estimate(a_runs, "auc"),
                    estimate(b_runs, "auc"),
                )
            )
            if a_runs and b_runs:
                claim.notes.append(threshold_note(house, ours, a_runs, theirs, b_runs))
    return claim


def threshold_note(
    house: str, ours: str, a: list[RunRecord], theirs: str, b: list[RunRecord]
) -> str:
    """Frames each of a pair needs to reach half the pair's best final success."""
    threshold = 0.5 * max(estimate(a).mean, estimate(b).mean)
    fa, fb = frames_to_reach(a, threshold), frames_to_reach(b, threshold)

    def show(f: float | None) -> str:
        return "never" if f is None else f"{f:,.0f} frames"

    return (
        f"{house}: frames to reach half the pair's best final success ({threshold:.2f}): "
        f"{label(ours)} {show(fa)}, {label(theirs)} {show(fb)}"
    )


def claim_house_ii_harder(runs: Runs, methods: list[str]) -> Claim:
    """(c) Every method's AUC is lower in house-II than in house-I."""
    claim = Claim(
        "c",
        "the learning rates of all methods in house-II are lower than in house-I",
        "AUC of the success curve, house-II < house-I for every method",
    )
    for method in methods:
        one, two = _runs(runs, method, "house-I"), _runs(runs, method, "house-II")
        claim.checks.append(
            compare(
                f"{label(method)}: house-II < house-I",
                estimate(two, "auc"),
                estimate(one, "auc"),
                greater=False,
            )
        )
        if one and two:
            claim.notes.append(
                f"{label(method)} final success: house-I {estimate(one).format(percent=True)}, "
                f"house-II {estimate(two).format(percent=True)}"
            )
    return claim


def decline_points(records: Sequence[RunRecord]) -> tuple[float, float]:
    """(decline point, half window) in frames, scaled for runs shorter than 1.75 M."""
    end = budget(records)
    scale = 1.0 if end >= PAPER_FRAMES else end / PAPER_FRAMES
    return DECLINE_FRAMES * scale, DECLINE_WINDOW * scale


def decline_levels(
    records: Sequence[RunRecord], column: str = "successful_dialogs_in_window"
) -> tuple[list[float], list[float]]:
    """Per seed: (mean around the decline point, mean over the last 10 %) of a window column."""
    point, half = decline_points(records)
    late = late_span(records)
    mid = [window_mean(r, column, point - half, point + half) for r in records]
    return mid, [window_mean(r, column, *late) for r in records]


def claim_dialogs_decline(runs: Runs, houses: list[str]) -> Claim:
    """(d) Successful dialogs in training are fewer late in training than around 750 k frames."""
    claim = Claim(
        "d",
        "after 750,000 training frames, the successful dialogs decrease in all four "
        "experiments (Nav-RBD-A2C and GVDN-A, both houses; Fig. 4)",
        "successful dialogs per evaluation window: mean over the last 10 % of training "
        "< mean over 650k–850k frames (paired by seed)",
    )
    scaled: set[str] = set()
    for house in houses:
        for method in DECLINE_METHODS:
            recs = _runs(runs, method, house)
            name = f"{house}: {label(method)} late < at 750k"
            if not recs:
                claim.checks.append(
                    Comparison(name, INCONCLUSIVE, math.nan, None, Estimate(()), None, 1, "no runs")
                )
                continue
            mid, late = decline_levels(recs)
            check = paired(name, mid, late, greater=False, digits=1)
            claim.checks.append(check)
            claim.notes.append(peak_note(house, method, recs, mid, late))
            point, half = decline_points(recs)
            if point < DECLINE_FRAMES:
                scaled.add(
                    f"runs end at {budget(recs):,.0f} frames, so the 750k point is scaled to "
                    f"{point:,.0f} frames (the same fraction of training), the window to "
                    f"±{half:,.0f}: a proxy for the paper's claim"
                )
    claim.notes += sorted(scaled)
    return claim


def peak_note(
    house: str, method: str, records: Sequence[RunRecord], mid: list[float], late: list[float]
) -> str:
    """Where the seed-mean successful-dialogs curve peaks, and the two levels compared."""
    frames, curve = seed_mean_curve(records, "successful_dialogs_in_window")
    i = int(np.nanargmax(curve))
    return (
        f"{house} {label(method)}: successful dialogs per window at the decline point "
        f"{finite(mid).format(1)}, late {finite(late).format(1)}; the seed-mean curve peaks at "
        f"{curve[i]:.1f} ({frames[i]:,.0f} frames) and ends at {curve[-1]:.1f}"
    )


def claim_lower_cost(runs: Runs, houses: list[str]) -> Claim:
    """(e) GVDN-D costs less than Nav-DQN and Nav-RBD-DQN, GVDN-A and Nav-RBD-A2C less than
    Nav-A2C."""
    claim = Claim(
        "e",
        "GVDN-D has a lower total cost than Nav-DQN and Nav-RBD-DQN; GVDN-A and "
        "Nav-RBD-A2C lower than Nav-A2C (Figs. 5–6)",
        "total cost per evaluation episode (2 × steps + 1 × dialog turns), averaged over training",
    )
    for house in houses:
        for ours, theirs in COST_PAIRS:
            a = estimate(_runs(runs, ours, house), "auc", "mean_cost")
            b = estimate(_runs(runs, theirs, house), "auc", "mean_cost")
            claim.checks.append(
                compare(f"{house}: {label(ours)} < {label(theirs)}", a, b, greater=False, digits=1)
            )
        for m in ("gvdn-d", "gvdn-a", "nav-dqn", "nav-rbd-dqn", "nav-a2c", "nav-rbd-a2c"):
            recs = _runs(runs, m, house)
            if recs:
                claim.notes.append(
                    f"{house} {label(m)}: final cost "
                    f"{estimate(recs, 'final', 'mean_cost').format(1)}"
                )
    return claim
