"""50 operators at once through the API: every dialog logged once, whole, and in its own line."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from gvdn.dialog.operator_log import read_log
from gvdn.web.client import OperatorClient, narrowing_operator, play

from ..conftest import requires_data
from .conftest import LiveServer

pytestmark = requires_data
SESSIONS = 50


def test_fifty_concurrent_sessions_lose_and_mix_no_log_line(live: LiveServer) -> None:
    client = OperatorClient(live.url)
    strategy = narrowing_operator(client.plan("house-I"))

    def session(i: int) -> dict:
        return play(client, "house-I", strategy, seed=i, operator=f"load-{i}")

    with ThreadPoolExecutor(SESSIONS) as pool:
        views = list(pool.map(session, range(SESSIONS)))
    assert all(v["status"] == "finished" for v in views)
    by_episode = {v["id"]: (i, v) for i, v in enumerate(views)}
    lines = read_log(live.log)
    assert len(lines) == sum(v["dialogs"] for v in views)  # none lost
    seen = set()
    for d in lines:
        rec = d.record
        i, view = by_episode[rec["episode"]]
        assert rec["operator"]["name"] == f"load-{i}" and rec["seed"] == i  # not mixed
        assert rec["turns"] == [m for m in view["messages"] if m["dialog"] == rec["dialog"]]
        outcome = view["outcome"]["dialog_results"][rec["dialog"] - 1]
        assert (rec["success"], rec["commands"]) == (outcome["success"], outcome["commands"])
        seen.add((rec["episode"], rec["dialog"]))
    assert len(seen) == len(lines)  # none twice
    assert sum(d.success for d in lines) > 0 and {d.ended_by for d in lines} >= {"room_chosen"}
