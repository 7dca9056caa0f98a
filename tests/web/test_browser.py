"""The page in a real browser (Debian's Chromium driven by Playwright): a whole episode."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from gvdn.dialog.nlg import spoken_room

from ..conftest import requires_data
from .conftest import LiveServer

pytestmark = requires_data
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-dev-shm-usage",
]
SEED = 7
"""an episode (kitchen counter) in which the rule robot, told its true room every time, asks three
times and reaches its target (40 of seeds 0-59 do)"""


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    """Headless Chromium (CI must have it: `.ci/run` installs it)."""
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run should have installed chromium")
        pytest.skip("chromium is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


def _page(browser: object, url: str) -> object:
    page = browser.new_page(viewport={"width": 1280, "height": 800})  # type: ignore[attr-defined]
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    # console errors too: a request the server refuses, or what its content security policy
    # blocks ("Refused to ..."), would show there
    page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
    page.goto(url)
    page.wait_for_selector("#plan .room")
    return page


def _wait_turn(page: object) -> str:
    """Wait for the operator's turn or the end; return the status box's class."""
    page.wait_for_function(
        "() => ['waiting', 'success', 'failure'].some(c => "
        "document.getElementById('status').classList.contains(c)) && !ui.busy"
    )
    return page.eval_on_selector("#status", "e => e.className")


def test_a_whole_episode_through_the_page(
    live: LiveServer, browser: object, tmp_path: Path
) -> None:
    page = _page(browser, f"{live.url}?seed={SEED}&target=kitchen%20counter&operator=test")
    page.keyboard.press("n")  # keyboard: a new episode
    seen_commands = []
    for _ in range(60):
        if _wait_turn(page) != "waiting":
            break
        episode_id = page.evaluate("ui.episode.id")
        server_said = live.episode(episode_id).messages[-1]
        robot_text = page.locator("#chat .robot .bubble").last.inner_text()
        assert robot_text == server_said["text"] and robot_text  # the page shows the robot's words
        act = page.locator("#chat .robot .act").last
        page.locator("#chat .robot .bubble").last.hover()
        assert act.is_visible() and act.inner_text() == f"act: {server_said['act']}"
        room = live.true_room(episode_id)
        plan_room = live.state.house.rooms[room]
        floor = live.state.house.viewpoint(plan_room.all_viewpoints[0]).floor
        while page.evaluate("ui.floor") != floor:
            page.keyboard.press("f")
        answered = page.locator("#chat .operator").count()
        page.locator(f'#plan .room[data-room="{room}"] polygon.cell').first.click()
        page.wait_for_function(
            f"() => document.querySelectorAll('#chat .operator').length > {answered}"
        )
        said = page.locator("#chat .operator .bubble").last.inner_text()
        assert said.startswith(f"I think you are {spoken_room(plan_room.name)}")
        seen_commands.append(said)
    assert _wait_turn(page) == "success"
    assert any(w in said for said in seen_commands for w in ("Turn", "Go forward", "Look"))
    outcome = page.locator("#chat .outcome")
    assert outcome.is_visible() and "reached the kitchen counter" in outcome.inner_text()
    assert (
        page.locator("#plan path.path").count() >= 1
        and page.locator("#plan .path-mark").count() >= 1
    )
    (record,) = {e.id: e for e in live.state.episodes.values()}.values()
    assert record.success and record.operator_info["client"] == "page"
    assert record.operator_info["name"] == "test"
    assert not page.errors
    shot = os.environ.get("GVDN_OPERATOR_SCREENSHOT")
    page.screenshot(path=shot or str(tmp_path / "operator.png"))


def test_the_page_works_from_the_keyboard(live: LiveServer, browser: object) -> None:
    page = _page(browser, f"{live.url}?seed=3")
    page.keyboard.press("n")
    assert _wait_turn(page) == "waiting"
    page.keyboard.press("h")  # Hello
    page.wait_for_function("() => document.querySelectorAll('#chat .operator').length === 1")
    assert _wait_turn(page) == "waiting"
    room = live.true_room(page.evaluate("ui.episode.id"))
    for _ in range(80):  # Tab reaches the room's button
        page.keyboard.press("Tab")
        if page.evaluate("document.activeElement.dataset.room") == str(room):
            break
    else:
        pytest.fail("Tab never reached the room buttons")
    page.keyboard.press("Enter")
    page.wait_for_function("() => document.querySelectorAll('#chat .operator').length === 2")
    where = spoken_room(live.state.house.rooms[room].name)
    assert (
        page.locator("#chat .operator .bubble")
        .last.inner_text()
        .startswith(f"I think you are {where}")
    )
    assert not page.errors
