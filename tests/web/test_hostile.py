"""The operator server against a hostile client: other origins and hosts, bodies that are not
JSON or too large or too deep, long URLs, repeated answers, and a log that cannot be written.

Each test is a reproduction from issue 19 ("the operator server trusts every web page").
"""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from gvdn.dialog.operator_log import LogWriter, read_log
from gvdn.web.app import ServerState
from gvdn.web.guard import MAX_BODY, HostPolicy
from gvdn.web.robots import RuleRobot
from gvdn.web.server import bind, url_of

from ..conftest import DATA_DIR, requires_data
from .conftest import LiveServer, answer, play_true_room, start_server, stop_server

pytestmark = requires_data
EPISODE = {"house": "house-I", "seed": 1}


def _port(live: LiveServer) -> int:
    return int(live.url.rstrip("/").rsplit(":", 1)[1])


# -- who may send requests ---------------------------------------------------------------------


def test_a_page_of_another_origin_cannot_start_episodes(client: httpx.Client, live) -> None:
    """``curl -H 'Content-Type: text/plain' -H 'Origin: http://evil.example' -d ...`` was 201."""
    body = json.dumps(EPISODE)
    foreign = {"Content-Type": "text/plain", "Origin": "http://evil.example"}
    evil = client.post("/api/episodes", content=body, headers=foreign)
    assert evil.status_code == 403 and "other origins" in evil.json()["error"]
    null = client.post("/api/episodes", json=EPISODE, headers={"Origin": "null"})
    assert null.status_code == 403
    plain = client.post("/api/episodes", content=body, headers={"Content-Type": "text/plain"})
    assert plain.status_code == 415 and "application/json" in plain.json()["error"]
    form = client.post("/api/episodes", data={"house": "house-I"})
    assert form.status_code == 415
    assert live.state.episodes == {}  # nothing started, nothing to log
    own = client.post("/api/episodes", json=EPISODE, headers={"Origin": live.url.rstrip("/")})
    assert own.status_code == 201  # the page's own origin


def test_a_foreign_host_is_refused_against_dns_rebinding(client: httpx.Client, live) -> None:
    port = _port(live)
    for host in (f"evil.example:{port}", "evil.example", f"192.168.1.7:{port}"):
        r = client.get("/api/info", headers={"Host": host})
        assert r.status_code == 403 and "not a name of this server" in r.json()["error"], host
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"):
        assert client.get("/api/info", headers={"Host": host}).status_code == 200, host


def test_host_policies_of_each_bind() -> None:
    loopback = HostPolicy.for_bind("127.0.0.1")
    assert loopback.allows("127.0.0.1:8765") and loopback.allows("localhost")
    assert not loopback.allows("192.168.1.7:8765") and not loopback.allows("evil.example:8765")
    anywhere = HostPolicy.for_bind("0.0.0.0")
    assert anywhere.allows("192.168.1.7:8765") and anywhere.allows("[fe80::1]:8765")
    assert anywhere.allows(f"{socket.gethostname()}:8765") and anywhere.allows("localhost")
    assert not anywhere.allows("evil.example:8765")  # a name: it could rebind
    one = HostPolicy.for_bind("192.168.1.7", ["lab-pc.local"])
    assert one.allows("192.168.1.7:80") and one.allows("LAB-PC.local:8765")
    assert not one.allows("127.0.0.1:8765")


def test_every_answer_carries_the_security_headers(client: httpx.Client, live) -> None:
    port = _port(live)
    answers = [client.get("/"), client.get("/static/app.js"), client.get("/api/info"),
               client.get("/api/nothing"), client.get("/", headers={"Host": f"evil:{port}"}),
               client.post("/api/episodes", json=EPISODE)]  # fmt: skip
    for r in answers:
        assert r.headers["x-frame-options"] == "DENY", r.url
        assert r.headers["x-content-type-options"] == "nosniff"
        csp = r.headers["content-security-policy"]
        assert "frame-ancestors 'none'" in csp and "script-src 'self'" in csp


# -- bodies -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [(b'{"house": "house-I", "seed": ' + b"9" * 5000 + b"}", 400, "number too long"),
     (b"[" * 8000 + b"]" * 8000, 400, "nested too deeply"),
     (b"[" * 100_000, 413, "over"),
     (b'{"house": "house-I", "seed": 1e400}', 400, "seed"),
     (b'{"house": "\\ud800"}', 404, "not served")],
)  # fmt: skip
def test_hostile_json_gets_a_4xx_not_a_500(client, body: bytes, status: int, words: str) -> None:
    r = client.post("/api/episodes", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == status and words in r.json()["error"], r.text


def test_bodies_over_the_limit_are_refused_unread(client: httpx.Client, live) -> None:
    big = b'{"house": "' + b"x" * (MAX_BODY + 1) + b'"}'
    r = client.post("/api/episodes", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and f"over {MAX_BODY} bytes" in r.json()["error"]

    def chunks():  # no Content-Length: chunked, read up to the limit only
        for _ in range(1000):
            yield b" " * 1024

    r = client.post("/api/episodes", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    # a 400 MB body announced: refused on its headers, before a byte of it is read
    status, head, body = _raw(live, "POST /api/episodes HTTP/1.1", "Content-Type: "
                              "application/json\r\nContent-Length: 400000000\r\n", "{")  # fmt: skip
    assert status == 413 and "over" in json.loads(body)["error"]


def _raw(live: LiveServer, request_line: str, headers: str = "", body: str = "") -> tuple:
    """(status, head, body) of one request sent as raw bytes; read until the server closes."""
    port = _port(live)
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(f"{request_line}\r\nHost: 127.0.0.1:{port}\r\n{headers}\r\n{body}".encode())
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    head, _, rest = reply.decode().partition("\r\n\r\n")
    return int(head.split()[1]), head, rest


@pytest.mark.parametrize("size", [100_000, 1_000_000])
def test_a_huge_url_gets_a_json_error(live: LiveServer, size: int) -> None:
    """A 1 MB URL got uvicorn's plain-text 400; past h11's 16 KiB limit it is a JSON 414
    (a smaller one that arrives whole reaches the routes: a 404, its path not echoed whole)."""
    status, head, body = _raw(live, f"GET /api/episodes/{'a' * size} HTTP/1.1")
    assert status in (404, 414) and "application/json" in head and "nosniff" in head
    assert len(json.loads(body)["error"]) < 200


def test_the_json_400_for_a_request_uvicorn_cannot_parse(live: LiveServer) -> None:
    status, head, body = _raw(live, "GET /api/info HTTP/1.1", "Bad Header Line\r\n")
    assert status == 400 and "application/json" in head and json.loads(body)["error"]


def test_a_slow_url_over_h11s_limit_is_a_json_414(live: LiveServer) -> None:
    """Sent in pieces, as a slow client would, a URL over h11's 16 KiB is certainly refused
    before it ends; the rest that still comes is dropped and the answer arrives whole."""
    port = _port(live)
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(b"GET /" + b"a" * 10_000)
        for _ in range(20):
            time.sleep(0.02)
            s.sendall(b"a" * 10_000)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    head, _, body = reply.decode().partition("\r\n\r\n")
    assert head.startswith("HTTP/1.1 414 ") and "application/json" in head
    assert json.loads(body) == {"error": "the request line (the URL) is too long"}


# -- answers and turns ------------------------------------------------------------------------


def test_ten_identical_answers_at_once_are_one_answer(client: httpx.Client, live) -> None:
    view = client.post("/api/episodes", json=EPISODE).json()
    assert view["status"] == "waiting_for_operator" and view["turn"] == 1
    barrier = threading.Barrier(10)
    codes: list[int] = []

    def send() -> None:
        with httpx.Client(base_url=live.url, timeout=30) as c:
            barrier.wait()
            codes.append(answer(c, view, act="request").status_code)

    threads = [threading.Thread(target=send) for _ in range(10)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [200] + [409] * 9
    e = live.episode(view["id"])
    assert [m["speaker"] for m in e.messages].count("operator") == 1  # no later turn answered
    now = client.get(f"/api/episodes/{view['id']}").json()
    assert now["turn"] == 2
    stale = answer(client, view, act="request")
    assert stale.status_code == 409 and "stale or repeated" in stale.json()["error"]
    ahead = answer(client, {**now, "turn": 3}, act="request")
    assert ahead.status_code == 409
    missing = client.post(f"/api/episodes/{view['id']}/operator", json={"act": "request"})
    assert missing.status_code == 400 and "turn" in missing.json()["error"]
    assert answer(client, now, act="request").status_code == 200


def test_an_operator_name_with_line_separators_keeps_the_log_readable(client, live) -> None:
    name = "ann\u2028bob\u0085"
    headers = {"User-Agent": "Mozilla\x85/5.0".encode("latin-1")}
    view = client.post("/api/episodes", json={**EPISODE, "operator": name}, headers=headers).json()
    play_true_room(client, live, view)
    dialogs = read_log(live.log)
    # control characters a client sends are kept visibly escaped, never raw (issue 30, row 11)
    assert dialogs and all(d.record["operator"]["name"] == "ann\\u2028bob\\x85" for d in dialogs)
    assert dialogs[0].record["operator"]["user_agent"] == "Mozilla\\x85/5.0"


def test_a_long_user_agent_is_cut_in_the_log(client, live) -> None:
    headers = {"User-Agent": "A" * 8000 + "\x1b[2J"}
    view = client.post("/api/episodes", json=EPISODE, headers=headers).json()
    play_true_room(client, live, view)
    agent = read_log(live.log)[0].record["operator"]["user_agent"]
    assert len(agent) <= 512 and agent.endswith("…") and "\x1b" not in agent


# -- the log --------------------------------------------------------------------------------------


def test_a_log_that_cannot_be_written_is_said_and_stops_new_episodes(house_i, tmp_path) -> None:
    log = tmp_path / "log.jsonl"
    log.symlink_to("/dev/full")  # every write fails: no space left on device
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", LogWriter(log))
    server, thread, url = start_server(state)
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            view = c.post("/api/episodes", json=EPISODE).json()
            assert c.get("/api/info").json()["log"]["ok"]
            e = state.episodes[view["id"]]
            room = e.house.viewpoints[e.pose // 36].region
            after = answer(c, view, room=room).json()  # ends the dialog: it cannot be logged
            assert after["status"] == "finished"
            error = after["outcome"]["error"]
            assert "dialog 1 is not written yet" in error and "cannot be written" in error
            assert after["outcome"]["reason"] == "the operator log cannot be written"
            status = c.get("/api/info").json()["log"]
            assert not status["ok"] and "No space left" in status["error"]
            refused = c.post("/api/episodes", json=EPISODE)
            assert refused.status_code == 503 and "cannot be written" in refused.json()["error"]
    finally:
        stop_server(server, thread)


class _FailingOnce(LogWriter):
    """A log whose first write fails as a full disk would, then works."""

    failures = 1

    def _write(self, line: bytes) -> None:
        if self.failures:
            self.failures -= 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        super()._write(line)


def test_one_transient_log_failure_does_not_stop_new_episodes(house_i, tmp_path) -> None:
    writer = _FailingOnce(tmp_path / "log.jsonl")
    state = ServerState(house_i, {"rule": RuleRobot()}, "rule", writer)
    server, thread, url = start_server(state)
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            view = c.post("/api/episodes", json=EPISODE).json()
            e = state.episodes[view["id"]]
            after = answer(c, view, room=e.house.viewpoints[e.pose // 36].region).json()
            assert "not written yet" in after["outcome"]["error"]
            assert not c.get("/api/info").json()["log"]["ok"]
            again = c.post("/api/episodes", json=EPISODE)  # the retry succeeds: served
            assert again.status_code == 201, again.text
            assert c.get("/api/info").json()["log"]["ok"]
    finally:
        stop_server(server, thread)
    first, second = read_log(writer.path)  # the first dialog, written by the retry
    assert first.record["episode"] == view["id"] and first.record["ended_by"] == "room_chosen"
    assert second.record["ended_by"] == "server_stopped"


# -- the command ------------------------------------------------------------------------------


def test_a_wildcard_bind_prints_a_url_a_browser_can_open(tmp_path: Path) -> None:
    sock = bind("0.0.0.0", 0)
    try:
        assert url_of(sock) == f"http://127.0.0.1:{sock.getsockname()[1]}/"
    finally:
        sock.close()
    env = {**os.environ, "GVDN_DATA_DIR": str(DATA_DIR)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gvdn", "operator", "--host", "0.0.0.0", "--port", "0", "--log",
         str(tmp_path / "log.jsonl")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("gvdn operator: open http://127.0.0.1:"), line
        url = line.split()[3]
        assert httpx.get(url + "api/info", timeout=30).status_code == 200
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    assert "every interface" in proc.stderr.read()  # type: ignore[union-attr]
