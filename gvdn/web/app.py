"""The operator server: a FastAPI app with the JSON API, the robot's messages as server-sent
events, and the page (static files) that uses the same API.

Every bad request gets a 4xx answer ``{"error": "..."}`` (bad JSON or fields 400, a foreign
host or origin 403, unknown episode or house 404, an answer out of turn, stale or repeated or a
busy robot 409, a body too large 413, a body not sent as JSON 415, too many live episodes or
an operator log that cannot be written 503) and an unexpected exception a 500 of the same
shape; the server itself never stops on one. `gvdn.web.guard` says whom the server takes
requests from. `docs/operator.md` documents every route.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
from collections.abc import AsyncIterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field, StrictInt, ValidationError, model_validator
from sse_starlette.sse import EventSourceResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from gvdn.dialog.human import ANSWER_ACTS, Answer
from gvdn.dialog.operator_log import LogWriter, client_text
from gvdn.errors import GvdnError
from gvdn.web.episode import FINISHED, Episode, OutOfTurn, draw_episode
from gvdn.web.floor_plan import house_plan
from gvdn.web.guard import MAX_BODY, Guard, HostPolicy
from gvdn.web.robots import Busy, Robot
from gvdn.world.house import House

log = logging.getLogger(__name__)
STATIC = Path(__file__).with_name("static")
MAX_SEED = 2**63 - 1


@dataclass
class ServerState:
    """What the server serves and holds: its house, robots, episodes and the log."""

    house: House
    robots: dict[str, Robot]
    default_robot: str
    log_writer: LogWriter | None
    default_target: str | None = None
    step_delay: float = 0.0
    idle_timeout: float | None = 3600.0
    max_live: int = 200
    max_kept: int = 1000
    hosts: HostPolicy = field(default_factory=lambda: HostPolicy.for_bind("127.0.0.1"))
    """the names a request's Host may give (`gvdn.web.guard`)"""
    episodes: dict[str, Episode] = field(default_factory=dict)
    tasks: dict[str, asyncio.Task[None]] = field(default_factory=dict)


class NewEpisode(BaseModel):
    """``POST /api/episodes``."""

    model_config = ConfigDict(extra="forbid")
    house: str
    target: str | None = None
    seed: StrictInt | None = Field(default=None, ge=0, le=MAX_SEED)
    robot: str | None = None
    operator: str | None = Field(default=None, max_length=200)
    """who plays the operator (free text for the log, e.g. a participant id)"""


class OperatorAnswer(BaseModel):
    """``POST /api/episodes/{id}/operator``: an act or a room, not both, and the turn."""

    model_config = ConfigDict(extra="forbid")
    act: Literal["request", "not_clear", "greeting", "welcome", "closing"] | None = None
    room: StrictInt | None = None
    turn: StrictInt
    """the episode's ``turn`` this answers (the view's): a stale or repeated answer is a 409"""

    @model_validator(mode="after")
    def _one(self) -> OperatorAnswer:
        if (self.act is None) == (self.room is None):
            raise ValueError('give exactly one of "act" or "room"')
        return self


def create_app(state: ServerState) -> FastAPI:
    """The app; ``state`` is also at ``app.state.server`` (tests look at true poses there)."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        for task in list(state.tasks.values()):
            task.cancel()  # open dialogs are logged as server_stopped
        await asyncio.gather(*state.tasks.values(), return_exceptions=True)

    # no /docs: Swagger UI loads its scripts from a CDN; docs/operator.md documents the API
    app = FastAPI(title="GVDN operator", lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.server = state
    app.add_middleware(Guard, policy=state.hosts)
    _errors(app)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    @app.get("/api/info")
    async def info() -> dict[str, Any]:
        """The house, the robots (with their targets) and the defaults."""
        return {
            "houses": [state.house.name],
            "default_house": state.house.name,
            "default_robot": state.default_robot,
            "default_target": state.default_target,
            "robots": [
                {
                    **r.describe(),
                    "name": name,
                    "targets": [t.category for t in r.targets(state.house)],
                }
                for name, r in state.robots.items()
            ],
            "operator_acts": list(ANSWER_ACTS),
            "log": None if state.log_writer is None else {
                "path": str(state.log_writer.path),
                "ok": state.log_writer.error is None,
                "error": state.log_writer.error,
            },
        }  # fmt: skip

    @app.get("/api/houses/{house}/plan")
    async def plan(house: str) -> dict[str, Any]:
        """Rooms (names, outlines, categories), named objects, targets, viewpoints."""
        h = _house(state, house)
        robot = state.robots[state.default_robot]
        if "plan" not in h.cache:
            h.cache["plan"] = house_plan(h, robot.targets(h))
        return h.cache["plan"]

    @app.post("/api/episodes", status_code=201)
    async def new_episode(request: Request) -> dict[str, Any]:
        """Start an episode; answers once the robot has spoken or moved."""
        body = await _body(request, NewEpisode)
        house = _house(state, body.house)
        name = body.robot or state.default_robot
        if name not in state.robots:
            raise _Http(
                400, f"unknown robot {_short(name)}: this server offers {', '.join(state.robots)}"
            )
        writer = state.log_writer
        if writer is not None and writer.error is not None and not writer.retry():
            raise _Http(503, f"the operator log cannot be written ({state.log_writer.error}): "
                        "no new episodes until it can")  # fmt: skip
        live = sum(1 for e in state.episodes.values() if e.status != FINISHED)
        if live >= state.max_live:
            raise _Http(503, f"{live} episodes are in progress, the most this server runs at once")
        robot = state.robots[name]
        seed = body.seed if body.seed is not None else secrets.randbits(63)
        target = body.target if body.target is not None else state.default_target
        spec = draw_episode(house, robot.targets(house), target, seed)
        player = robot.player(house, spec.target, spec.start_pose, seed)
        client = "page" if request.headers.get("x-gvdn-client") == "page" else "api"
        operator = {
            "client": client,
            "name": client_text(body.operator),  # escaped and cut: the log is read in terminals
            "user_agent": client_text(request.headers.get("user-agent")),
        }
        episode_id = secrets.token_hex(6)
        episode = Episode(
            episode_id,
            spec,
            robot,
            player,
            operator,
            state.log_writer,
            step_delay=state.step_delay,
            idle_timeout=state.idle_timeout,
        )
        state.episodes[episode_id] = episode
        state.tasks[episode_id] = task = asyncio.create_task(episode.run())
        task.add_done_callback(lambda _: state.tasks.pop(episode_id, None))
        _forget_old(state)
        await _settle(episode)
        return episode.view()

    @app.get("/api/episodes/{episode_id}")
    async def get_episode(episode_id: str) -> dict[str, Any]:
        """Status, messages and, once finished, the outcome."""
        return _episode(state, episode_id).view()

    @app.post("/api/episodes/{episode_id}/operator")
    async def answer(episode_id: str, request: Request) -> dict[str, Any]:
        """The operator's answer to the robot's last act; answers once the robot has reacted."""
        episode = _episode(state, episode_id)
        body = await _body(request, OperatorAnswer)
        episode.answer(Answer(body.act, body.room), body.turn)
        await _settle(episode)
        return episode.view()

    @app.get("/api/episodes/{episode_id}/events")
    async def events(episode_id: str, request: Request) -> EventSourceResponse:
        """Server-sent events: the episode's view each time it changes, until it is finished."""
        episode = _episode(state, episode_id)

        async def stream() -> AsyncIterator[dict[str, str]]:
            while True:
                seen = episode.version
                view = episode.view()
                yield {"event": "episode", "data": json.dumps(view)}
                if view["status"] == FINISHED:
                    return
                await episode.wait_change(seen)

        return EventSourceResponse(stream(), ping=15)

    return app


# -- helpers ------------------------------------------------------------------------------------


class _Http(Exception):
    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


_Model = TypeVar("_Model", bound=BaseModel)


async def _body(request: Request, model: type[_Model]) -> _Model:
    """The request's JSON body as ``model``: 415 unless sent as ``application/json``, 413 over
    `MAX_BODY` bytes (a chunked body is read that far only), else a 400 for anything wrong."""
    kind = request.headers.get("content-type", "").partition(";")[0].strip().lower()
    if kind != "application/json":
        raise _Http(415, "send the body as JSON, with Content-Type: application/json")
    raw = bytearray()
    try:
        async for chunk in request.stream():
            raw += chunk
            if len(raw) > MAX_BODY:
                raise _Http(413, f"the request body is over {MAX_BODY} bytes")
    except ClientDisconnect:  # nobody to answer; not the server's error
        log.info("%s %s: the client hung up before its body arrived", request.method,
                 request.url.path)  # fmt: skip
        raise _Http(400, "the client hung up before its body arrived") from None
    if not raw.strip():
        raise _Http(400, "a JSON object body is required")
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise _Http(400, "the request body is not valid JSON") from None
    except ValueError:  # an integer of more than 4300 digits
        raise _Http(400, "the request body holds a number too long to read") from None
    except RecursionError:
        raise _Http(400, "the request body is nested too deeply") from None
    if not isinstance(data, dict):
        raise _Http(400, "the request body must be a JSON object")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise _Http(400, _validation_message(exc.errors())) from None


def _house(state: ServerState, name: str) -> House:
    if name not in (state.house.name, state.house.scan):
        raise _Http(404, f"house {_short(name)} is not served here (served: {state.house.name})")
    return state.house


def _episode(state: ServerState, episode_id: str) -> Episode:
    try:
        return state.episodes[episode_id]
    except KeyError:
        raise _Http(404, f"no episode {_short(episode_id)}") from None


async def _settle(episode: Episode, timeout: float = 10.0) -> None:
    """Wait until the robot waits for the operator, moves on with a delay, or is done."""
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(episode.settled.wait(), timeout)


def _forget_old(state: ServerState) -> None:
    finished = [
        k for k, e in state.episodes.items() if e.status == FINISHED and k not in state.tasks
    ]
    for k in finished[: max(0, len(finished) - state.max_kept)]:
        del state.episodes[k]


def _errors(app: FastAPI) -> None:
    """Every error as ``{"error": "one line"}``."""

    def reply(status: int, message: str) -> JSONResponse:
        return JSONResponse({"error": message}, status_code=status)

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        return reply(400, _validation_message(exc.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        message = str(exc.detail)
        if exc.status_code == 404 and message == "Not Found":
            message = f"not found: {_short(request.url.path, quote=False)}"
        return reply(exc.status_code, message)

    @app.exception_handler(_Http)
    async def known(request: Request, exc: _Http) -> JSONResponse:
        return reply(exc.status, str(exc))

    @app.exception_handler(OutOfTurn)
    async def out_of_turn(request: Request, exc: OutOfTurn) -> JSONResponse:
        return reply(409, str(exc))

    @app.exception_handler(Busy)
    async def busy(request: Request, exc: Busy) -> JSONResponse:
        return reply(409, str(exc))

    @app.exception_handler(GvdnError)
    async def bad_input(request: Request, exc: GvdnError) -> JSONResponse:
        return reply(400, str(exc))

    @app.exception_handler(Exception)
    async def bug(request: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error on %s %s", request.method, request.url.path)
        return reply(500, f"internal error: {type(exc).__name__}")


def _short(text: str, limit: int = 80, quote: bool = True) -> str:
    """A client's text in an error: quoted, at most ``limit`` characters (a 1 MB path or name
    is not echoed back)."""
    text = text if len(text) <= limit else text[: limit - 1] + "…"
    return repr(text) if quote else text


def _validation_message(errors: Sequence[Any]) -> str:
    if not errors:
        return "invalid request"
    e = errors[0]
    if e.get("type") == "json_invalid":
        return "the request body is not valid JSON"
    loc = [str(x) for x in e.get("loc", ()) if x != "body"]
    if not loc and e.get("type") == "missing":
        return "a JSON object body is required"
    where = ".".join(loc)
    message = str(e.get("msg", "invalid"))
    message = message.removeprefix("Value error, ")
    return f"{where}: {message}" if where else message
