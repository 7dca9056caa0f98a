"""A trained run's agents on benchmark episodes: the one evaluation of runs.

``gvdn evaluate RUN --episodes FILE``, ``gvdn evaluate RUN --house r2r-val-unseen``,
`gvdn.benchmark.evaluate` / `evaluate_set` given a `Policy`, and every run's ``unseen.json``
score a run the same way: the batched hierarchy engine (`gvdn.experiments.evaluation.run_episodes`:
commands, trigger, policy, dialog, memory), greedy, each episode of a file with its own noise
seed, so an episode gives the same result alone or among 1,100, and the same as a callable
policy on ``gvdn/Navigation-v0`` reset with that seed (a test checks a method without memory
both ways). Every method plays, ``+memory`` and multi-house runs included.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gvdn.errors import ConfigError
from gvdn.experiments.evaluation import episode_records
from gvdn.world.episode_sets import EpisodeSet

if TYPE_CHECKING:
    from gvdn.experiments.policies import Policy


def evaluate_policy(policy: Policy, sets: Sequence[EpisodeSet]) -> dict[str, Any]:
    """Seed 0 … n−1 of a run's `Policy` on the episode files ``sets`` (one per house):
    ``{"episodes": [...], "summary": ..., "per_house": {scan: summary}}``, records as
    `gvdn.benchmark.evaluate`'s, each naming its house (rows seed-major)."""
    from gvdn.benchmark import EpisodeRecord, summarize

    if not sets:
        raise ConfigError("no episode file to evaluate on")
    result = policy.evaluate_on([s.scan for s in sets], episode_sets=list(sets))
    names = [s.scan for s in sets]
    house = result.house if result.house is not None else [0] * len(result.success)
    records = [{"house": names[int(h)], **r} for h, r in zip(house, episode_records(result), strict=True)]
    fields = set(EpisodeRecord.__dataclass_fields__)

    def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
        return summarize([EpisodeRecord(**{k: v for k, v in r.items() if k in fields}) for r in rows])

    per_house = {n: summary([r for r in records if r["house"] == n]) for n in names}
    return {"episodes": records, "summary": summary(records), "per_house": per_house}


def evaluate_run(policy: Policy, episodes: EpisodeSet) -> dict[str, Any]:
    """A run's `Policy` on one episode file (`evaluate_policy`)."""
    return evaluate_policy(policy, [episodes])
