"""RESULTS.md: every condition's numbers, the paper's claims side by side, the dialogs, the figures.

The text is a function of the run files alone (`RunSet`), so that regenerating it from the
committed evidence gives the committed report line for line; only lines that record a date
or a wall time may differ (`gvdn.reporting.evidence.VOLATILE_LINE`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gvdn.errors import ConfigError
from gvdn.experiments.config import PAPER_FRAMES
from gvdn.experiments.storage import atomic_write_text
from gvdn.reporting.claims import Claim, check_claims, estimate
from gvdn.reporting.conditions import Condition
from gvdn.reporting.dialog_tables import dialogs_section
from gvdn.reporting.runs import (
    RANDOM_SUCCESS,
    REPORT_FILE,
    RunRecord,
    RunSet,
    group,
    houses_of,
    label,
    load_run_set,
    methods_of,
)
from gvdn.reporting.stats import NOT_REPRODUCED, REPRODUCED

RULE = (
    'Rule (seeds are the units): a claimed direction "A > B" is **reproduced** when the 95 % '
    "Welch interval of mean(A) − mean(B) excludes 0 on the claimed side, **not reproduced** when "
    "it excludes 0 on the opposite side (the data contradict the claim), and **inconclusive** "
    "otherwise (within noise, one seed, or no runs). Claim (d) compares each seed with itself "
    "(a one-sample t-interval of the per-seed changes). A claim is reproduced when all its "
    "comparisons are, not reproduced when any is, else inconclusive. Each cell: verdict, the two "
    "means and the difference [95 % interval]."
)


def success_table(records: Sequence[RunRecord]) -> str:
    """Markdown: final success and AUC per method (rows) and house (columns), with 95 % CIs,
    and the final SPL beside success when the runs record it."""
    runs = group(records)
    houses = houses_of(records)
    spl = any(r.has("spl") and np.isfinite(r.column("spl")).any() for r in records)
    per_house = ("final", "SPL", "AUC") if spl else ("final", "AUC")
    head = "| method | " + " | ".join(f"{h} {c}" for h in houses for c in per_house) + " | seeds |"
    lines = [head, "|---|" + "---:|" * len(per_house) * len(houses) + "---:|"]
    for method in methods_of(records):
        cells, seeds = [], set()
        for h in houses:
            recs = runs.get((method, h), [])
            seeds.add(len(recs))
            cells.append(estimate(recs).format(percent=True))
            if spl:
                with_spl = [r for r in recs if r.has("spl")]
                cells.append(estimate(with_spl, column="spl").format(2, upper=1.0) if with_spl else "—")
            cells.append(estimate(recs, "auc").format(percent=True))
        lines.append(
            f"| {label(method)} | "
            + " | ".join(cells)
            + f" | {'/'.join(map(str, sorted(seeds)))} |"
        )
    blank = " | —" * (len(per_house) - 1)
    ref = [f"{RANDOM_SUCCESS[h] * 100:.1f} %{blank}" if h in RANDOM_SUCCESS else "—" + blank for h in houses]
    lines.append("| uniformly random policy (docs/design.md §7) | " + " | ".join(ref) + " | |")
    return "\n".join(lines)


def conditions_table(run_set: RunSet) -> str:
    """Markdown: each condition, its folder name and what was run in it."""
    lines = [
        "| condition | folder | runs | methods × houses × seeds | frames per run |",
        "|---|---|---:|---|---:|",
    ]
    for condition in run_set.conditions:
        recs = run_set.of(condition)
        borrowed = run_set.borrowed(condition)
        seeds = sorted({r.seed for r in recs})
        frames = ", ".join(f"{f:,}" for f in sorted({int(r.frames[-1]) for r in recs}))
        base = condition.base.name
        own = len(recs) - len(borrowed)
        runs = f"{own} (+ {len(borrowed)} of `{base}`)" if borrowed else len(recs)
        lines.append(
            f"| {condition.title} | `{condition.name}` | {runs} | {len(methods_of(recs))} × "
            f"{len(houses_of(recs))} × {len(seeds)} | {frames} |"
        )
    return "\n".join(lines)


def borrowed_line(run_set: RunSet, condition: Any) -> list[str]:
    """The setup line of a variant condition that takes methods from its base condition."""
    borrowed = run_set.borrowed(condition)
    if not borrowed:
        return []
    names = ", ".join(label(m) for m in methods_of(borrowed))
    return [f"- {names}: the runs of `{condition.base.name}` (not rerun: the variant changes only "
            "what these methods do not use)"]  # fmt: skip


def setup_section(records: Sequence[RunRecord], invocations: Sequence[dict[str, Any]]) -> str:
    """Markdown: what was run in one condition, how long it took, and the reference points."""
    runs = group(records)
    frames = sorted({int(r.frames[-1]) for r in records})
    steps = sorted({int(np.median(np.diff(r.frames))) for r in records if len(r.frames) > 1})
    seeds = sorted({r.seed for r in records})
    train_s, processes = training_seconds(records)
    lines = [
        f"- runs: {len(records)} ({len(methods_of(records))} methods × "
        f"{len(houses_of(records))} houses, seeds {', '.join(map(str, seeds))}; "
        f"{len(runs)} method–house cells)",
        f"- frames per run (last evaluation): {', '.join(f'{f:,}' for f in frames)}; "
        f"evaluation every {', '.join(f'{s:,}' for s in steps) or '—'} frames",
        f"- training wall time: {train_s / 3600:.2f} h summed over {processes} training processes "
        "(the runs of a seed group share one clock, metrics' wall_seconds, and count once)",
    ]
    return "\n".join(lines + invocation_lines(invocations))


def training_seconds(records: Sequence[RunRecord]) -> tuple[float, int]:
    """Wall time of the processes that trained the runs, and how many there were.

    The seeds of a seed group are trained by one process, and each of their metrics.csv
    records that process's clock, so their final ``wall_seconds`` are equal: such runs (same
    method and house, same final clock) count once, a run trained alone counts by itself.
    """
    clocks = {(r.method, r.house, float(r.data["wall_seconds"][-1]))
              for r in records if r.has("wall_seconds")}  # fmt: skip
    return sum(c[2] for c in clocks), len(clocks)


def invocation_lines(invocations: Sequence[dict[str, Any]]) -> list[str]:
    """The provenance lines of reproduce.json's invocations: one per call that trained (or
    failed) a run, then one line for the calls that trained nothing, since a call re-run on
    complete runs only skips them and its 0-minute wall time describes none of them. Every line
    names a start time, so it counts as volatile (`gvdn.reporting.evidence.VOLATILE_LINE`)."""
    def worked(inv: dict[str, Any]) -> bool:
        runs = inv.get("runs", {})
        return bool(runs.get("trained", 1) or runs.get("failed", 0))

    lines = [invocation_line(inv) for inv in invocations if worked(inv)]
    idle = [inv for inv in invocations if not worked(inv)]
    if idle:
        calls = "; ".join(f"`{inv.get('command', '?')}` ({inv.get('started', '?')})" for inv in idle)
        head = ("no recorded call trained these runs (the reproduce.json kept with them holds only calls made "
                "once they were complete); " if not lines else "")  # fmt: skip
        lines.append(f"- {head}{len(idle)} call{'s' if len(idle) != 1 else ''} that found every run "
                     f"complete and trained nothing: {calls}")  # fmt: skip
    return lines


def invocation_line(inv: dict[str, Any]) -> str:
    """One ``gvdn reproduce`` invocation of reproduce.json: command, start, wall time, runs."""
    runs = inv.get("runs", {})
    return (
        f"- `{inv.get('command', '?')}` ({inv.get('started', '?')}): wall time "
        f"{float(inv.get('wall_seconds', 0)) / 60:.1f} min on {inv.get('workers', '?')} "
        f"{inv.get('backend', '?')} workers; runs trained {runs.get('trained', '?')}, "
        f"skipped {runs.get('skipped', '?')}, failed {runs.get('failed', '?')}"
    )


def _tally(claim: Claim) -> str:
    verdicts = [c.verdict for c in claim.checks]
    good, bad = verdicts.count(REPRODUCED), verdicts.count(NOT_REPRODUCED)
    return f"{good} reproduced, {bad} not, {len(verdicts) - good - bad} inconclusive"


def _claims_header(conditions: Sequence[Condition]) -> list[str]:
    return ["| claim | " + " | ".join(cond.title for cond in conditions) + " |",
            "|---|" + "---|" * len(conditions)]  # fmt: skip


def _beside_tally(claim: Claim) -> str:
    verdicts = [c.verdict for c in claim.beside]
    good, bad = verdicts.count(REPRODUCED), verdicts.count(NOT_REPRODUCED)
    return f"{good} reproduced, {bad} not, {len(verdicts) - good - bad} inconclusive"


def _claim_row(claim: Claim, per_condition: Sequence[Claim]) -> str:
    """A claim's bold row: its verdict and tally in each condition (and the tally on the measure
    reported beside, and how many caveats bear on it)."""
    cells = []
    for c in per_condition:
        cell = f"**{c.verdict}** ({_tally(c)})"
        if c.beside:
            cell += f"; on {c.beside_measure}: {_beside_tally(c)}"
        if c.caveats:
            cell += f"; {len(c.caveats)} caveat{'s' if len(c.caveats) > 1 else ''}"
        cells.append(cell)
    return f"| **({claim.key})** {claim.statement} | " + " | ".join(cells) + " |"


def caveats_section(
    conditions: Sequence[Condition], claims: dict[Condition, list[Claim]]
) -> list[str]:
    """Markdown lines: each condition's caveats, with the claims they bear on (none: no lines)."""
    out: list[str] = []
    for cond in conditions:
        texts: dict[str, list[str]] = {}
        for c in claims[cond]:
            for text in c.caveats:
                texts.setdefault(text, []).append(c.key)
        if texts:
            out += ["", f"Caveats of {cond.title} (read from its runs' config.toml), "
                    "beside the claims they bear on:", ""]  # fmt: skip
            out += [f"- ({', '.join(keys)}) {text}" for text, keys in texts.items()]
    return out


def claims_summary(claims: dict[Condition, list[Claim]]) -> str:
    """Markdown: the claims' verdicts alone, a column per condition (the table's bold rows)."""
    conditions = list(claims)
    rows = [_claim_row(claim, [claims[cond][i] for cond in conditions])
            for i, claim in enumerate(next(iter(claims.values())))]  # fmt: skip
    return "\n".join(_claims_header(conditions) + rows)


def _check_rows(per_condition: Sequence[Claim], field: str) -> list[tuple[str, list[str]]]:
    """(label, one cell per condition) of each comparison of a claim's ``field`` (``checks``
    or ``beside``), in first-seen order; a condition without it gets "—"."""
    names = list(dict.fromkeys(x.label for c in per_condition for x in getattr(c, field)))
    rows = []
    for name in names:
        found = [next((x for x in getattr(c, field) if x.label == name), None) for c in per_condition]
        rows.append((name, ["—" if x is None else f"{x.verdict}: {x.numbers}" for x in found]))
    return rows


def claims_table(claims: dict[Condition, list[Claim]]) -> str:
    """Markdown: one table of the claims and their comparisons, a column per condition."""
    conditions = list(claims)
    lines = _claims_header(conditions)
    for i, claim in enumerate(next(iter(claims.values()))):
        per_condition = [claims[cond][i] for cond in conditions]
        lines.append(_claim_row(claim, per_condition))
        for name, cells in _check_rows(per_condition, "checks"):
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        measure = per_condition[0].beside_measure
        for name, cells in _check_rows(per_condition, "beside"):
            lines.append(f"| {name} (on {measure}, not deciding) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def claims_detail(claims: Sequence[Claim]) -> str:
    """Markdown: each claim's measure, comparisons and notes, for one condition."""
    lines: list[str] = []
    for c in claims:
        lines += [
            "",
            f"#### ({c.key}) {c.statement}: **{c.verdict}**",
            "",
            f"Measure: {c.measure}.",
            "",
        ]
        lines += [f"- {x.label}: **{x.verdict}** — {x.evidence}" for x in c.checks]
        lines += [f"- on {c.beside_measure} (not deciding): {x.label}: {x.verdict} — {x.evidence}" for x in c.beside]
        lines += [f"- {note}" for note in c.notes]
        lines += [f"- caveat: {text}" for text in c.caveats]
    return "\n".join(lines[1:])


def figures_section(run_set: RunSet, figures: Sequence[str]) -> list[str]:
    """Markdown lines: the figures, under their condition's heading when filed by condition."""
    names = {cond.name: cond for cond in run_set.conditions}
    out: list[str] = []
    loose = [f for f in figures if Path(f).parent.name not in names]
    out += [f"![{Path(f).stem}]({f})" for f in loose]
    for name, condition in names.items():
        mine = [f for f in figures if Path(f).parent.name == name]
        if mine:
            out += ["", f"### {condition.title}", ""] + [f"![{Path(f).stem}]({f})" for f in mine]
    return out[1:] if out and out[0] == "" else out


def short_run_note(run_set: RunSet) -> str:
    """The warning of a report whose runs trained less than the paper's 1.75 M frames (e.g.
    `gvdn reproduce --quick`, 100 000): its verdicts say what so few frames show, and the
    claims are about the full budget. Empty for full-length runs."""
    frames = max(int(r.frames[-1]) for r in run_set.runs if len(r.frames)) if run_set.runs else 0
    if frames >= PAPER_FRAMES:
        return ""
    what = "a quick run (`gvdn reproduce --quick`)" if _quick(run_set) else "a short run"
    return (f"**This is {what}: {frames:,} frames per run at most, not the paper's {PAPER_FRAMES:,}.** "
            "Its verdicts say what the curves show after so few frames; they do not test the paper's "
            "claims, which are about full-length runs (their report: docs/results/RESULTS.md).")


def _quick(run_set: RunSet) -> bool:
    """Whether a recorded invocation was ``gvdn reproduce --quick``."""
    calls = [inv for invs in run_set.invocations.values() for inv in invs]
    return any("--quick" in str(inv.get("command", "")).split() for inv in calls)


def render_report(run_set: RunSet, figures: Sequence[str] = ()) -> str:
    """The whole RESULTS.md text."""
    if not run_set.runs:
        raise ConfigError("no runs with a metrics.csv to report on")
    conditions = run_set.conditions
    claims = {cond: check_claims(run_set.of(cond), run_set.borrowed(cond)) for cond in conditions}
    short = short_run_note(run_set)
    parts = [
        "# Results" + (" of a quick run" if short and _quick(run_set) else " of a short run" if short else ""),
        "",
        "Generated by `gvdn reproduce` / `gvdn plot` from the runs' metrics.csv, config.toml, "
        "dialogs.json and reproduce.json files alone.",
        *(["", short] if short else []),
        "",
        "## Conditions",
        "",
        "A condition is what the robot saw: its perception (docs/design.md §4a) and visual "
        "features, read from each run's config.toml (a config without perception is "
        "`annotated`), and for a variant a configuration of ours that departs from the paper's "
        "(its config's `variant`, a file under configs/), whose condition takes the methods it "
        "did not rerun from its base condition.",
        "",
        conditions_table(run_set),
        "",
        "## Setup",
        "",
    ]
    parts += [
        "- reference: a uniformly random policy succeeds "
        + ", ".join(f"{v * 100:.1f} % in {h}" for h, v in RANDOM_SUCCESS.items())
        + " (docs/design.md §7; MatterSim transitions, noise on, 1000 fixed episodes); "
        "the optimal policy 100 %"
    ]
    parts += invocation_lines(run_set.invocations.get("", []))
    for cond in conditions:
        parts += [
            "",
            f"### {cond.title}",
            "",
            setup_section([r for r in run_set.of(cond) if r.condition == cond],
                          run_set.invocations.get(cond.name, [])),
            *borrowed_line(run_set, cond),
        ]
    parts += [
        "",
        "## Final success rate and area under the success curve",
        "",
        "Final = mean success rate of a run's last 5 evaluations; AUC = area under its success "
        "curve over the frames it spans, divided by that span (its mean success over training). "
        "Each cell: mean over seeds [95 % Student-t interval over seeds; none with one seed].",
    ]
    for cond in conditions:
        parts += ["", f"### {cond.title}", "", success_table(run_set.of(cond))]
    parts += ["", "## The paper's claims, checked, condition by condition", "", RULE, *(["", short] if short else [])]
    parts += ["", "In short:", "", claims_summary(claims), *caveats_section(conditions, claims)]
    parts += ["", "Every comparison:", "", claims_table(claims)]
    parts += ["", dialogs_section(run_set)]
    parts += ["", "## Per-condition detail: the evidence behind each claim"]
    for cond in conditions:
        parts += ["", f"### {cond.title}", "", claims_detail(claims[cond])]
    if figures:
        parts += ["", "## Figures", "", *figures_section(run_set, figures)]
    return "\n".join(parts) + "\n"


def write_report(
    path: str | Path, out_dir: str | Path | None = None, figures: Sequence[str] = ()
) -> Path:
    """Write ``RESULTS.md`` for the runs under ``path`` into ``out_dir`` (default: path)."""
    path = Path(path)
    out = Path(out_dir) if out_dir is not None else path
    target = out / REPORT_FILE
    atomic_write_text(target, render_report(load_run_set(path), figures))
    return target
