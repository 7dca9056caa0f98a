"""A script playing the operator through the JSON API (standard library only).

`OperatorClient` wraps the routes of docs/operator.md; `play` runs one whole episode with an
answering strategy; `narrowing_operator` is a strategy that reasons from the plan as the
simulated operator does (keep the rooms holding every object the robot named in this dialog;
choose the room when one is left). The load benchmark and tests use it; it is also the example
of how a script plays the operator.
"""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from typing import Any

Answer = dict[str, Any]
Strategy = Callable[[list[dict[str, Any]]], Answer]
"""the current dialog's messages (the robot's act last) → ``{"act": ...}`` or ``{"room": id}``"""


class ApiError(Exception):
    """A 4xx/5xx answer: ``status`` and the server's ``error`` line."""

    def __init__(self, status: int, error: str) -> None:
        super().__init__(f"HTTP {status}: {error}")
        self.status = status
        self.error = error


class OperatorClient:
    """The operator API of one server."""

    def __init__(self, url: str, timeout: float = 60.0) -> None:
        self.url = url.rstrip("/")
        self.timeout = timeout

    def request(self, method: str, path: str, body: Any = None) -> Any:
        """One request; the JSON answer, or `ApiError`."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        req.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as r:
                return json.loads(r.read())
        except urllib.error.HTTPError as exc:
            try:
                error = json.loads(exc.read()).get("error", "")
            except ValueError:
                error = ""
            raise ApiError(exc.code, error) from None

    def plan(self, house: str) -> dict[str, Any]:
        """``GET /api/houses/{house}/plan``."""
        return self.request("GET", f"/api/houses/{urllib.request.quote(house)}/plan")

    def new_episode(self, house: str, **fields: Any) -> dict[str, Any]:
        """``POST /api/episodes``."""
        return self.request("POST", "/api/episodes", {"house": house, **fields})

    def episode(self, episode_id: str) -> dict[str, Any]:
        """``GET /api/episodes/{id}``."""
        return self.request("GET", f"/api/episodes/{episode_id}")

    def answer(self, view: dict[str, Any], answer: Answer) -> dict[str, Any]:
        """``POST /api/episodes/{id}/operator``: ``answer`` to the turn the episode ``view``
        waits on (a stale view's turn gets a 409)."""
        body = {**answer, "turn": view["turn"]}
        return self.request("POST", f"/api/episodes/{view['id']}/operator", body)


def narrowing_operator(plan: dict[str, Any]) -> Strategy:
    """The simulated operator's reasoning, from the plan alone (it never sees the pose)."""
    holds = {r["id"]: set(r["categories"]) for r in plan["rooms"]}

    def answer(dialog: list[dict[str, Any]]) -> Answer:
        robot = dialog[-1]
        named = {m["frame"]["inform_slots"]["object"] for m in dialog
                 if m["speaker"] == "robot" and "object" in m["frame"]["inform_slots"]}  # fmt: skip
        left = [r for r, cats in holds.items() if named <= cats]
        kind = robot["frame"]["diaact"]
        if kind == "inform" and len(left) == 1:
            return {"room": left[0]}
        if kind == "closing":
            return {"act": "closing"}
        if kind == "greeting":
            return {"act": "greeting"}
        if kind == "thanks":
            return {"act": "welcome"}
        return {"act": "request" if left else "not_clear"}

    return answer


def play(
    client: OperatorClient,
    house: str,
    strategy: Strategy,
    *,
    max_requests: int = 2000,
    **fields: Any,
) -> dict[str, Any]:
    """One whole episode, answering every robot turn with ``strategy``; the finished view.

    The robot may be moving with a step delay: the episode is then polled until it is the
    operator's turn again.
    """
    view = client.new_episode(house, **fields)
    for _ in range(max_requests):
        if view["status"] == "finished":
            return view
        if view["status"] == "robot_moving":
            time.sleep(0.05)
            view = client.episode(view["id"])
            continue
        dialog_no = view["messages"][-1]["dialog"]
        dialog = [m for m in view["messages"] if m["dialog"] == dialog_no]
        view = client.answer(view, strategy(dialog))
    raise RuntimeError(f"episode {view['id']} did not end within {max_requests} requests")
