"""A scripted person plays the operator of a published learned policy through the page, in
Debian's Chromium (issue 33; docs/dialog.md §11).

The person reads the plan and the robot's sentences from the page, never the robot's pose: it
clicks a room only when the objects the robot named in this dialog fit exactly one room of the
plan as drawn, and otherwise clicks "What do you see?". The published GVDN-A policy of house-II
trained against the person-like operator (`configs/person-dialog.toml`) must get at least one
dialog right and never say one sentence more than twice in a dialog.
"""

from __future__ import annotations

import collections
from collections.abc import Iterator
from pathlib import Path

import pytest

from gvdn.dialog.operator_log import LogWriter, read_log

from ..conftest import requires_data
from .conftest import start_server, stop_server
from .test_browser import _page, _wait_turn, browser  # noqa: F401  (the module's Chromium)

pytestmark = requires_data
REPO = Path(__file__).resolve().parents[2]
PUBLISHED = REPO / "docs/results/person-dialog/runs/line-of-sight_scene_person-dialog/gvdn-a__house-II__0"
EPISODES = 3
"""episodes of seeds 1000.. (the issue's first seeds): a few dialogs each"""


@pytest.fixture
def person_server(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    from gvdn.web.app import ServerState
    from gvdn.web.robots import RuleRobot
    from gvdn.web.run_robot import RunRobot

    assert (PUBLISHED / "policy.pt").is_file(), "the published person-dialog policy is missing"
    robot = RunRobot(PUBLISHED)
    log = tmp_path / "operator_log.jsonl"
    state = ServerState(robot.house, {robot.name: robot, "rule": RuleRobot()}, robot.name,
                        LogWriter(log), step_delay=0.0)  # fmt: skip
    server, thread, url = start_server(state)
    try:
        yield url, log
    finally:
        stop_server(server, thread)


def _unique_room(page: object) -> int | None:
    """The room the objects named in the current dialog single out on the plan (None if not one)."""
    return page.evaluate(  # type: ignore[attr-defined]
        """() => {
          const msgs = ui.episode.messages, d = msgs[msgs.length - 1].dialog;
          const named = new Set(msgs.filter(m => m.dialog === d && m.speaker === 'robot')
            .map(m => m.frame.inform_slots.object).filter(o => o));
          if (!named.size) return null;
          const left = ui.plan.rooms.filter(r => [...named].every(o => r.categories.includes(o)));
          return left.length === 1 ? left[0].id : null;
        }"""
    )


def test_a_scripted_person_gets_the_published_learned_dialog_right(
    person_server: tuple[str, Path], browser: object, tmp_path: Path  # noqa: F811
) -> None:
    url, log = person_server
    page = _page(browser, f"{url}?seed=1000&operator=scripted-person")
    clicks = asks = 0
    for episode in range(EPISODES):
        if episode:
            page.goto(f"{url}?seed={1000 + episode}&operator=scripted-person")  # type: ignore[attr-defined]
            page.wait_for_selector("#plan .room")  # type: ignore[attr-defined]
        page.keyboard.press("n")  # type: ignore[attr-defined]
        for _ in range(400):
            if _wait_turn(page) != "waiting":
                break
            answered = page.locator("#chat .operator").count()  # type: ignore[attr-defined]
            room = _unique_room(page)
            if room is None:
                page.keyboard.press("r")  # type: ignore[attr-defined]  # "What do you see?"
                asks += 1
            else:
                floor = page.evaluate(f"ui.plan.rooms.find(r => r.id === {room}).floors[0]")  # type: ignore[attr-defined]
                while page.evaluate("ui.floor") != floor:  # type: ignore[attr-defined]
                    page.keyboard.press("f")  # type: ignore[attr-defined]
                page.locator(f'#plan .room[data-room="{room}"] polygon.cell').first.click()  # type: ignore[attr-defined]
                clicks += 1
            page.wait_for_function(  # type: ignore[attr-defined]
                f"() => document.querySelectorAll('#chat .operator').length > {answered} || "
                "['success', 'failure'].some(c => document.getElementById('status').classList.contains(c))"
            )
    page.screenshot(path=str(tmp_path / "person.png"))  # type: ignore[attr-defined]
    assert not page.errors  # type: ignore[attr-defined]
    dialogs = [d.record for d in read_log(log)]
    assert dialogs and clicks > 0
    assert any(d["success"] for d in dialogs), [d["turns"] for d in dialogs]
    for d in dialogs:
        said = collections.Counter(t["act"] for t in d["turns"] if t.get("act"))
        assert max(said.values()) <= 2, said
