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
from gvdn.web.server import bind, url_of, uvicorn_config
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


def start_server(
    state: ServerState, **options: object
) -> tuple[uvicorn.Server, threading.Thread, str]:
    """Serve ``state`` on 127.0.0.1, any free port; return once it answers (``options``:
    `uvicorn_config`'s, e.g. short timeouts)."""
    sock = bind("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn_config(create_app(state), log_level="warning", **options))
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


def answer(client: httpx.Client, view: dict, **body: object) -> httpx.Response:
    """Answer the robot's act that ``view`` waits on (its turn), e.g. ``room=3`` or
    ``act="closing"``."""
    return client.post(f"/api/episodes/{view['id']}/operator", json={**body, "turn": view["turn"]})


def play_true_room(client: httpx.Client, live: LiveServer, view: dict) -> list[dict]:
    """Answer every robot act by choosing the robot's true room, until the episode ends;
    return every view seen (the last one finished)."""
    views = [view]
    while view["status"] != "finished":
        assert view["status"] == "waiting_for_operator", view["status"]
        room = live.true_room(view["id"])
        view = answer(client, view, room=room).json()
        views.append(view)
    return views


def tiny_run(method: str, out: Path) -> Path:
    """A small trained run on house-I (1000 frames): enough to load and play."""
    from gvdn.experiments.config import build_config
    from gvdn.experiments.runner import train

    from ..conftest import DATA_DIR

    config = build_config(method=method, house="house-I", frames=1000, eval_every=1000,
                          eval_episodes=10, data_dir=str(DATA_DIR))  # fmt: skip
    return train(config, out / method, tensorboard=False)


@pytest.fixture(scope="session")
def rbd_run(tmp_path_factory: pytest.TempPathFactory, house_i: House) -> Path:
    """A nav-rbd-dqn run: its RBD trigger asks on the first step."""
    return tiny_run("nav-rbd-dqn", tmp_path_factory.mktemp("runs"))


@pytest.fixture(scope="session")
def gvdn_run(tmp_path_factory: pytest.TempPathFactory, house_i: House) -> Path:
    """A gvdn-d run: learned central and dialog DQNs."""
    return tiny_run("gvdn-d", tmp_path_factory.mktemp("runs"))


@pytest.fixture(scope="session")
def nav_run(tmp_path_factory: pytest.TempPathFactory, house_i: House) -> Path:
    """A nav-dqn run: it cannot ask."""
    return tiny_run("nav-dqn", tmp_path_factory.mktemp("runs"))
