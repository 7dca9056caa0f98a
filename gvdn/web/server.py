"""Run the operator app under uvicorn on a socket bound here, so that the URL printed is real
(``--port 0`` picks a free port) and a port in use is a one-line error.

Uvicorn answers a request it cannot parse (a request line or headers over h11's 16 KiB, say a
1 MB URL) itself, in plain text; `JsonErrorsH11` makes that answer a JSON error like every
other (414 for a request line too long, 431 for headers, else 400).

Uvicorn times out idle keep-alive connections (``timeout_keep_alive``) but not a request that
never finishes arriving, and caps nothing but concurrent requests (answering 503 only once a
request has parsed, so half-open sockets still hold their file descriptors). `JsonErrorsH11`
adds both: the request line and headers must arrive within ``header_timeout`` (408 otherwise)
and the body within ``body_timeout`` of them (the connection is closed), and a connection
beyond ``max_connections`` is answered 503 and closed at once. `RateLimited` keeps stderr to
one line per kind of message per minute, with the count of those it held back.
"""

from __future__ import annotations

import asyncio
import json
import logging
import resource
import socket
import sys
import threading
import time
from collections.abc import Callable
from http import HTTPStatus

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from gvdn.errors import ConfigError
from gvdn.web.guard import SECURITY_HEADERS, WILDCARDS

_log = logging.getLogger("gvdn.web.server")


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on (host, port)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError(
            f"cannot listen on {host}:{port} ({exc.strerror}); try another --port"
        ) from None
    sock.listen(2048)
    return sock


def url_of(sock: socket.socket) -> str:
    """The page's URL for a bound socket (on this machine's loopback for a wildcard bind:
    ``http://0.0.0.0:…`` is not an address a browser can open)."""
    host, port = sock.getsockname()[:2]
    if host in WILDCARDS:
        host = "::1" if host == "::" else "127.0.0.1"
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


HEADER_TIMEOUT = 10.0
"""seconds for a request line and headers to arrive (a browser sends them in one packet)"""
BODY_TIMEOUT = 30.0
"""seconds for a body (at most 16 KiB) to arrive once the headers have"""
MAX_CONNECTIONS = 1000
"""open connections at most; more are answered 503 and closed (each holds a file descriptor)"""


class JsonErrorsH11(H11Protocol):
    """uvicorn's h11 protocol, with its answer to an unparsable request as a JSON error, and
    header and body timeouts and a connection cap (module docstring)."""

    DRAIN_S = 5.0
    """after that answer, how long the rest of the request is read and dropped"""
    HEADER_TIMEOUT = HEADER_TIMEOUT
    BODY_TIMEOUT = BODY_TIMEOUT
    MAX_CONNECTIONS = MAX_CONNECTIONS
    _draining = False
    _timer: asyncio.TimerHandle | None = None
    _waiting_for: str = ""

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        """Refuse a connection over the cap at once; else time its first request's headers."""
        super().connection_made(transport)
        if len(self.connections) > self.MAX_CONNECTIONS:
            _log.warning("over %d connections: refusing new ones (503)", self.MAX_CONNECTIONS)
            self._raw_error(503, f"the server holds {self.MAX_CONNECTIONS} connections already")
            return
        self._arm("headers", self.HEADER_TIMEOUT)

    def connection_lost(self, exc: Exception | None) -> None:
        """uvicorn's, with our timer cancelled."""
        self._arm("", None)
        super().connection_lost(exc)

    def handle_events(self) -> None:
        """uvicorn's, then the timer of what the connection now waits for."""
        super().handle_events()
        if self._draining or self.transport.is_closing():
            return
        state = self.conn.their_state
        if state is h11.SEND_BODY:
            if self._waiting_for != "body":
                self._arm("body", self.BODY_TIMEOUT)
        elif state is h11.IDLE and self.conn.trailing_data[0]:
            if self._waiting_for != "headers":  # a next request has begun on a kept connection
                self._arm("headers", self.HEADER_TIMEOUT)
        else:
            self._arm("", None)  # a whole request, or an idle keep-alive (uvicorn's timeout)

    def _arm(self, what: str, seconds: float | None) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._waiting_for = what
        if seconds is not None:
            self._timer = self.loop.call_later(seconds, self._timed_out, what, seconds)

    def _timed_out(self, what: str, seconds: float) -> None:
        """408 for headers that never came whole; a body that never came: close (the app,
        waiting for it, sees the client gone)."""
        self._timer = None
        if self.transport.is_closing():
            return
        _log.info("a request's %s did not arrive within %g s: connection closed", what, seconds)
        if what == "headers":
            self._raw_error(408, f"the request did not arrive within {seconds:g} s")
        else:
            self.transport.close()

    def _raw_error(self, status: int, error: str) -> None:
        """A JSON error written straight to the socket (no request has parsed), then close."""
        body = json.dumps({"error": error}).encode()
        head = [f"HTTP/1.1 {status} {HTTPStatus(status).phrase}", "content-type: application/json",
                f"content-length: {len(body)}", "connection: close",
                *(f"{k}: {v}" for k, v in SECURITY_HEADERS)]  # fmt: skip
        self.transport.write(("\r\n".join(head) + "\r\n\r\n").encode() + body)
        self._draining = True
        self.transport.close()

    def send_400_response(self, msg: str) -> None:
        """Called by uvicorn inside its ``except h11.RemoteProtocolError``."""
        exc = sys.exc_info()[1]
        status, error = 400, "invalid HTTP request"
        if getattr(exc, "error_status_hint", 400) == 431:  # h11's buffer limit was hit
            if b"\n" not in self.conn.trailing_data[0]:
                status, error = 414, "the request line (the URL) is too long"
            else:
                status, error = 431, "the request headers are too long"
        body = json.dumps({"error": error}).encode()
        headers = [(b"content-type", b"application/json"), (b"connection", b"close"),
                   *((k.encode(), v.encode()) for k, v in SECURITY_HEADERS)]  # fmt: skip
        reason = HTTPStatus(status).phrase.encode()
        self.transport.write(self.conn.send(h11.Response(status_code=status, headers=headers,
                                                         reason=reason)))  # fmt: skip
        self.transport.write(self.conn.send(h11.Data(data=body)))
        self.transport.write(self.conn.send(h11.EndOfMessage()))
        # closing with the rest of a 1 MB request unread would reset the connection, and a
        # reset can destroy the answer before the client reads it: say we are done, read and
        # drop what still comes, and close when the client does (or after DRAIN_S)
        self._draining = True
        if self.transport.can_write_eof():
            self.transport.write_eof()
        self.loop.call_later(self.DRAIN_S, self.transport.close)

    def data_received(self, data: bytes) -> None:
        """Drop input after a JSON error; else uvicorn's."""
        if not self._draining:
            super().data_received(data)


def uvicorn_config(
    app: object,
    *,
    header_timeout: float = HEADER_TIMEOUT,
    body_timeout: float = BODY_TIMEOUT,
    max_connections: int = MAX_CONNECTIONS,
    **options: object,
) -> object:
    """The uvicorn configuration the server runs with (the tests' servers too): our protocol
    with these limits, and uvicorn's and asyncio's messages `RateLimited`."""
    protocol = type("LimitedH11", (JsonErrorsH11,), {"HEADER_TIMEOUT": header_timeout,
                    "BODY_TIMEOUT": body_timeout, "MAX_CONNECTIONS": max_connections})  # fmt: skip
    config = uvicorn.Config(app, http=protocol, **options)  # type: ignore[arg-type]
    rate_limit_logs()
    return config


RATE_LIMITED_LOGGERS = ("uvicorn.error", "asyncio", "gvdn.web.app", "gvdn.web.episode",
                        "gvdn.web.server")  # fmt: skip
"""the loggers a flood of bad clients can fill stderr through (a filter does not apply to
records propagated from child loggers, so each is named)"""


def rate_limit_logs() -> None:
    """Put a `RateLimited` filter on each of `RATE_LIMITED_LOGGERS` (once)."""
    for name in RATE_LIMITED_LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RateLimited) for f in logger.filters):
            logger.addFilter(RateLimited())


class RateLimited(logging.Filter):
    """Lets one record per kind (logger and message template) through per ``interval`` s;
    the next one after it says how many were held back. A record of an `OSError` (the
    accept loop's EMFILE, say) loses its traceback: the one line says what happened."""

    def __init__(self, interval: float = 60.0) -> None:
        super().__init__()
        self.interval = interval
        self._last: dict[tuple[str, object], tuple[float, int]] = {}
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        """Whether ``record`` is logged (adding the count held back since the last one)."""
        key = (record.name, record.msg)
        now = time.monotonic()
        with self._lock:
            last, held = self._last.get(key, (-float("inf"), 0))
            if now - last < self.interval:
                self._last[key] = (last, held + 1)
                return False
            self._last[key] = (now, 0)
        if held:
            record.msg = f"{record.msg} ({held} more like this in the last {now - last:.0f} s)"
        if record.exc_info and isinstance(record.exc_info[1], OSError):
            record.msg = f"{record.msg}: {record.exc_info[1]}"
            record.exc_info = None
        return True


def raise_fd_limit(wanted: int = 4 * MAX_CONNECTIONS) -> None:
    """Raise the soft limit on open files towards ``wanted`` (within the hard limit), so the
    connection cap, not EMFILE, is what a flood of connections meets (Linux's default soft
    limit is often 1024)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
    if soft != resource.RLIM_INFINITY and soft < target:
        resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))


def serve(app: object, sock: socket.socket, on_ready: Callable[[str], None] | None = None,
          **limits: float) -> None:  # fmt: skip
    """Serve ``app`` on ``sock`` until interrupted (Ctrl-C stops it cleanly); ``limits``:
    `uvicorn_config`'s ``header_timeout``, ``body_timeout``, ``max_connections``."""
    raise_fd_limit(4 * int(limits.get("max_connections", MAX_CONNECTIONS)))
    config = uvicorn_config(app, log_level="warning", lifespan="on", timeout_graceful_shutdown=3,
                            **limits)  # fmt: skip
    server = uvicorn.Server(config)  # type: ignore[arg-type]
    if on_ready is not None:
        on_ready(url_of(sock))
    server.run(sockets=[sock])
