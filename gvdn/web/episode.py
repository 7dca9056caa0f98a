"""One navigation episode with a person as the operator, played as an asyncio task.

The episode follows the navigation task's rules (docs/design.md §2–3, the same functions the environments
use): a target and a start pose 1..15 actions away drawn from the episode's seed, action noise,
success on reaching a target pose, truncation after the robot's ``max_steps`` central steps
(moves, executed commands and dialogs alike). Each step the robot executes a pending operator
command (paper Eq. 3) or, if none, asks its `RobotPlayer`; a dialog activation plays a whole
dialog turn by turn against a `HumanOperator`, waiting for the person after every robot act.

Its public view (`Episode.view`, the JSON of ``GET /api/episodes/{id}``) holds the messages and
the status but never the robot's pose, the dialogs' success or the true room before the episode
is over; then ``outcome`` holds all of it and the path. Each robot act that waits for the
operator opens a new ``turn`` (a number in the view); an answer names the turn it answers, so a
stale or repeated one is refused instead of answering a later act.

Each dialog is logged when it ends. A dialog the log cannot keep (a full disk) ends its episode
with ``outcome.error`` saying so (the writer keeps it and retries it first thing next time),
and an episode does not start a dialog while the log is failing (`LogWriter.error`, after one
more `LogWriter.retry`): the person would play it for nothing.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gvdn.dialog.acts import DialogAct
from gvdn.dialog.human import Answer, HumanOperator
from gvdn.dialog.nlg import render
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.operator_log import LOG_VERSION, LogWriter
from gvdn.dialog.session import DialogSession
from gvdn.envs.commands import CommandQueues, decide
from gvdn.envs.rules import MOVED, EpisodeRules
from gvdn.errors import ConfigError, GvdnError, first_line
from gvdn.web.robots import DIALOG, Robot, RobotGone, RobotPlayer
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import MOVE_NAMES, N_MOVES, pose_parts, step_poses, transitions
from gvdn.world.task import Target, draw_fixed_episode

log = logging.getLogger(__name__)
_NO_CHOICE = np.zeros(1, dtype=np.int64)
"""the policy's action where a pending command decides (the robot is not asked then)"""

WAITING = "waiting_for_operator"
MOVING = "robot_moving"
FINISHED = "finished"


class OutOfTurn(GvdnError):
    """The operator answered while it was not their turn."""


@dataclass
class EpisodeSpec:
    """Everything that fixes an episode besides the people in it."""

    house: House
    target: Target
    start_pose: int
    seed: int


def draw_episode(house: House, targets: list[Target], target: str | None, seed: int) -> EpisodeSpec:
    """The target (the named one, else drawn) and a uniform start pose, from ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0])
    chosen = None
    if target is not None:
        matches = [t for t in targets if t.category == target]
        if not matches:
            names = ", ".join(t.category for t in targets)
            shown = repr(target if len(target) <= 80 else target[:79] + "…")
            raise ConfigError(f"unknown target {shown} in {house.name}: use one of {names}")
        chosen = matches[0]
    return EpisodeSpec(house, *draw_fixed_episode(targets, house.name, rng, chosen), seed)


def act_label(act: DialogAct) -> str:
    """A dialog act with its slots: ``inform(sofa)``, ``inform(room=kitchen, commands=[left])``."""
    if act.act == "inform" and "room" in act.inform_slots:
        commands = ", ".join(act.inform_slots.get("commands", ()))
        return f"inform(room={act.inform_slots['room']}, commands=[{commands}])"
    return act.name


def pose_json(house: House, pose: int) -> dict[str, Any]:
    """A pose as the log and the outcome spell it."""
    v, h, e = pose_parts(pose)
    vp = house.viewpoints[v]
    return {
        "viewpoint": vp.id,
        "heading": h,
        "elevation": e,
        "pose": pose,
        "floor": vp.floor,
        "room": {"id": vp.region, "name": house.rooms[vp.region].name},
    }


def _room_json(house: House, room: int | None) -> dict[str, Any] | None:
    return None if room is None else {"id": room, "name": house.rooms[room].name}


@dataclass
class DialogRecord:
    """A dialog of the episode, as it is logged."""

    number: int
    step: int
    pose: int
    started: float
    messages: list[dict[str, Any]] = field(default_factory=list)
    ended_by: str | None = None
    commands: tuple[str, ...] = ()
    believed_room: int | None = None
    success: bool = False


class Episode:
    """An episode in progress: `run` is its task, `answer` takes the person's answers."""

    def __init__(
        self,
        episode_id: str,
        spec: EpisodeSpec,
        robot: Robot,
        player: RobotPlayer,
        operator_info: dict[str, Any],
        log_writer: LogWriter | None,
        *,
        step_delay: float = 0.0,
        idle_timeout: float | None = None,
        operator_config: OperatorConfig | None = None,
    ) -> None:
        self.id = episode_id
        self.spec = spec
        self.house = spec.house
        self.target = spec.target
        self.robot = robot
        self.player = player
        self.operator_info = operator_info
        self.log_writer = log_writer
        self.step_delay = step_delay
        self.idle_timeout = idle_timeout
        # the robot's dialog says what its run was trained to say (the page's plan: the objects rule)
        self.operator_config = operator_config or OperatorConfig(
            vocabulary=getattr(robot, "vocabulary_rule", OperatorConfig().vocabulary))
        self.status = MOVING
        self.pose = spec.start_pose
        self.steps = 0
        self.messages: list[dict[str, Any]] = []
        self.dialogs: list[DialogRecord] = []
        self.path: list[dict[str, Any]] = []
        self.success = False
        self.end_reason = ""
        self.error: str | None = None
        self.turn = 0
        """robot acts so far that waited for the operator; the one waiting now, when waiting"""
        self._log_failed = False
        self.created = time.time()
        self.version = 0
        self.settled = asyncio.Event()
        self._change = asyncio.Event()
        self._answer: asyncio.Future[Answer] | None = None
        self._dialog: DialogRecord | None = None
        self._outcome: dict[str, Any] | None = None
        """the outcome, fixed once the episode is finished (`_release`)"""
        self._commands = CommandQueues(1, self.operator_config.max_commands)
        """the operator's commands still to execute (the training loop's queues, one robot)"""
        # the rules of an episode (success, the step limit) are the environments' own
        no_features = np.zeros((self.house.n_poses, 0), dtype=np.float32)
        self._rules = EpisodeRules(self.house, [spec.target], no_features, max_steps=robot.max_steps)
        self._noise_rng = np.random.default_rng(np.random.SeedSequence(spec.seed).spawn(3)[1])

    # -- what the outside sees -----------------------------------------------------------------

    def view(self) -> dict[str, Any]:
        """The public JSON: no pose and no dialog outcome before the end."""
        out: dict[str, Any] = {
            "id": self.id,
            "house": self.house.name,
            "target": self.target.category,
            "robot": self.robot.name,
            "status": self.status,
            "turn": self.turn,
            "steps": self.steps,
            "max_steps": self.robot.max_steps,
            "dialogs": len(self.dialogs),
            "messages": list(self.messages),
        }
        if self.status == FINISHED:
            out["outcome"] = self.outcome()
        return out

    def outcome(self) -> dict[str, Any]:
        """How the episode went (only shown once it is finished)."""
        if self._outcome is not None:
            return self._outcome
        house = self.house
        return {
            "success": self.success,
            "reason": self.end_reason,
            "error": self.error,
            "seed": self.spec.seed,
            "steps": self.steps,
            "nav_steps": sum(1 for s in self.path if s["action"] != "dialog"),
            "optimal_distance": int(self.target.distance[self.spec.start_pose]),
            "start": pose_json(house, self.spec.start_pose),
            "end": pose_json(house, self.pose),
            "path": [house.viewpoints[self.spec.start_pose // N_VIEWS].id]
            + [s["viewpoint"] for s in self.path],
            "steps_taken": list(self.path),
            "dialog_results": [
                {
                    "dialog": d.number,
                    "step": d.step,
                    "success": d.success,
                    "ended_by": d.ended_by,
                    "commands": list(d.commands),
                    "true_room": _room_json(house, self._room(d.pose)),
                    "believed_room": _room_json(house, d.believed_room),
                }
                for d in self.dialogs
            ],
        }

    async def wait_change(self, seen: int) -> int:
        """Wait until the view differs from version ``seen``; return the new version."""
        while self.version == seen:
            await self._change.wait()
        return self.version

    def answer(self, answer: Answer, turn: int) -> None:
        """The person's answer to the robot's act of ``turn`` (validated before it is used)."""
        if self.status != WAITING or self._answer is None or self._answer.done():
            what = "the episode is over" if self.status == FINISHED else "the robot is moving"
            raise OutOfTurn(f"it is not the operator's turn: {what}")
        if turn != self.turn:
            raise OutOfTurn(
                f"turn {turn} is not the turn waiting for an answer ({self.turn}): "
                "a stale or repeated answer"
            )
        HumanOperator(self.house, self.target, self.pose).prepare(answer)  # validates the room
        self.settled.clear()
        self._answer.set_result(answer)

    # -- the task ------------------------------------------------------------------------------

    async def run(self) -> None:
        """Play the episode to its end; log every dialog; never raise (except cancellation)."""
        try:
            await self._play()
        except _Abandoned:
            pass  # the dialog is logged; the episode ends here
        except _LogFailing:
            self.end_reason = "the operator log cannot be written"
        except RobotGone as exc:
            self.end_reason = str(exc)
            self._end_dialog("robot_left")
        except asyncio.CancelledError:
            self.end_reason = self.end_reason or "server stopped"
            self._end_dialog("server_stopped")
            raise
        except Exception as exc:  # a bug must not take the server down: end this episode only
            log.exception("episode %s failed", self.id)
            self.error = f"{type(exc).__name__}: {exc}"
            self.end_reason = "internal error"
            self._end_dialog("error")
        finally:
            self.status = FINISHED
            self._changed()
            self.settled.set()
            try:
                self.player.hear({"event": "finished", "outcome": self.outcome()})
            except Exception:  # the terminal may be gone
                log.exception("episode %s: the robot could not be told the outcome", self.id)
            self._release()

    def _release(self) -> None:
        """Keep what a finished episode shows (its transcript and outcome) and drop the rest:
        the rules, the robot's player, the queues and generators, some 300 kB an episode,
        which the server's last 1000 finished episodes would otherwise hold."""
        self._outcome = self.outcome()
        self.path = []  # in the outcome now
        self._rules = self._commands = self._noise_rng = None  # type: ignore[assignment]
        self.player = _FINISHED_PLAYER
        self._answer = self._dialog = None

    async def _play(self) -> None:
        table = transitions(self.house)
        for step in range(1, self.robot.max_steps + 1):
            self.steps = step
            if self._commands.pending[0]:  # the hierarchy's precedence: a command first
                action, source = int(decide(_NO_CHOICE, self._commands)[0][0]), "command"
                self.player.hear({"event": "command", "command": MOVE_NAMES[action]})
            else:
                action = await self._robot(self.player.decide(self.pose))
                if not 0 <= action <= DIALOG:
                    raise ValueError(f"the robot chose action {action}, not 0..{DIALOG}")
                source = "robot"
            if action == DIALOG:
                self._check_log()
                await self._play_dialog(step)
                self._check_log()
            before = self.pose
            self.pose = self._move(table, action)
            self.path.append(self._step_record(table, step, action, source, before))
            asked = action == DIALOG
            # what the robot can know of this step: its dialog's commands, not whether the
            # operator found its true room (docs/design.md §17)
            self.player.hear({"event": "moved", "before": before, "after": self.pose, "dialog": asked,
                              "commands": len(self.dialogs[-1].commands) if asked else 0,
                              "commanded": source == "command"})  # fmt: skip
            self._changed()
            _, terminated, _ = self._rules.outcome(MOVED, 0, self.pose, step)
            if terminated:
                self.success = True
                self.end_reason = f"the robot reached the {self.target.category}"
                return
            if action < N_MOVES and self.step_delay > 0:
                self.settled.set()
                await asyncio.sleep(self.step_delay)
        self.end_reason = f"{self.robot.max_steps} steps without reaching the target"

    def _move(self, table: Any, action: int) -> int:
        """The pose after one central step, with action noise (a dialog stays still): the
        simulator's one noise draw and move, `step_poses`, for one robot."""
        return step_poses(table, self.pose, action, self._noise_rng, self.robot.noise, action < N_MOVES)

    def _step_record(
        self, table: Any, step: int, action: int, source: str, before: int
    ) -> dict[str, Any]:
        """One step of the path as the outcome shows it."""
        moving = action < N_MOVES
        v, h, e = pose_parts(self.pose)
        stuck = moving and self.pose == before
        return {
            "step": step,
            "action": MOVE_NAMES[action] if moving else "dialog",
            "source": source,
            "viewpoint": self.house.viewpoints[v].id,
            "heading": h,
            "elevation": e,
            "noise": stuck and int(table.flat[before * N_MOVES + action]) != before,
        }

    async def _robot(self, decision: Any) -> int:
        """Await the robot's decision (a person at the terminal may take a while)."""
        self.status = MOVING
        self.settled.set()
        return int(await decision)

    async def _play_dialog(self, step: int) -> None:
        house, config = self.house, self.operator_config
        session = DialogSession(house, self.target, self.pose, config, perception=self.robot.perception,
                                objs_by_size=self.robot.objs_by_size)  # fmt: skip
        operator = HumanOperator(house, self.target, self.pose, config)
        session.operator = operator
        record = DialogRecord(len(self.dialogs) + 1, step, self.pose, time.time())
        self.dialogs.append(record)
        self._dialog = record
        self._changed()
        while not session.done:
            action = await self._robot(self.player.say(session))
            if not 0 <= action < len(session.actions):
                raise ValueError(
                    f"the robot chose dialog act {action}, not 0..{len(session.actions) - 1}"
                )
            self._say(record, "robot", session.actions[action])
            answer = await self._wait_for_operator()
            operator.prepare(answer)
            session.step(action)
            reply = session.transcript[-1][1]
            self._say(record, "operator", reply, answer)
            self.player.hear({"event": "operator", "text": self.messages[-1]["text"]})
        result = session.result()
        record.commands, record.believed_room, record.success = (
            result.commands,
            result.believed_room,
            result.success,
        )
        last_robot = session.transcript[-2][1].act
        if result.believed_room is not None:
            ended = "room_chosen"
        elif last_robot == "closing":
            ended = "robot_closing"
        elif session.transcript[-1][1].act == "closing":
            ended = "operator_closing"
        else:
            ended = "max_turns"
        self._commands.push(0, result.commands)
        self._end_dialog(ended)

    async def _wait_for_operator(self) -> Answer:
        self._answer = asyncio.get_running_loop().create_future()
        self.turn += 1
        self.status = WAITING
        self._changed()
        self.settled.set()
        try:
            return await asyncio.wait_for(self._answer, self.idle_timeout)
        except TimeoutError:
            self.end_reason = "abandoned: no answer from the operator"
            self._end_dialog("abandoned")
            raise _Abandoned from None
        finally:
            self._answer = None
            self.status = MOVING

    def _say(
        self, record: DialogRecord, speaker: str, act: DialogAct, answer: Answer | None = None
    ) -> None:
        message: dict[str, Any] = {
            "speaker": speaker,
            "act": act_label(act),
            "text": render(speaker, act),
            "dialog": record.number,
            "frame": _frame(act),
        }
        if answer is not None:
            message["answer"] = answer.key
        self.messages.append(message)
        record.messages.append(message)
        self._changed()

    def _end_dialog(self, ended_by: str) -> None:
        """Log the dialog in progress (if any) once."""
        record, self._dialog = self._dialog, None
        if record is None:
            return
        record.ended_by = ended_by
        if self.log_writer is not None:
            try:
                self.log_writer.append(self._log_record(record))
            except Exception as exc:  # a full disk, a bad file: said to the client, not only here
                self._log_failed = True
                self.error = (f"dialog {record.number} is not written yet: the operator log "
                              f"cannot be written ({self.log_writer.error or first_line(exc)}); "
                              "it is kept in memory and retried with the next dialog or "
                              "episode (lost only if the server stops first)")  # fmt: skip
                # one line for a failing disk; a traceback for anything else (a bug)
                log.error("episode %s: %s", self.id, self.error,
                          exc_info=not isinstance(exc, OSError))  # fmt: skip

    def _check_log(self) -> None:
        """End the episode once a dialog was lost, or before a dialog the log cannot keep."""
        writer = self.log_writer
        if not self._log_failed and writer is not None and writer.error and not writer.retry():
            self._log_failed = True
            self.error = f"the operator log cannot be written ({self.log_writer.error})"
        if self._log_failed:
            raise _LogFailing

    def _log_record(self, d: DialogRecord) -> dict[str, Any]:
        house = self.house
        return {
            "version": LOG_VERSION,
            "episode": self.id,
            "dialog": d.number,
            "step": d.step,
            "started": round(d.started, 3),
            "ended": round(time.time(), 3),
            "house": house.name,
            "scan": house.scan,
            "target": self.target.category,
            "seed": self.spec.seed,
            "true_pose": pose_json(house, d.pose),
            "true_room": _room_json(house, self._room(d.pose)),
            "turns": d.messages,
            "commands": list(d.commands),
            "believed_room": _room_json(house, d.believed_room),
            "success": d.success,
            "ended_by": d.ended_by,
            "robot": self.robot.describe(),
            "operator": self.operator_info,
        }

    def _room(self, pose: int) -> int:
        return self.house.viewpoints[pose // N_VIEWS].region

    def _changed(self) -> None:
        self.version += 1
        self._change.set()
        self._change = asyncio.Event()


class _FinishedPlayer:
    """What a finished episode holds instead of its robot's player: hears nothing."""

    def hear(self, event: dict[str, Any]) -> None:
        """Nothing to tell a robot whose episode is over."""


_FINISHED_PLAYER: Any = _FinishedPlayer()


class _Abandoned(Exception):
    """Raised inside the task when the operator stayed silent too long."""


class _LogFailing(Exception):
    """Raised inside the task when the operator log cannot keep the episode's dialogs."""


def _frame(act: DialogAct) -> dict[str, Any]:
    frame = act.as_frame()
    if "commands" in frame["inform_slots"]:
        frame["inform_slots"]["commands"] = list(frame["inform_slots"]["commands"])
    return frame
