"""Hostile clients against `gvdn operator`: the probe of issue 19, rerunnable.

Starts ``gvdn operator --port 0 --step-delay 0`` as a user would (and a second one whose log
is ``/dev/full``), sends each bad request of the probe and prints one JSON row per case:
what was expected, what came back, whether it holds, the time taken, and for the 400 MB body
the server's memory before and after (VmRSS):

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/operator_fuzz.py

Exit status 1 if any case does not hold. ``--body-mb`` sets the big body's size (400 MB,
the probe's), ``--wildcard`` also starts a server on ``--host 0.0.0.0`` to check the URL it
prints (it listens on every interface for a second).
"""

from __future__ import annotations

import argparse
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from gvdn.dialog.operator_log import read_log
from gvdn.web.client import ApiError, OperatorClient, narrowing_operator, play

HOUSE = "house-I"
EPISODE = json.dumps({"house": HOUSE, "seed": 1})


@contextmanager
def server(log: Path, *extra: str) -> Iterator[tuple[str, subprocess.Popen]]:
    """(URL, process) of a ``gvdn operator`` logging to ``log``."""
    cmd = [sys.executable, "-m", "gvdn", "operator", "--port", "0", "--step-delay", "0",
           "--house", HOUSE, "--log", str(log), *extra]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        yield line.split()[3], proc
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def raw(url: str, request_line: str, headers: str = "", body: bytes = b"") -> tuple[int, str, str]:
    """(status, head, body) of one request sent as bytes, read until the server closes."""
    host, port = url.split("//")[1].strip("/").rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=60) as s:
        s.sendall(f"{request_line}\r\n{headers}Connection: close\r\n\r\n".encode() + body)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    head, _, rest = reply.decode("utf-8", "replace").partition("\r\n\r\n")
    return int(head.split()[1]), head, rest


def post(url: str, body: bytes, headers: str = "Content-Type: application/json\r\n",
         path: str = "/api/episodes") -> tuple[int, str, str]:  # fmt: skip
    host = url.split("//")[1].strip("/")
    return raw(url, f"POST {path} HTTP/1.1",
               f"Host: {host}\r\n{headers}Content-Length: {len(body)}\r\n", body)  # fmt: skip


def error_of(body: str) -> str:
    try:
        return str(json.loads(body).get("error"))
    except ValueError:
        return f"not JSON: {body[:60]!r}"


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def big_body(url: str, pid: int, megabytes: int) -> dict[str, Any]:
    """Announce and send a huge body; the answer should come before it is read."""
    host, port = url.split("//")[1].strip("/").rsplit(":", 1)
    before = rss_mb(pid)
    start = time.perf_counter()
    sent = 0
    reply = b""
    with socket.create_connection((host, int(port)), timeout=60) as s:
        s.sendall(f"POST /api/episodes HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: "
                  "application/json\r\n"
                  f"Content-Length: {megabytes << 20}\r\n\r\n".encode())
        chunk = b" " * (1 << 20)
        try:
            while sent < megabytes << 20:
                if select.select([s], [], [], 0)[0]:
                    break  # the server answered
                s.sendall(chunk)
                sent += len(chunk)
        except OSError:
            pass  # the server closed: it read no more
        try:
            while data := s.recv(65536):
                reply += data
        except OSError:
            pass
    seconds = time.perf_counter() - start
    status = int(reply.split()[1]) if reply.startswith(b"HTTP/") else 0
    return {"got": status, "seconds": round(seconds, 3), "sent_mb": round(sent / 2**20, 1),
            "rss_mb_before": round(before, 1), "rss_mb_after": round(rss_mb(pid), 1)}  # fmt: skip


def ten_identical_answers(url: str) -> dict[str, Any]:
    client = OperatorClient(url)
    view = client.new_episode(HOUSE, seed=1)
    codes: list[int] = []
    barrier = threading.Barrier(10)

    def send() -> None:
        barrier.wait()
        try:
            client.answer(view, {"act": "request"})
            codes.append(200)
        except ApiError as exc:
            codes.append(exc.status)

    threads = [threading.Thread(target=send) for _ in range(10)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"got": sorted(codes)}


def fill_from_another_origin(url: str, n: int = 200) -> dict[str, Any]:
    """The probe's attack: a page of another origin starting episodes until none is left."""
    statuses = [post(url, EPISODE.encode(), "Content-Type: text/plain\r\n"
                     "Origin: http://evil.example\r\n")[0] for _ in range(n)]  # fmt: skip
    live = OperatorClient(url).request("GET", "/api/info")
    ok = post(url, EPISODE.encode())[0]
    return {"got": sorted(set(statuses)), "then_a_real_client": ok, "info_answers": bool(live)}


def separators_in_the_log(url: str, log: Path) -> dict[str, Any]:
    host = url.split("//")[1].strip("/")
    body = json.dumps({"house": HOUSE, "seed": 2, "operator": "ann\u2028bob"}).encode()
    status, _, text = raw(url, "POST /api/episodes HTTP/1.1",
                          f"Host: {host}\r\nContent-Type: application/json\r\nUser-Agent: x\x85y"
                          f"\r\nContent-Length: {len(body)}\r\n", body)  # fmt: skip
    client = OperatorClient(url)
    view = json.loads(text)
    strategy = narrowing_operator(client.plan(HOUSE))
    while view["status"] != "finished":
        if view["status"] == "robot_moving":
            time.sleep(0.05)
            view = client.episode(view["id"])
            continue
        dialog = [m for m in view["messages"] if m["dialog"] == view["messages"][-1]["dialog"]]
        view = client.answer(view, strategy(dialog))
    try:
        names = {d.record["operator"]["name"] for d in read_log(log)}
        readable = "ann\\u2028bob" in names  # kept, written visibly (client_text: the separator escaped)
    except Exception as exc:
        readable = f"{type(exc).__name__}: {exc}"  # type: ignore[assignment]
    return {"got": readable, "created": status}


def full_log(tmp: Path) -> dict[str, Any]:
    log = tmp / "full.jsonl"
    log.symlink_to("/dev/full")
    with server(log) as (url, _):
        client = OperatorClient(url)
        view = play(client, HOUSE, lambda dialog: {"act": "closing"}, seed=1)
        info = client.request("GET", "/api/info")["log"]
        status = post(url, EPISODE.encode())[0]
    return {"got": {"outcome_error": bool(view["outcome"]["error"]), "info_ok": info["ok"],
                    "new_episode": status}}  # fmt: skip


def wildcard(tmp: Path) -> dict[str, Any]:
    with server(tmp / "w.jsonl", "--host", "0.0.0.0") as (url, _):
        ok = OperatorClient(url).request("GET", "/api/info") is not None
    return {"got": url.split("//")[1].rsplit(":", 1)[0], "answers": ok}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--body-mb", type=int, default=400, help="size of the big body (MB)")
    p.add_argument("--wildcard", action="store_true", help="also check --host 0.0.0.0")
    args = p.parse_args()
    rows: list[dict[str, Any]] = []

    def case(name: str, expected: Any, run: Callable[[], dict[str, Any]]) -> None:
        start = time.perf_counter()
        try:
            result = run()
        except Exception as exc:  # a case that crashes does not hold
            result = {"got": f"{type(exc).__name__}: {exc}"}
        result = {"case": name, "expected": expected, **result}
        result.setdefault("seconds", round(time.perf_counter() - start, 3))
        result["holds"] = result["got"] == expected
        rows.append(result)
        print(json.dumps(result), flush=True)

    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        log = tmp / "log.jsonl"
        with server(log) as (url, proc):
            host = url.split("//")[1].strip("/")
            evil = "Content-Type: text/plain\r\nOrigin: http://evil.example\r\n"

            def status(*a: Any, **kw: Any) -> Callable[[], dict[str, Any]]:
                def run() -> dict[str, Any]:
                    code, _, body = post(url, *a, **kw)
                    return {"got": code, "error": error_of(body)}

                return run

            def get(path: str, headers: str = "") -> Callable[[], dict[str, Any]]:
                def run() -> dict[str, Any]:
                    code, head, body = raw(url, f"GET {path} HTTP/1.1",
                                           headers or f"Host: {host}\r\n")  # fmt: skip
                    return {"got": code, "error": error_of(body) if code >= 400 else None,
                            "json": "application/json" in head.lower()}  # fmt: skip

                return run

            def headers() -> dict[str, Any]:
                _, head, _ = raw(url, "GET / HTTP/1.1", f"Host: {host}\r\n")
                names = {line.split(":")[0].lower() for line in head.splitlines()[1:]}
                want = ["x-frame-options", "content-security-policy", "x-content-type-options"]
                return {"got": [h for h in want if h in names]}

            case("1 cross-origin text/plain POST", 403, status(EPISODE.encode(), evil))
            case("1 text/plain POST without Origin", 415,
                 status(EPISODE.encode(), "Content-Type: text/plain\r\n"))  # fmt: skip
            case("1 foreign Host (DNS rebinding)", 403, get("/api/info", "Host: evil.example\r\n"))
            case("1 security headers", ["x-frame-options", "content-security-policy",
                                        "x-content-type-options"], headers)  # fmt: skip
            case("1 another origin fills the live slots", [403],
                 lambda: fill_from_another_origin(url))  # fmt: skip
            case("2 U+2028 name and 0x85 User-Agent, then read_log", True,
                 lambda: separators_in_the_log(url, log))  # fmt: skip
            case("6 a 5000-digit integer", 400,
                 status(b'{"house": "house-I", "seed": ' + b"9" * 5000 + b"}"))  # fmt: skip
            case("6 8000 nested brackets", 400, status(b"[" * 8000 + b"]" * 8000))
            case("6 100 000 nested brackets", 413, status(b"[" * 100_000))
            case(f"7 a {args.body_mb} MB body", 413,
                 lambda: big_body(url, proc.pid, args.body_mb))  # fmt: skip
            case("8 ten identical answers at once", [200] + [409] * 9,
                 lambda: ten_identical_answers(url))  # fmt: skip
            case("11 a 1 MB URL (a JSON error)", True,
                 lambda: {"got": get("/api/episodes/" + "a" * (1 << 20))()["json"]})  # fmt: skip
        case("3 the log is /dev/full", {"outcome_error": True, "info_ok": False,
                                        "new_episode": 503}, lambda: full_log(tmp))  # fmt: skip
        if args.wildcard:
            case("11 --host 0.0.0.0 prints a URL to open", "127.0.0.1", lambda: wildcard(tmp))
    held = sum(r["holds"] for r in rows)
    print(f"{held} of {len(rows)} cases hold", file=sys.stderr)
    sys.exit(0 if held == len(rows) else 1)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
