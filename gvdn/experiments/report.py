"""RESULTS.md: the numbers of a grid of runs, and the paper's claims checked against them.

Everything here reads only the runs' ``metrics.csv`` files (and, when present, the grid's
``reproduce.json`` for the command line and wall time). Statistics, stated once:

* **final success** of a run = mean success rate of its last `FINAL_EVALS` (5) evaluations;
* **AUC** of a run = area under its success-rate curve divided by the frames it spans, i.e. the
  mean success rate over training (1.0 = successful from the first frame);
* across seeds: the mean, with a 95 % Student-t interval over the seeds (n − 1 degrees of
  freedom; none with a single seed);
* a claim "A > B" is **reproduced** when A's mean exceeds B's and the 95 % Welch interval of
  the difference excludes 0, **not reproduced** when A's mean does not exceed B's, and
  **inconclusive** when it does but within noise (or data are missing). A claim made of
  several comparisons is reproduced when all are, not reproduced when any is not.
"""

from __future__ import annotations

import json
import logging
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError
from gvdn.experiments.methods import METHODS
from gvdn.experiments.storage import atomic_write_text, read_csv

log = logging.getLogger(__name__)

METRICS_FILE = "metrics.csv"
REPORT_FILE = "RESULTS.md"
REPRODUCE_FILE = "reproduce.json"
FINAL_EVALS = 5
"""evaluations averaged into a run's final success"""
RANDOM_SUCCESS = {"house-I": 0.067, "house-II": 0.042}
"""a uniformly random policy's success rate (SPEC §7: MatterSim transitions, noise on, 1000 episodes)"""
PAPER_FRAMES = 1_750_000
DECLINE_FRAMES = 750_000
"""paper §3.3: "After 750,000 training frames, the successful dialogs decrease" """
DECLINE_WINDOW = 100_000
"""± frames around the decline point averaged as the "before" level (scaled for short runs)"""
LATE_FRACTION = 0.1
"""the last 10 % of training is the "late" level of successful dialogs"""
BASELINES = ("nav-dqn", "nav-a2c", "nav-rbd-dqn", "nav-rbd-a2c")
DIALOG_METHODS = ("nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")
REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)  # fmt: skip
"""Student t 97.5 % quantiles for 1..30 degrees of freedom (no scipy needed)"""


# -- runs ----------------------------------------------------------------------------------


@dataclass
class RunRecord:
    """One run's metrics.csv as float arrays, with its method, house and seed."""

    method: str
    house: str
    seed: int
    path: Path
    data: dict[str, NDArray[np.float64]]

    @property
    def frames(self) -> NDArray[np.float64]:
        """Training frames of each evaluation."""
        return self.data["frames"]

    def column(self, name: str) -> NDArray[np.float64]:
        """A metric column (ConfigError if the file lacks it)."""
        if name not in self.data:
            raise ConfigError(f"{self.path}: metrics.csv has no column {name!r}")
        return self.data[name]


def load_runs(runs_dir: str | Path) -> list[RunRecord]:
    """Every run directory (one with a metrics.csv) directly under ``runs_dir``."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise ConfigError(f"{runs_dir}: no such directory")
    records = []
    for sub in sorted(p for p in runs_dir.iterdir() if (p / METRICS_FILE).is_file()):
        record = _load_run(sub)
        if record is not None:
            records.append(record)
    return records


def _load_run(run_dir: Path) -> RunRecord | None:
    ident = _identify(run_dir)
    if ident is None:
        log.warning("%s: cannot tell its method, house and seed; skipped", run_dir)
        return None
    rows = read_csv(run_dir / METRICS_FILE)
    if not rows:
        return None
    data = {k: np.array([float(r[k]) if r[k] not in ("", None) else np.nan for r in rows])
            for k in rows[0] if k is not None}  # fmt: skip
    if "frames" not in data or "success_rate" not in data:
        raise ConfigError(f"{run_dir / METRICS_FILE}: needs the columns frames and success_rate")
    return RunRecord(*ident, run_dir, data)


def _identify(run_dir: Path) -> tuple[str, str, int] | None:
    """(method, house, seed) from the directory name ``m__h__s``, else from config.toml."""
    parts = run_dir.name.split("__")
    if len(parts) == 3 and parts[0] in METHODS and parts[2].lstrip("-").isdigit():
        return parts[0], parts[1], int(parts[2])
    config = run_dir / "config.toml"
    if config.is_file():
        data = tomllib.loads(config.read_text(encoding="utf-8"))
        if data.get("method") in METHODS:
            return data["method"], str(data.get("house", "?")), int(data.get("seed", 0))
    return None


def group(records: Sequence[RunRecord]) -> dict[tuple[str, str], list[RunRecord]]:
    """Runs by (method, house), seeds sorted."""
    out: dict[tuple[str, str], list[RunRecord]] = {}
    for r in sorted(records, key=lambda r: r.seed):
        out.setdefault((r.method, r.house), []).append(r)
    return out


def houses_of(records: Sequence[RunRecord]) -> list[str]:
    """The houses present: house-I, house-II first, then the others by name."""
    names = {r.house for r in records}
    return [h for h in ("house-I", "house-II") if h in names] + sorted(names - {"house-I", "house-II"})


def methods_of(records: Sequence[RunRecord]) -> list[str]:
    """The methods present, in the paper's order."""
    names = {r.method for r in records}
    return [m for m in METHODS if m in names]


# -- per-run statistics -----------------------------------------------------------------------


def final_value(record: RunRecord, column: str = "success_rate", last: int = FINAL_EVALS) -> float:
    """Mean of a column over the run's last ``last`` evaluations."""
    return float(record.column(column)[-last:].mean())


def area_mean(record: RunRecord, column: str = "success_rate") -> float:
    """Area under a column's curve over the frames it spans, divided by that span."""
    x, y = record.frames, record.column(column)
    if len(x) < 2 or x[-1] <= x[0]:
        return float(y.mean())
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))


def smooth(values: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """Trailing moving average over ``window`` points (shorter at the start)."""
    if window <= 1 or len(values) == 0:
        return np.asarray(values, dtype=float)
    c = np.cumsum(np.insert(np.asarray(values, dtype=float), 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def smoothing_window(n_points: int) -> int:
    """Evaluations per moving-average window: about 35 independent points per curve."""
    return max(1, n_points // 35)


def seed_matrix(records: Sequence[RunRecord], column: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(frames, values[seed, frame]) on the frames every seed has evaluated."""
    common = records[0].frames
    for r in records[1:]:
        common = np.intersect1d(common, r.frames)
    rows = [r.column(column)[np.searchsorted(r.frames, common)] for r in records]
    return common, np.array(rows)


# -- across seeds ------------------------------------------------------------------------------


def t_quantile(df: float) -> float:
    """Student t 97.5 % quantile (rounded down degrees of freedom: conservative)."""
    k = int(math.floor(df))
    if k < 1:
        return math.inf
    return _T975[k - 1] if k <= len(_T975) else 1.96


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
    def interval(self) -> tuple[float, float] | None:
        """95 % t-interval of the mean."""
        if self.n < 2:
            return None
        half = t_quantile(self.n - 1) * self.sd / math.sqrt(self.n)
        return (self.mean - half, self.mean + half)

    def format(self, digits: int = 2, percent: bool = False) -> str:
        """``0.52 [0.44, 0.60]`` (or, for rates, ``52 % [44, 60]``); no interval with one seed.

        The interval is clipped to what the quantity can be: [0, 1] for rates, >= 0 for
        quantities that are never negative (costs, counts).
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
            text += f" [{low * scale:.{d}f}, {high * scale:.{d}f}]"
        return text


def estimate(records: Sequence[RunRecord], stat: str = "final", column: str = "success_rate") -> Estimate:
    """A per-run statistic (``final`` or ``auc``) of a column, over the given runs."""
    fn = final_value if stat == "final" else area_mean
    return Estimate(tuple(fn(r, column) for r in records))


@dataclass(frozen=True)
class Comparison:
    """Whether A is above (or below) B, by the module's rule."""

    label: str
    verdict: str
    evidence: str


def compare(label: str, a: Estimate, b: Estimate, *, greater: bool = True, digits: int = 3) -> Comparison:
    """Check ``a > b`` (or ``a < b``): means, their difference and its 95 % Welch interval."""
    if not a.values or not b.values:
        return Comparison(label, INCONCLUSIVE, "no runs for one side")
    diff = a.mean - b.mean
    sign = 1.0 if greater else -1.0
    ci = welch_interval(a, b)
    text = f"{a.mean:.{digits}f} vs {b.mean:.{digits}f} (difference {diff:+.{digits}f}"
    text += f", 95 % CI [{ci[0]:+.{digits}f}, {ci[1]:+.{digits}f}])" if ci else ", one seed: no CI)"
    if sign * diff <= 0:
        return Comparison(label, NOT_REPRODUCED, text)
    if ci is not None and (ci[0] > 0 if greater else ci[1] < 0):
        return Comparison(label, REPRODUCED, text)
    return Comparison(label, INCONCLUSIVE, text + (" — within noise" if ci else " — needs 2+ seeds"))


def welch_interval(a: Estimate, b: Estimate) -> tuple[float, float] | None:
    """95 % Welch interval of ``mean(a) − mean(b)`` (None unless both have 2+ seeds)."""
    if a.n < 2 or b.n < 2:
        return None
    va, vb = a.sd**2 / a.n, b.sd**2 / b.n
    diff = a.mean - b.mean
    se = math.sqrt(va + vb)
    if se == 0.0:
        return (diff, diff)
    df = (va + vb) ** 2 / (va**2 / (a.n - 1) + vb**2 / (b.n - 1))
    half = t_quantile(df) * se
    return (diff - half, diff + half)


def combine(verdicts: Sequence[str]) -> str:
    """All reproduced → reproduced; any not reproduced → not reproduced; else inconclusive."""
    if not verdicts:
        return INCONCLUSIVE
    if any(v == NOT_REPRODUCED for v in verdicts):
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return INCONCLUSIVE


# -- the paper's claims ------------------------------------------------------------------------


@dataclass
class Claim:
    """One claim of the paper, its verdict on our numbers and the comparisons behind it."""

    key: str
    statement: str
    measure: str
    checks: list[Comparison] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        """The combined verdict of the checks."""
        return combine([c.verdict for c in self.checks])


def label(method: str) -> str:
    """The paper's name of a method."""
    return METHODS[method].label if method in METHODS else method


def check_claims(records: Sequence[RunRecord]) -> list[Claim]:
    """The five claims (a)–(e), each with its per-house checks."""
    runs = group(records)
    houses = houses_of(records)
    return [
        claim_gvdn_a_best(runs, houses),
        claim_learns_faster(runs, houses),
        claim_house_ii_harder(runs, methods_of(records)),
        claim_dialogs_decline(runs, houses),
        claim_lower_cost(runs, houses),
    ]


def _runs(runs: dict[tuple[str, str], list[RunRecord]], method: str, house: str) -> list[RunRecord]:
    return runs.get((method, house), [])


def claim_gvdn_a_best(runs: dict[tuple[str, str], list[RunRecord]], houses: list[str]) -> Claim:
    """(a) GVDN-A's final success is above every baseline's, in each house."""
    claim = Claim("a", "GVDN-A performed consistently better than the four baselines (Fig. 2)",
                  "final success (mean of the last 5 evaluations), per house")  # fmt: skip
    for house in houses:
        a = estimate(_runs(runs, "gvdn-a", house))
        for base in BASELINES:
            b = estimate(_runs(runs, base, house))
            claim.checks.append(compare(f"{house}: GVDN-A > {label(base)}", a, b))
    return claim


def claim_learns_faster(runs: dict[tuple[str, str], list[RunRecord]], houses: list[str]) -> Claim:
    """(b) GVDN-D / GVDN-A learn faster than Nav-RBD-DQN / Nav-RBD-A2C (AUC)."""
    claim = Claim("b", "GVDN-D and GVDN-A are respectively learning faster than Nav-RBD-DQN and "
                  "Nav-RBD-A2C (Fig. 2)", "AUC of the success curve (mean success over training)")  # fmt: skip
    for house in houses:
        for ours, theirs in (("gvdn-d", "nav-rbd-dqn"), ("gvdn-a", "nav-rbd-a2c")):
            a_runs, b_runs = _runs(runs, ours, house), _runs(runs, theirs, house)
            check = compare(f"{house}: {label(ours)} > {label(theirs)}", estimate(a_runs, "auc"), estimate(b_runs, "auc"))
            claim.checks.append(check)
            if a_runs and b_runs:
                claim.notes.append(_threshold_note(house, ours, a_runs, theirs, b_runs))
    return claim


def frames_to_reach(records: Sequence[RunRecord], threshold: float) -> float | None:
    """First frame at which the seed-mean (smoothed) success curve reaches ``threshold``."""
    frames, values = seed_matrix(records, "success_rate")
    curve = smooth(values.mean(axis=0), smoothing_window(len(frames)))
    hits = np.flatnonzero(curve >= threshold)
    return float(frames[hits[0]]) if hits.size else None


def _threshold_note(house: str, ours: str, a: list[RunRecord], theirs: str, b: list[RunRecord]) -> str:
    best = max(estimate(a).mean, estimate(b).mean)
    threshold = 0.5 * best
    fa, fb = frames_to_reach(a, threshold), frames_to_reach(b, threshold)

    def show(f: float | None) -> str:
        return "never" if f is None else f"{f:,.0f} frames"

    return (f"{house}: frames to reach half the pair's best final success ({threshold:.2f}): "
            f"{label(ours)} {show(fa)}, {label(theirs)} {show(fb)}")  # fmt: skip


def claim_house_ii_harder(runs: dict[tuple[str, str], list[RunRecord]], methods: list[str]) -> Claim:
    """(c) Every method's AUC is lower in house-II than in house-I."""
    claim = Claim("c", "the learning rates of all methods in house-II are lower than in house-I",
                  "AUC of the success curve, house-II < house-I for every method")  # fmt: skip
    for method in methods:
        one, two = _runs(runs, method, "house-I"), _runs(runs, method, "house-II")
        claim.checks.append(compare(f"{label(method)}: house-II < house-I", estimate(two, "auc"),
                                    estimate(one, "auc"), greater=False))  # fmt: skip
        if one and two:
            claim.notes.append(f"{label(method)} final success: house-I {estimate(one).format(percent=True)}, "
                               f"house-II {estimate(two).format(percent=True)}")  # fmt: skip
    return claim


def decline_points(records: Sequence[RunRecord]) -> tuple[float, float, float]:
    """(decline point, half window, late start) in frames, scaled for runs shorter than 1.75 M."""
    budget = max(float(r.frames[-1]) for r in records)
    scale = 1.0 if budget >= PAPER_FRAMES else budget / PAPER_FRAMES
    return DECLINE_FRAMES * scale, DECLINE_WINDOW * scale, budget * (1.0 - LATE_FRACTION)


def claim_dialogs_decline(runs: dict[tuple[str, str], list[RunRecord]], houses: list[str]) -> Claim:
    """(d) Successful dialogs in training are fewer late in training than around 750 k frames."""
    claim = Claim("d", "after 750,000 training frames, the successful dialogs decrease in all four "
                  "experiments (Nav-RBD-A2C and GVDN-A, both houses; Fig. 4)",
                  "successful dialogs per evaluation window: mean over the last 10 % of training "
                  "< mean over 650k–850k frames (paired by seed)")  # fmt: skip
    scaled: set[str] = set()
    for house in houses:
        for method in ("nav-rbd-a2c", "gvdn-a"):
            recs = _runs(runs, method, house)
            name = f"{house}: {label(method)} late < at 750k"
            if not recs:
                claim.checks.append(Comparison(name, INCONCLUSIVE, "no runs"))
                continue
            point, half, late = decline_points(recs)
            mid_v, late_v = [], []
            for r in recs:
                y, x = r.column("successful_dialogs_in_window"), r.frames
                keep = x > 0
                mid_v.append(float(y[keep & (np.abs(x - point) <= half)].mean()) if (keep & (np.abs(x - point) <= half)).any() else math.nan)
                late_v.append(float(y[keep & (x >= late)].mean()) if (keep & (x >= late)).any() else math.nan)
            claim.checks.append(_paired_decline(name, mid_v, late_v))
            claim.notes.append(_peak_note(house, method, recs))
            if point < DECLINE_FRAMES:
                scaled.add(f"runs end at {max(r.frames[-1] for r in recs):,.0f} frames, so the 750k point "
                           f"is scaled to {point:,.0f} frames (the same fraction of training), the window "
                           f"to ±{half:,.0f}: a proxy for the paper's claim")  # fmt: skip
    claim.notes += sorted(scaled)
    return claim


def _paired_decline(name: str, mid: list[float], late: list[float]) -> Comparison:
    diffs = [b - a for a, b in zip(mid, late, strict=True) if not (math.isnan(a) or math.isnan(b))]
    if not diffs:
        return Comparison(name, INCONCLUSIVE, "too few evaluations around the decline point")
    d = Estimate(tuple(diffs))
    zero = Estimate(tuple(0.0 for _ in diffs))
    result = compare(name, d, zero, greater=False, digits=1)
    ci = d.interval
    text = (f"at the decline point {np.nanmean(mid):.1f}, late {np.nanmean(late):.1f}: change "
            f"{d.mean:+.1f}" + (f" (95 % CI [{ci[0]:+.1f}, {ci[1]:+.1f}], paired over {d.n} seeds)" if ci else
                                " (one seed: no CI)"))  # fmt: skip
    if result.verdict == INCONCLUSIVE:
        text += " — within noise"
    return Comparison(name, result.verdict, text)


def _peak_note(house: str, method: str, records: Sequence[RunRecord]) -> str:
    frames, values = seed_matrix(records, "successful_dialogs_in_window")
    curve = smooth(values.mean(axis=0), smoothing_window(len(frames)))
    i = int(np.argmax(curve))
    return (f"{house} {label(method)}: successful dialogs per window peak at {curve[i]:.1f} "
            f"({frames[i]:,.0f} frames), end at {curve[-1]:.1f}")  # fmt: skip


def claim_lower_cost(runs: dict[tuple[str, str], list[RunRecord]], houses: list[str]) -> Claim:
    """(e) GVDN-D costs less than Nav-DQN and Nav-RBD-DQN; GVDN-A less than Nav-A2C."""
    claim = Claim("e", "GVDN-D has a lower total cost than Nav-DQN and Nav-RBD-DQN; GVDN-A (and "
                  "Nav-RBD-A2C) lower than Nav-A2C (Figs. 5–6)",
                  "total cost per evaluation episode (2 × steps + 1 × dialog turns), averaged "
                  "over training")  # fmt: skip
    for house in houses:
        for ours, theirs in (("gvdn-d", "nav-dqn"), ("gvdn-d", "nav-rbd-dqn"), ("gvdn-a", "nav-a2c")):
            a = estimate(_runs(runs, ours, house), "auc", "mean_cost")
            b = estimate(_runs(runs, theirs, house), "auc", "mean_cost")
            claim.checks.append(compare(f"{house}: {label(ours)} < {label(theirs)}", a, b, greater=False, digits=1))
        for m in ("gvdn-d", "gvdn-a", "nav-dqn", "nav-rbd-dqn", "nav-a2c"):
            recs = _runs(runs, m, house)
            if recs:
                claim.notes.append(f"{house} {label(m)}: final cost {estimate(recs, 'final', 'mean_cost').format(1)}")
    return claim


# -- the report ---------------------------------------------------------------------------------


def success_table(records: Sequence[RunRecord]) -> str:
    """Markdown: final success and AUC per method (rows) and house (columns), with 95 % CIs."""
    runs = group(records)
    houses = houses_of(records)
    head = "| method | " + " | ".join(f"{h} final | {h} AUC" for h in houses) + " | seeds |"
    rule = "|---|" + "---:|---:|" * len(houses) + "---:|"
    lines = [head, rule]
    for method in methods_of(records):
        cells = []
        seeds = set()
        for h in houses:
            recs = _runs(runs, method, h)
            seeds.add(len(recs))
            cells += [estimate(recs).format(percent=True), estimate(recs, "auc").format(percent=True)]
        lines.append(f"| {label(method)} | " + " | ".join(cells) + f" | {'/'.join(map(str, sorted(seeds)))} |")
    ref = [f"{RANDOM_SUCCESS[h] * 100:.1f} % | —" if h in RANDOM_SUCCESS else "— | —" for h in houses]
    lines.append("| uniformly random policy (SPEC §7) | " + " | ".join(ref) + " | |")
    return "\n".join(lines)


def pitfall_table(records: Sequence[RunRecord]) -> str:
    """Markdown: dialogs per episode over training (the dialog-loop pitfall, SPEC §3)."""
    runs = group(records)
    lines = [
        "| method | house | peak dialogs / episode (training) | at frames | near 25k frames | final (training) "
        "| final (greedy evaluation) | final turns / dialog |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for h in houses_of(records):
        for m in DIALOG_METHODS:
            recs = _runs(runs, m, h)
            if not recs:
                continue
            frames, values = seed_matrix(recs, "dialogs_per_episode")
            mean = values.mean(axis=0)
            train = mean[1:] if len(mean) > 1 else mean  # row 0 is before any training
            i = int(np.argmax(train)) + (1 if len(mean) > 1 else 0)
            j = int(np.argmin(np.abs(frames - 25_000)))
            lines.append(
                f"| {label(m)} | {h} | {mean[i]:.2f} | {frames[i]:,.0f} | {mean[j]:.2f} "
                f"({frames[j]:,.0f}) | {estimate(recs, 'final', 'dialogs_per_episode').mean:.2f} "
                f"| {estimate(recs, 'final', 'eval_dialogs_per_episode').mean:.2f} "
                f"| {estimate(recs, 'final', 'mean_dialog_turns').mean:.1f} |"
            )
    return "\n".join(lines)


def claims_section(claims: Sequence[Claim]) -> str:
    """Markdown: the summary table of verdicts, then each claim's evidence."""
    lines = ["| claim | verdict | measure |", "|---|---|---|"]
    for c in claims:
        lines.append(f"| ({c.key}) {c.statement} | **{c.verdict}** | {c.measure} |")
    for c in claims:
        lines += ["", f"### ({c.key}) {c.statement}: **{c.verdict}**", "", f"Measure: {c.measure}.", ""]
        lines += [f"- {x.label}: **{x.verdict}** — {x.evidence}" for x in c.checks]
        lines += [f"- {note}" for note in c.notes]
    return "\n".join(lines)


def read_invocations(out_dir: Path) -> list[dict]:
    """The ``gvdn reproduce`` invocations recorded in ``reproduce.json`` (empty if none)."""
    path = out_dir / REPRODUCE_FILE
    if not path.is_file():
        return []
    try:
        return list(json.loads(path.read_text(encoding="utf-8")).get("invocations", []))
    except (json.JSONDecodeError, AttributeError):
        log.warning("%s: not a reproduce record; ignored", path)
        return []


def setup_section(records: Sequence[RunRecord], invocations: Sequence[dict]) -> str:
    """Markdown: what was run, how long it took, and the reference points."""
    runs = group(records)
    frames = sorted({int(r.frames[-1]) for r in records})
    steps = sorted({int(np.median(np.diff(r.frames))) for r in records if len(r.frames) > 1})
    seeds = sorted({r.seed for r in records})
    lines = [
        f"- runs: {len(records)} ({len(methods_of(records))} methods × {len(houses_of(records))} houses, "
        f"seeds {', '.join(map(str, seeds))}; {len(runs)} method–house cells)",
        f"- frames per run (last evaluation): {', '.join(f'{f:,}' for f in frames)}; "
        f"evaluation every {', '.join(f'{s:,}' for s in steps) or '—'} frames",
        "- reference: a uniformly random policy succeeds "
        + ", ".join(f"{v * 100:.1f} % in {h}" for h, v in RANDOM_SUCCESS.items())
        + " (SPEC §7; MatterSim transitions, noise on, 1000 fixed episodes); the optimal policy 100 %",
    ]
    train_s = sum(float(r.data["wall_seconds"][-1]) for r in records if "wall_seconds" in r.data)
    lines.append(f"- training time summed over runs (metrics' wall_seconds): {train_s / 3600:.2f} h")
    for inv in invocations:
        lines.append(
            f"- `{inv.get('command', '?')}` ({inv.get('started', '?')}): wall time "
            f"{float(inv.get('wall_seconds', 0)) / 60:.1f} min on {inv.get('workers', '?')} "
            f"{inv.get('backend', '?')} workers; runs trained {inv.get('runs', {}).get('trained', '?')}, "
            f"skipped {inv.get('runs', {}).get('skipped', '?')}, failed {inv.get('runs', {}).get('failed', '?')}"
        )
    return "\n".join(lines)


def render_report(records: Sequence[RunRecord], invocations: Sequence[dict] = (), figures: Sequence[str] = ()) -> str:
    """The whole RESULTS.md text."""
    if not records:
        raise ConfigError("no runs with a metrics.csv to report on")
    claims = check_claims(records)
    parts = [
        "# Results",
        "",
        "Generated by `gvdn reproduce` / `gvdn plot` from the runs' metrics.csv files alone.",
        "",
        "## Setup",
        "",
        setup_section(records, invocations),
        "",
        "## Final success rate and area under the success curve",
        "",
        "Final = mean success rate of a run's last 5 evaluations; AUC = area under its success "
        "curve over the frames it spans, divided by that span (its mean success over training). "
        "Each cell: mean over seeds [95 % Student-t interval over seeds; none with one seed].",
        "",
        success_table(records),
        "",
        "## The paper's claims, checked",
        "",
        "Rule: \"A > B\" is **reproduced** when A's mean exceeds B's and the 95 % Welch interval "
        "of the difference excludes 0; **not reproduced** when A's mean does not exceed B's; "
        "**inconclusive** when it does but within noise. A claim is reproduced when all its "
        "comparisons are, not reproduced when any is not.",
        "",
        claims_section(claims),
        "",
        "## The dialog-loop pitfall (SPEC §3)",
        "",
        "Dialogs per episode: in training (per evaluation window, ε-greedy acting, rule trigger "
        "for the RBD methods) and in the greedy evaluation episodes; mean over seeds. A failed "
        "dialog leaves the central state unchanged, so a policy can loop on `dialog`.",
        "",
        pitfall_table(records),
    ]
    if figures:
        parts += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures]
    return "\n".join(parts) + "\n"


def write_report(runs_dir: str | Path, out_dir: str | Path | None = None, figures: Sequence[str] = ()) -> Path:
    """Write ``RESULTS.md`` for the runs in ``runs_dir`` into ``out_dir`` (default: runs_dir)."""
    runs_dir = Path(runs_dir)
    out = Path(out_dir) if out_dir is not None else runs_dir
    text = render_report(load_runs(runs_dir), read_invocations(runs_dir), figures)
    path = out / REPORT_FILE
    atomic_write_text(path, text)
    return path
