"""A real operator server (uvicorn on a free port, in a thread) and a client for the tests."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
import uvicorn

from gvdn.dialog.operator_log import LogWriter
from gvdn.web.app import ServerState, create_app
from gvdn.web.episode import Episode
from gvdn.web.robots import RuleRobot
from gvdn.web.server import bind, url_of
from gvdn.world.house import N_VIEWS, House


@dataclass
class LiveServer:
    """A running server: its URL, state (to peek at true poses) and log file."""

    url: str
    state: ServerState
    log: Path

    def episode(self, episode_id: str) -> Episode:
        """The server's episode object (the tests' only way to the robot's pose)."""
        return self.state.episodes[episode_id]

    def true_room(self, episode_id: str) -> int:
        """The room the robot is in now."""
        e = self.episode(episode_id)
        return e.house.viewpoints[e.pose // N_VIEWS].region


def start_server(state: ServerState) -> tuple[uvicorn.Server, threading.Thread, str]:
    """Serve ``state`` on 127.0.0.1, any free port; return once it answers."""
    sock = bind("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(create_app(state), log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("the operator server did not start")
        time.sleep(0.02)
    return server, thread, url_of(sock)


def stop_server(server: uvicorn.Server, thread: threading.Thread) -> None:
    """Stop and wait (open dialogs get logged as server_stopped)."""
    server.should_exit = True
    thread.join(timeout=20)


@pytest.fixture
def live(house_i: House, tmp_path: Path) -> Iterator[LiveServer]:
    """A server on house-I with the rule robot, no step delay, logging to tmp_path."""
    log = tmp_path / "operator_log.jsonl"
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", LogWriter(log), step_delay=0.0)
    server, thread, url = start_server(state)
    try:
        yield LiveServer(url, state, log)
    finally:
        stop_server(server, thread)


@pytest.fixture
def client(live: LiveServer) -> Iterator[httpx.Client]:
    """An HTTP client on the live server."""
    with httpx.Client(base_url=live.url, timeout=30) as c:
        yield c


def play_true_room(client: httpx.Client, live: LiveServer, view: dict) -> list[dict]:
    """Answer every robot act by choosing the robot's true room, until the episode ends;
    return every view seen (the last one finished)."""
    views = [view]
    while view["status"] != "finished":
        assert view["status"] == "waiting_for_operator", view["status"]
        room = live.true_room(view["id"])
        view = client.post(f"/api/episodes/{view['id']}/operator", json={"room": room}).json()
        views.append(view)
    return views
