"""Run the operator app under uvicorn on a socket bound here, so that the URL printed is real
(``--port 0`` picks a free port) and a port in use is a one-line error."""

from __future__ import annotations

import socket
from collections.abc import Callable

from gvdn.errors import ConfigError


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
    """The page's URL for a bound socket."""
    host, port = sock.getsockname()[:2]
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def serve(app: object, sock: socket.socket, on_ready: Callable[[str], None] | None = None) -> None:
    """Serve ``app`` on ``sock`` until interrupted (Ctrl-C stops it cleanly)."""
    import uvicorn

    config = uvicorn.Config(app, log_level="warning", lifespan="on", timeout_graceful_shutdown=3)  # type: ignore[arg-type]
    server = uvicorn.Server(config)
    if on_ready is not None:
        on_ready(url_of(sock))
    server.run(sockets=[sock])
