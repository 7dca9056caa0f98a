"""The dialog part of RESULTS.md: wrong rooms, dialogs per episode, successful dialogs, and
what the learned dialog says that the script does not, each per condition."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from gvdn.reporting.claims import decline_levels, estimate
from gvdn.reporting.curves import early_span, seed_matrix, seed_mean_curve, window_mean
from gvdn.reporting.dialogs import (
    DIALOG_METHODS,
    LEARNED_DIALOG_METHODS,
    Context,
    contexts,
    greedy_rates,
    misled_rates,
    successful_shares,
)
from gvdn.reporting.runs import PAPER_HOUSES, RunRecord, RunSet, group, houses_of, label
from gvdn.reporting.stats import Estimate, finite

Table = Callable[[Sequence[RunRecord]], str]


def _pct(e: Estimate) -> str:
    return e.format(percent=True)


def _ceiling(e: Estimate | None) -> str:
    """The ceiling's share (the same for every seed of a house, so its mean alone)."""
    return "—" if e is None else f"{e.mean * 100:.0f} %"


def _method_houses(
    records: Sequence[RunRecord], methods: Sequence[str]
) -> list[tuple[str, str, list[RunRecord]]]:
    runs = group(records)
    return [(m, h, runs[(m, h)]) for h in houses_of(records) for m in methods if (m, h) in runs]


def wrong_room_table(records: Sequence[RunRecord]) -> str:
    """Markdown: the share of dialogs that misled, in training and in the final greedy dialog."""
    lines = [
        "| method | house | training dialogs that misled: early (first 10 %) | late (last 10 %) "
        "| final dialog from every viewpoint: misled | succeeded | named an object it does not see "
        "| the RBD script there: misled | succeeded | the best dialog possible there: succeeded |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m, h, recs in _method_houses(records, DIALOG_METHODS):
        early, late = misled_rates(recs)
        g = greedy_rates(recs)
        greedy = (
            [
                _pct(g.policy_misled),
                _pct(g.policy_success),
                "—" if g.policy_unseen is None else _pct(g.policy_unseen),
                _pct(g.script_misled),
                _pct(g.script_success),
                _ceiling(g.ceiling_success),
            ]
            if g
            else ["—"] * 6
        )
        lines.append(
            f"| {label(m)} | {h} | {_pct(early)} | {_pct(late)} | " + " | ".join(greedy) + " |"
        )
    return "\n".join(lines)


def pitfall_table(records: Sequence[RunRecord]) -> str:
    """Markdown: dialogs per episode over training (the dialog-loop pitfall, docs/design.md §3)."""
    lines = [
        "| method | house | peak dialogs / episode (training) | at frames | near 25k frames "
        "| final (training) | final (greedy evaluation) | final turns / dialog |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for m, h, recs in _method_houses(records, DIALOG_METHODS):
        frames, values = seed_matrix(recs, "dialogs_per_episode")
        mean = values.mean(axis=0)
        start = 1 if len(mean) > 1 else 0  # row 0 is before any training
        i = int(np.nanargmax(mean[start:])) + start
        j = int(np.argmin(np.abs(frames - 25_000)))
        lines.append(
            f"| {label(m)} | {h} | {mean[i]:.2f} | {frames[i]:,.0f} "
            f"| {mean[j]:.2f} ({frames[j]:,.0f}) "
            f"| {estimate(recs, 'final', 'dialogs_per_episode').mean:.2f} "
            f"| {estimate(recs, 'final', 'eval_dialogs_per_episode').mean:.2f} "
            f"| {estimate(recs, 'final', 'mean_dialog_turns').mean:.1f} |"
        )
    return "\n".join(lines)


def successful_dialogs_table(records: Sequence[RunRecord]) -> str:
    """Markdown: successful dialogs per evaluation window: early, around 750k, late, the peak."""
    lines = [
        "| method | house | successful dialogs / window: early (first 10 %) | around 750k "
        "| late (last 10 %) | peak of the seed mean (frames) | share of dialogs successful: early "
        "| late | first dialogs at a viewpoint: early | late |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    column = "successful_dialogs_in_window"
    for m, h, recs in _method_houses(records, DIALOG_METHODS):
        early = finite([window_mean(r, column, *early_span(recs)) for r in recs])
        mid, late = decline_levels(recs)
        frames, curve = seed_mean_curve(recs, column)
        train = frames > 0
        i = int(np.nanargmax(np.where(train, curve, -np.inf))) if train.any() else 0
        share_early, share_late = successful_shares(recs)
        first_early, first_late = successful_shares(recs, first=True)
        lines.append(
            f"| {label(m)} | {h} | {early.format(1)} | {finite(mid).format(1)} | "
            f"{finite(late).format(1)} | {curve[i]:.1f} ({frames[i]:,.0f}) | "
            f"{_pct(share_early)} | {_pct(share_late)} | {_pct(first_early)} | {_pct(first_late)} |"
        )
    return "\n".join(lines)


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell (room and object names are data)."""
    return text.replace("|", "\\|")


def _shares(pairs: Sequence[tuple[str, float]]) -> str:
    return ", ".join(f"`{_cell(act)}` {share * 100:.0f} %" for act, share in pairs) or "—"


def _rates(c: Context, side: str) -> str:
    return f"{c.rate(side, 'success') * 100:.0f} % / {c.rate(side, 'misled') * 100:.0f} %"


def context_table(found: Sequence[Context]) -> str:
    """Markdown: per room label, the most frequent first informs of the policy and the script."""
    lines = [
        "| robot's room | dialogs | the policy's first informs | the script's first informs "
        "| differ | policy succeeded / misled | script succeeded / misled "
        "| informs the script never gives here |",
        "|---|---:|---|---|---|---:|---:|---|",
    ]
    for c in found:
        novel = ", ".join(f"`{_cell(act)}` ×{n}" for act, n in c.novel()) or "—"
        lines.append(
            f"| {_cell(c.room)} | {c.n} | {_shares(c.top('policy'))} "
            f"| {_shares(c.top('script'))} | {'**yes**' if c.differs else 'no'} "
            f"| {_rates(c, 'policy')} | {_rates(c, 'script')} | {novel} |"
        )
    return "\n".join(lines)


def learned_vs_script(records: Sequence[RunRecord]) -> str:
    """Markdown: for each house, GVDN-D and GVDN-A against the RBD script (from dialogs.json)."""
    runs: dict[str, list[RunRecord]] = {}
    for r in records:
        if r.method in LEARNED_DIALOG_METHODS:
            runs.setdefault(r.method, []).append(r)
    by_method = {m: contexts(runs[m]) for m in LEARNED_DIALOG_METHODS if m in runs}
    by_method = {m: c for m, c in by_method.items() if c}
    if not by_method:
        return "No run of GVDN-D or GVDN-A has a dialogs.json."
    names = {h for found in by_method.values() for h in found}
    houses = [h for h in PAPER_HOUSES if h in names] + sorted(names - set(PAPER_HOUSES))
    parts: list[str] = []
    for house in houses:
        parts += [
            f"**{house}**",
            "",
            "| method | dialogs (viewpoints × seeds) | first inform differs from the script's "
            "| policy succeeded | policy misled | script succeeded | script misled "
            "| best possible: succeeded |",
            "|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for m in by_method:
            g = greedy_rates(runs[m], house)
            if g is not None:
                rates = (
                    g.differs,
                    g.policy_success,
                    g.policy_misled,
                    g.script_success,
                    g.script_misled,
                )
                parts.append(f"| {label(m)} | {g.dialogs} | " + " | ".join(map(_pct, rates))
                             + f" | {_ceiling(g.ceiling_success)} |")  # fmt: skip
        for m, found in by_method.items():
            if found.get(house):
                parts += [
                    "",
                    f"{label(m)} against the script, by the robot's room:",
                    "",
                    context_table(found[house]),
                ]
        parts.append("")
    return "\n".join(parts[:-1])


SECTIONS: tuple[tuple[str, str, Table], ...] = (
    (
        "Dialogs that name a wrong room",
        "A dialog *misled* when the operator settled on a room that is not the robot's. "
        "Training: misled / dialogs summed over the rows of the first and the last 10 % of "
        "training (metrics.csv's `misled_dialogs_in_window`, `dialogs_in_window`), one value per "
        "seed; final: the share of viewpoints whose final greedy dialog misled or succeeded "
        "(dialogs.json), beside the RBD script's from the same viewpoints and the best dialog "
        "possible there (inform only objects the robot sees that the operator's map places in "
        "its room, docs/dialog.md §10), and how often the final dialog named an object the robot "
        "does not see there (the operator cannot check; a policy can infer an object of its room "
        "from what it sees). Each cell: mean over seeds [95 % t-interval]; — where the runs did "
        "not record it.",
        wrong_room_table,
    ),
    (
        "Dialogs per episode over training (the dialog-loop pitfall, docs/design.md §3)",
        "Dialogs per episode: in training (per evaluation window, ε-greedy acting, rule trigger "
        "for the RBD methods) and in the greedy evaluation episodes; mean over seeds. A failed "
        "dialog leaves the central state unchanged, so a policy can loop on `dialog`.",
        pitfall_table,
    ),
    (
        "Successful dialogs per evaluation window (Fig. 4)",
        "Successful dialogs in the training window before each evaluation, averaged over the "
        "first 10 % of training, around the paper's 750k frames (650k–850k, scaled for shorter "
        "runs) and the last 10 %; mean over seeds [95 % t-interval]; the peak of the smoothed "
        "seed-mean curve; the share of training dialogs that succeeded, and the same share of "
        "the dialogs a robot started at a viewpoint where it had not asked before in its episode "
        "(the RBD trigger asks only there; a learned central policy can ask again and again where "
        "dialogs fail; — for runs that did not record it).",
        successful_dialogs_table,
    ),
    (
        "What the learned dialog says that the script does not",
        "From dialogs.json: the final greedy dialog of GVDN-D / GVDN-A from every viewpoint, "
        "beside the RBD script's from the same viewpoint, pooled over seeds. Per house: how often "
        "the first `inform(...)` differs and how often each dialog succeeded or misled (mean over "
        "seeds [95 % t-interval]); then per room label (the robot's context) the most frequent "
        "first informs of each, whether they differ (no most frequent act in common), success / "
        "misled shares in that room, and the informs the policy gives there that the script "
        "never does.",
        learned_vs_script,
    ),
)


def dialogs_section(run_set: RunSet) -> str:
    """Markdown: the four dialog analyses, each with one block per condition."""
    parts = ["## Dialogs"]
    for title, intro, table in SECTIONS:
        parts += ["", f"### {title}", "", intro]
        for cond in run_set.conditions:
            parts += ["", f"#### {cond.title}", "", table(run_set.of(cond))]
    return "\n".join(parts)
