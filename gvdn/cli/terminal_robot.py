"""``gvdn operator --robot terminal``: a person at the server's terminal plays the robot.

One episode at a time (a second one is refused with 409 while one is on). At each step the
person sees what the robot knows — its viewpoint id, heading and elevation, the objects it sees
around it, whether ``forward`` leads anywhere — and types a move (``left``, ``right``, ``up``,
``down``, ``forward``, or their first letters) or ``ask`` to start a dialog; in a dialog they type
dialog acts as in ``gvdn dialog --interactive`` (a number, a name, ``inform sofa``). The
operator's commands are executed for them (paper Eq. 3). End of input ends the episode.
"""

from __future__ import annotations

import asyncio
import sys
import threading
from typing import Any, TextIO

from gvdn.cli.dialog_cmd import menu, parse_action
from gvdn.dialog.session import DialogSession
from gvdn.dialog.state import visible_categories
from gvdn.web.robots import DIALOG, MAX_STEPS, Busy, RobotGone
from gvdn.world.house import House
from gvdn.world.navigation import ACTION_NOISE, MOVE_NAMES, N_MOVES, pose_parts, transitions
from gvdn.world.perception import DEFAULT_PERCEPTION
from gvdn.world.task import Target, choose_targets

MOVE_WORDS = {
    **{m: i for i, m in enumerate(MOVE_NAMES)},
    **{m[0]: i for i, m in enumerate(MOVE_NAMES)},
}
ASK_WORDS = ("ask", "dialog", "talk", "a")


class Lines:
    """Lines typed at the terminal, read by a thread and handed to the event loop."""

    def __init__(self, inp: TextIO) -> None:
        self.inp = inp
        self.queue: asyncio.Queue[str | None] | None = None
        self._started = False

    async def get(self) -> str | None:
        """The next line (None at end of input)."""
        if self.queue is None:
            self.queue = asyncio.Queue()
            loop = asyncio.get_running_loop()
            threading.Thread(target=self._read, args=(loop, self.queue), daemon=True).start()
        return await self.queue.get()

    def _read(self, loop: asyncio.AbstractEventLoop, queue: asyncio.Queue[str | None]) -> None:
        while True:
            line = self.inp.readline()
            loop.call_soon_threadsafe(queue.put_nowait, line if line else None)
            if not line:
                return


class TerminalRobot:
    """The person at the terminal, in the server's house."""

    name = "terminal"
    house: House | None = None
    noise = ACTION_NOISE
    max_steps = MAX_STEPS
    perception = DEFAULT_PERCEPTION
    objs_by_size = False

    def __init__(self, inp: TextIO | None = None, out: TextIO | None = None) -> None:
        self.lines = Lines(inp or sys.stdin)
        self.out = out or sys.stdout
        self.busy: TerminalPlayer | None = None

    def describe(self) -> dict[str, Any]:
        """For the log."""
        return {
            "kind": "terminal",
            "name": self.name,
            "dialog": "a person at the terminal",
            "navigation": "a person at the terminal",
        }

    def targets(self, house: House) -> list[Target]:
        """The house's default targets."""
        return choose_targets(house)

    def player(self, house: House, target: Target, start_pose: int, seed: int) -> TerminalPlayer:
        """The terminal's episode, if none is on."""
        if self.busy is not None and not self.busy.over:
            raise Busy("the terminal robot is playing another episode; try again when it ends")
        self.busy = TerminalPlayer(self, house, target)
        self.say(
            f"\n=== new episode: you are the robot in {house.name}; find the {target.category}. ==="
        )
        self.say("Each step type a move (left, right, up, down, forward; or l r u d f) or 'ask'.")
        return self.busy

    def say(self, text: str) -> None:
        """Print to the terminal."""
        self.out.write(text + "\n")
        self.out.flush()


class TerminalPlayer:
    """One episode typed at the terminal."""

    def __init__(self, robot: TerminalRobot, house: House, target: Target) -> None:
        self.robot = robot
        self.house = house
        self.target = target
        self.over = False
        self.step = 0

    async def _line(self, prompt: str) -> str:
        self.robot.out.write(prompt)
        self.robot.out.flush()
        line = await self.robot.lines.get()
        if line is None:
            self.over = True
            raise RobotGone("the robot left: the terminal's input ended")
        return line.strip().lower()

    async def decide(self, pose: int) -> int:
        """A typed move or ``ask``."""
        self.step += 1
        v, h, e = pose_parts(pose)
        seen = visible_categories(self.house, v, self.robot.perception)
        ahead = (
            int(transitions(self.house).flat[pose * N_MOVES + MOVE_NAMES.index("forward")]) != pose
        )
        self.robot.say(
            f"step {self.step}: viewpoint {self.house.viewpoints[v].id}, heading {30 * h}°, "
            f"elevation {30 * (e - 1):+d}°; forward {'leads on' if ahead else 'is blocked'}; "
            "you see "
            + (", ".join(seen) if seen else "nothing annotated")
        )
        while True:
            line = await self._line("move or ask> ")
            if line in MOVE_WORDS:
                return MOVE_WORDS[line]
            if line in ASK_WORDS:
                return DIALOG
            self.robot.say("type left, right, up, down, forward (or l r u d f), or ask")

    async def say(self, session: DialogSession) -> int:
        """A typed dialog act."""
        names = session.action_names
        if session.state.turn == 0:
            self.robot.say("You talk to the operator. Your dialog acts:\n" + menu(names))
        while True:
            line = await self._line(
                f"turn {session.state.turn + 1}/{session.config.max_turns} robot> "
            )
            action = parse_action(line, names)
            if action is not None:
                return action
            self.robot.say(f"unknown dialog act {line!r}: a number 0..{len(names) - 1} or a name")

    def hear(self, event: dict[str, Any]) -> None:
        """Print what the operator said, the commands executed and the end."""
        kind = event.get("event")
        if kind == "operator":
            self.robot.say(f"Operator: {event['text']}")
        elif kind == "command":
            self.robot.say(f"(executing the operator's command: {event['command']})")
        elif kind == "finished":
            self.over = True
            o = event["outcome"]
            verdict = "success" if o["success"] else "no success"
            self.robot.say(f"=== episode over: {verdict} — {o['reason']} ({o['steps']} steps) ===")
