"""Issue 30, rows 3 and 12: slow, idle and vanishing clients cost the server a bounded amount
and are answered (or dropped) with one log line, never a traceback or a 500."""

from __future__ import annotations

import logging
import socket
import time
from collections.abc import Iterator
from urllib.parse import urlsplit

import httpx
import pytest

from gvdn.dialog.operator_log import LogWriter
from gvdn.web.app import ServerState
from gvdn.web.robots import RuleRobot
from gvdn.web.server import RATE_LIMITED_LOGGERS, RateLimited

from ..conftest import requires_data
from .conftest import start_server, stop_server

pytestmark = requires_data


@pytest.fixture(autouse=True)
def _fresh_rate_limits() -> None:
    """Each test's server starts with fresh `RateLimited` filters (they are process-wide)."""
    for name in RATE_LIMITED_LOGGERS:
        logger = logging.getLogger(name)
        for f in [f for f in logger.filters if isinstance(f, RateLimited)]:
            logger.removeFilter(f)


@pytest.fixture
def server(house_i, tmp_path) -> Iterator[tuple[str, ServerState]]:
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", LogWriter(tmp_path / "log.jsonl"))
    srv, thread, url = start_server(state, header_timeout=1.0, body_timeout=1.0,
                                    max_connections=300)  # fmt: skip
    try:
        yield url, state
    finally:
        stop_server(srv, thread)


def _connect(url: str) -> socket.socket:
    parts = urlsplit(url)
    sock = socket.create_connection((parts.hostname, parts.port), timeout=10)
    return sock


def _closed_by_server(sock: socket.socket, within: float) -> bytes | None:
    """What the server sent before closing ``sock`` within ``within`` s (None: still open)."""
    sock.settimeout(within)
    data = b""
    try:
        while chunk := sock.recv(4096):
            data += chunk
    except TimeoutError:
        return None
    except ConnectionResetError:
        pass
    return data


def _headers(url: str, length: int) -> bytes:
    host = urlsplit(url).netloc
    return (f"POST /api/episodes HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {length}\r\n\r\n").encode()  # fmt: skip


def test_a_client_hanging_up_mid_body_is_not_a_500(server, caplog) -> None:
    url, _ = server
    with caplog.at_level(logging.INFO):
        sock = _connect(url)
        sock.sendall(_headers(url, 1000) + b'{"house": ')
        sock.close()
        deadline = time.monotonic() + 5
        while "hung up" not in caplog.text and time.monotonic() < deadline:
            time.sleep(0.05)
    assert "hung up" in caplog.text
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], caplog.text
    assert "Traceback" not in caplog.text


def test_half_requests_time_out_and_a_real_request_is_answered_meanwhile(server) -> None:
    url, _ = server
    half = [_connect(url) for _ in range(200)]
    try:
        for s in half:
            s.sendall(b"GET /api/inf")  # half a request line, never finished
        started = time.monotonic()
        assert httpx.get(url + "api/info", timeout=5).status_code == 200
        assert time.monotonic() - started < 2
        answers = [_closed_by_server(s, 5) for s in half]
        assert all(a is not None for a in answers)  # every one closed by the server
        assert b"408" in answers[0]
        assert time.monotonic() - started < 8
    finally:
        for s in half:
            s.close()


def test_a_trickled_body_times_out(server) -> None:
    url, _ = server
    sock = _connect(url)
    try:
        sock.sendall(_headers(url, 100))
        started = time.monotonic()
        closed = None
        for _ in range(20):  # one byte every 0.2 s: 100 bytes would take 20 s
            try:
                sock.sendall(b" ")
            except OSError:
                closed = b""
                break
            closed = _closed_by_server(sock, 0.2)
            if closed is not None:
                break
        assert closed is not None and time.monotonic() - started < 3
    finally:
        sock.close()


def test_connections_over_the_cap_are_closed_at_once(house_i, tmp_path) -> None:
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", LogWriter(tmp_path / "log.jsonl"))
    srv, thread, url = start_server(state, header_timeout=30.0, max_connections=20)
    socks = []
    try:
        socks = [_connect(url) for _ in range(30)]
        time.sleep(0.3)
        closed = [_closed_by_server(s, 0.5) for s in socks]
        refused = [c for c in closed if c is not None]
        assert len(refused) == 10 and all(b"503" in c for c in refused)
    finally:
        for s in socks:
            s.close()
        stop_server(srv, thread)


def test_one_log_line_per_kind_of_error(server, caplog) -> None:
    url, _ = server
    with caplog.at_level(logging.INFO):
        for _ in range(30):
            sock = _connect(url)
            sock.sendall(b"NOT HTTP AT ALL\r\n\r\n")
            _closed_by_server(sock, 5)
            sock.close()
    lines = [r for r in caplog.records if "Invalid HTTP request" in r.getMessage()]
    assert len(lines) == 1, caplog.text
