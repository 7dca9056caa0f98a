"""What the dialogs did, from metrics.csv and dialogs.json alone.

* **Wrong rooms.** A dialog is *misled* when the operator settled on a room that is not the
  robot's. In training, metrics.csv counts them per evaluation window
  (``misled_dialogs_in_window`` beside ``dialogs_in_window``); a run's rate over a part of
  training is misled / dialogs summed over its rows. At the end of a run, dialogs.json holds the
  final greedy dialog from every viewpoint (and the RBD script's from the same viewpoints); a
  run's rate there is the share of viewpoints whose dialog misled.
* **The learned policy against the script.** For each house and each room label (the robot's
  *context*), the first ``inform(...)`` of the policy's and the script's dialogs, pooled over
  viewpoints and seeds: which are most frequent, whether they differ, and what the policy
  informs in that room that the script never does.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from gvdn.errors import ConfigError
from gvdn.reporting.curves import early_span, late_span, window_ratio
from gvdn.reporting.runs import RunRecord
from gvdn.reporting.stats import Estimate, finite

DIALOG_METHODS = ("nav-rbd-dqn", "nav-rbd-a2c", "gvdn-d", "gvdn-a")
LEARNED_DIALOG_METHODS = ("gvdn-d", "gvdn-a")
NO_INFORM = "(no inform)"


def misled_rates(records: Sequence[RunRecord]) -> tuple[Estimate, Estimate]:
    """(early, late) share of training dialogs that misled, one value per seed with dialogs."""
    early, late = early_span(records), late_span(records)
    column, total = "misled_dialogs_in_window", "dialogs_in_window"
    return (
        finite([window_ratio(r, column, total, *early) for r in records]),
        finite([window_ratio(r, column, total, *late) for r in records]),
    )


def successful_shares(records: Sequence[RunRecord], first: bool = False) -> tuple[Estimate, Estimate]:
    """(early, late) share of training dialogs that succeeded; with ``first``, of the dialogs
    at a viewpoint not asked at before in the episode (the RBD trigger's rule: a central
    policy's repeated asks where dialogs fail left out)."""
    early, late = early_span(records), late_span(records)
    column, total = "successful_dialogs_in_window", "dialogs_in_window"
    if first:
        column, total = "successful_first_dialogs_in_window", "first_dialogs_in_window"
    return (
        finite([window_ratio(r, column, total, *early) for r in records]),
        finite([window_ratio(r, column, total, *late) for r in records]),
    )


@dataclass(frozen=True)
class Spoken:
    """One recorded dialog: the robot's acts and how it ended."""

    acts: tuple[str, ...]
    success: bool
    misled: bool
    unseen: bool | None = None
    """whether it named an object the robot does not see there (None: not recorded)"""

    @property
    def first_inform(self) -> str:
        """The first ``inform(...)`` act (`NO_INFORM` when the dialog has none)."""
        return next((a for a in self.acts if a.startswith("inform(")), NO_INFORM)

    @property
    def informs(self) -> list[str]:
        """Every ``inform(...)`` act, in order."""
        return [a for a in self.acts if a.startswith("inform(")]


@dataclass(frozen=True)
class Asked:
    """One viewpoint of a dialogs.json: its house, room, the policy's and the script's dialog."""

    house: str
    room: str
    policy: Spoken
    script: Spoken
    ceiling: bool | None = None
    """whether the best dialog possible succeeds there (None: dialogs.json does not say)"""


def recorded(record: RunRecord) -> list[Asked] | None:
    """Every viewpoint of the run's dialogs.json (None when it has none)."""
    data = record.dialogs()
    if data is None:
        return None
    try:
        return [
            Asked(str(h["house"]), str(v["room"]), _spoken(v["policy"]), _spoken(v["script"]),
                  bool(v["ceiling"]["success"]) if "ceiling" in v else None)
            for h in data["houses"]
            for v in h["viewpoints"]
        ]
    except (KeyError, TypeError) as e:
        raise ConfigError(f"{record.path}: dialogs.json lacks {e}") from None


def _spoken(entry: dict[str, Any]) -> Spoken:
    unseen = bool(entry["unseen"]) if "unseen" in entry else None
    return Spoken(tuple(map(str, entry["acts"])), bool(entry["success"]), bool(entry["misled"]), unseen)


@dataclass(frozen=True)
class GreedyRates:
    """Per-seed shares over viewpoints of the final greedy dialog and the script's."""

    policy_success: Estimate
    policy_misled: Estimate
    script_success: Estimate
    script_misled: Estimate
    differs: Estimate
    """share of viewpoints whose first inform differs from the script's"""
    dialogs: int
    """viewpoints × seeds"""
    ceiling_success: Estimate | None = None
    """share of viewpoints where the best dialog possible succeeds (`gvdn.dialog.ceiling`;
    None when a dialogs.json does not record it)"""
    policy_unseen: Estimate | None = None
    """share of viewpoints whose dialog named an object the robot does not see there (None
    when a dialogs.json does not record it)"""


def greedy_rates(records: Sequence[RunRecord], house: str | None = None) -> GreedyRates | None:
    """`GreedyRates` of the runs that have a dialogs.json, in one house or all (None: none has)."""
    per_run = [
        [a for a in asked if house is None or a.house == house]
        for asked in map(recorded, records)
        if asked
    ]
    per_run = [asked for asked in per_run if asked]
    if not per_run:
        return None

    def share(fn: Any) -> Estimate:
        return Estimate(tuple(sum(map(fn, asked)) / len(asked) for asked in per_run))

    return GreedyRates(
        share(lambda a: a.policy.success),
        share(lambda a: a.policy.misled),
        share(lambda a: a.script.success),
        share(lambda a: a.script.misled),
        share(lambda a: a.policy.first_inform != a.script.first_inform),
        sum(len(a) for a in per_run),
        share(lambda a: bool(a.ceiling)) if all(a.ceiling is not None for r in per_run for a in r) else None,
        share(lambda a: bool(a.policy.unseen))
        if all(a.policy.unseen is not None for r in per_run for a in r) else None,
    )


@dataclass
class Context:
    """One room label of one house: the dialogs asked there, pooled over viewpoints and seeds."""

    house: str
    room: str
    policy: list[Spoken] = field(default_factory=list)
    script: list[Spoken] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Dialogs (viewpoints × seeds)."""
        return len(self.policy)

    def top(self, side: str, k: int = 3) -> list[tuple[str, float]]:
        """The ``k`` most frequent first informs of ``policy`` or ``script`` with their shares."""
        spoken = self.policy if side == "policy" else self.script
        counts = Counter(s.first_inform for s in spoken)
        ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
        return [(act, n / len(spoken)) for act, n in ranked[:k]]

    def most_frequent(self, side: str) -> set[str]:
        """The first informs tied for most frequent."""
        ranked = self.top(side, k=10**6)
        return {act for act, s in ranked if s == ranked[0][1]} if ranked else set()

    @property
    def differs(self) -> bool:
        """Whether no most frequent first inform of the policy is one of the script's."""
        return not (self.most_frequent("policy") & self.most_frequent("script"))

    def novel(self, k: int = 3) -> list[tuple[str, int]]:
        """Informs the policy gives in this room (anywhere in a dialog) that the script never does
        here."""
        script = {a for s in self.script for a in s.informs}
        counts = Counter(a for s in self.policy for a in s.informs if a not in script)
        return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:k]

    def rate(self, side: str, what: str) -> float:
        """Share of this context's dialogs that succeeded (``success``) or misled (``misled``)."""
        spoken = self.policy if side == "policy" else self.script
        return sum(getattr(s, what) for s in spoken) / len(spoken) if spoken else math.nan


def contexts(records: Sequence[RunRecord]) -> dict[str, list[Context]]:
    """House → its contexts (most dialogs first, then by room), over every run's dialogs.json."""
    found: dict[tuple[str, str], Context] = {}
    for record in records:
        for asked in recorded(record) or []:
            c = found.setdefault((asked.house, asked.room), Context(asked.house, asked.room))
            c.policy.append(asked.policy)
            c.script.append(asked.script)
    out: dict[str, list[Context]] = {}
    for c in sorted(found.values(), key=lambda c: (-c.n, c.room)):
        out.setdefault(c.house, []).append(c)
    return out
