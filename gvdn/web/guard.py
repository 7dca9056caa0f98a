"""What the operator server takes from whom: its own host names and origin, small bodies.

A page of any other site that the person's browser has open can send requests to
``127.0.0.1`` as well (and fill the live episodes or write fake dialogs into the log), and a
name an attacker controls can be made to resolve to ``127.0.0.1`` (DNS rebinding), so `Guard`
refuses, before any route runs:

* a ``Host`` that is not one of the server's names (`HostPolicy`): 403;
* an ``Origin`` (which browsers send with cross-origin requests and every ``POST``) that is
  not the server's own, ``http://`` + its ``Host``: 403;
* a ``Content-Length`` over `MAX_BODY`: 413 (the routes also stop reading a chunked body
  there).

Every answer carries `SECURITY_HEADERS` (no framing by other pages, no MIME sniffing, a
content security policy that allows the page's own files only). The routes require
``Content-Type: application/json`` on bodies, which no cross-origin page can send without the
browser asking first (a CORS preflight this server never grants). docs/operator.md, "Who may
send requests".
"""

from __future__ import annotations

import ipaddress
import json
import socket
from collections.abc import Iterable
from dataclasses import dataclass

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_BODY = 16 * 1024
"""bytes a request body may hold (the API's bodies are a few hundred)"""
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
WILDCARDS = ("0.0.0.0", "::", "")
SECURITY_HEADERS = (
    ("x-frame-options", "DENY"),
    ("x-content-type-options", "nosniff"),
    ("content-security-policy",
     "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
     "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"),
    ("referrer-policy", "no-referrer"),
    ("cross-origin-resource-policy", "same-origin"),
)  # fmt: skip


@dataclass(frozen=True)
class HostPolicy:
    """The names a request's ``Host`` may give.

    Bound to a loopback address: the loopback names. Bound to every interface (``0.0.0.0``,
    ``::``): those, the machine's host names and any IP address (a DNS name cannot rebind to
    an address literal). Bound to one other address or name: that one. ``extra`` names are
    added in every case (``gvdn operator --allow-host``: a name the machine is reached by).
    """

    names: frozenset[str]
    any_address: bool = False

    @classmethod
    def for_bind(cls, host: str, extra: Iterable[str] = ()) -> HostPolicy:
        """The policy of a server bound to ``host``."""
        host = _bare(host)
        names = {host, *(_bare(n) for n in extra)}
        wildcard = host in WILDCARDS
        if wildcard or is_loopback(host):
            names |= set(LOOPBACK_NAMES)
        if wildcard:
            names |= {socket.gethostname().lower(), socket.getfqdn().lower()}
        return cls(frozenset(names - {""}), any_address=wildcard)

    def allows(self, host_header: str) -> bool:
        """Whether a ``Host`` header value (``name[:port]``) names this server."""
        name = _bare(_hostname(host_header))
        return name in self.names or (self.any_address and _is_address(name))


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine only (``localhost``, 127.0.0.0/8, ``::1``)."""
    host = _bare(host)
    return host == "localhost" or (_is_address(host) and ipaddress.ip_address(host).is_loopback)


class Guard:
    """ASGI middleware: refuses foreign hosts and origins and oversized bodies, and adds
    `SECURITY_HEADERS` to every answer."""

    def __init__(self, app: ASGIApp, policy: HostPolicy, max_body: int = MAX_BODY) -> None:
        self.app = app
        self.policy = policy
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refusal = self.refusal(Headers(scope=scope))
        if refusal is not None:
            await _reply(send, *refusal)
            return

        async def send_secured(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [*message.get("headers", []), *_ENCODED]
            await send(message)

        await self.app(scope, receive, send_secured)

    def refusal(self, headers: Headers) -> tuple[int, str] | None:
        """(status, error) for a request this server does not take, else None."""
        host = headers.get("host")
        if not host:
            return 400, "a Host header is required"
        if not self.policy.allows(host):
            return 403, f"host {_hostname(host)!r} is not a name of this server"
        origin = headers.get("origin")
        if origin is not None and origin.lower() not in (f"http://{host}".lower(),
                                                         f"https://{host}".lower()):  # fmt: skip
            return 403, f"requests from pages of other origins ({origin}) are refused"
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > self.max_body:
            return 413, f"the request body is over {self.max_body} bytes"
        return None


_ENCODED = [(k.encode(), v.encode()) for k, v in SECURITY_HEADERS]


async def _reply(send: Send, status: int, error: str) -> None:
    body = json.dumps({"error": error}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
               (b"connection", b"close"), *_ENCODED]  # fmt: skip
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


def _hostname(host_header: str) -> str:
    """``name[:port]`` or ``[v6]:port`` → the name or address."""
    value = host_header.strip()
    if value.startswith("["):
        return value[1 : value.find("]")] if "]" in value else value
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


def _bare(host: str) -> str:
    return host.strip().strip("[]").lower().rstrip(".")


def _is_address(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True
