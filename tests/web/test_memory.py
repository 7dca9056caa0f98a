"""Issue 30, row 7: a finished episode keeps its transcript and outcome, not its rules."""

from __future__ import annotations

import asyncio
import gc
import tracemalloc
from pathlib import Path

from gvdn.dialog.operator_log import LogWriter
from gvdn.web.episode import FINISHED, Episode, draw_episode
from gvdn.web.robots import RuleRobot

from ..conftest import requires_data

pytestmark = requires_data

PER_EPISODE = 50_000
"""bytes a finished episode may keep (the server keeps the last 1000: 50 MB at most)"""


def _finished_episodes(house, robot, log: LogWriter, seeds: range) -> list[Episode]:
    async def play() -> list[Episode]:
        out = []
        for seed in seeds:
            spec = draw_episode(house, robot.targets(house), None, seed)
            player = robot.player(house, spec.target, spec.start_pose, seed)
            episode = Episode(f"e{seed}", spec, robot, player, {"client": "api"}, log,
                              idle_timeout=0.001)  # abandoned at its first dialog  # fmt: skip
            await episode.run()
            out.append(episode)
        return out

    return asyncio.run(play())


def test_a_finished_episode_keeps_at_most_50_kb(house_i, tmp_path: Path) -> None:
    robot, log = RuleRobot(), LogWriter(tmp_path / "log.jsonl")
    _finished_episodes(house_i, robot, log, range(3))  # warm the house's caches
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        kept = _finished_episodes(house_i, robot, log, range(100, 140))
        gc.collect()
        per_episode = (tracemalloc.get_traced_memory()[0] - before) / len(kept)
    finally:
        tracemalloc.stop()
    assert all(e.status == FINISHED for e in kept)
    assert all(e.view()["outcome"]["reason"] for e in kept)  # the outcome is still there
    print(f"{per_episode:.0f} bytes per finished episode")
    assert per_episode <= PER_EPISODE, f"{per_episode:.0f} bytes per finished episode"
