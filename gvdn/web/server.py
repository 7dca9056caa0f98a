"""Run the operator app under uvicorn on a socket bound here, so that the URL printed is real
(``--port 0`` picks a free port) and a port in use is a one-line error.

Uvicorn answers a request it cannot parse (a request line or headers over h11's 16 KiB, say a
1 MB URL) itself, in plain text; `JsonErrorsH11` makes that answer a JSON error like every
other (414 for a request line too long, 431 for headers, else 400).
"""

from __future__ import annotations

import json
import socket
import sys
from collections.abc import Callable
from http import HTTPStatus

from uvicorn.protocols.http.h11_impl import H11Protocol

from gvdn.errors import ConfigError
from gvdn.web.guard import SECURITY_HEADERS, WILDCARDS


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


class JsonErrorsH11(H11Protocol):
    """uvicorn's h11 protocol, with its answer to an unparsable request as a JSON error."""

    DRAIN_S = 5.0
    """after that answer, how long the rest of the request is read and dropped"""
    _draining = False

    def send_400_response(self, msg: str) -> None:
        """Called by uvicorn inside its ``except h11.RemoteProtocolError``."""
        import h11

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


def uvicorn_config(app: object, **options: object) -> object:
    """The uvicorn configuration the server runs with (the tests' servers too)."""
    import uvicorn

    return uvicorn.Config(app, http=JsonErrorsH11, **options)  # type: ignore[arg-type]


def serve(app: object, sock: socket.socket, on_ready: Callable[[str], None] | None = None) -> None:
    """Serve ``app`` on ``sock`` until interrupted (Ctrl-C stops it cleanly)."""
    import uvicorn

    config = uvicorn_config(app, log_level="warning", lifespan="on", timeout_graceful_shutdown=3)
    server = uvicorn.Server(config)  # type: ignore[arg-type]
    if on_ready is not None:
        on_ready(url_of(sock))
    server.run(sockets=[sock])
