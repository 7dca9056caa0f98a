"""Make docs/operator.png and docs/operator-outcome.png: the page at 1280×800 in Chromium.

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python docs/make_operator_screenshots.py

Plays house-I, seed 7, target kitchen counter with the rule robot: greets, asks what it sees,
shows the robot's answer (hovered, so its act and the matching objects show), then names the
robot's true room at every turn until the episode ends and shows the outcome.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import uvicorn
from playwright.sync_api import sync_playwright

from gvdn.envs.setup import resolve_house
from gvdn.web.app import ServerState, create_app
from gvdn.web.robots import RuleRobot
from gvdn.web.server import bind, url_of
from gvdn.world.house import N_VIEWS

DOCS = Path(__file__).resolve().parent
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]  # fmt: skip


def main() -> None:
    house = resolve_house("house-I")
    state = ServerState(house, {"rule": RuleRobot()}, "rule", None, step_delay=0.0)
    sock = bind("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(create_app(state), log_level="warning"))
    threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True).start()
    while not server.started:
        time.sleep(0.02)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(f"{url_of(sock)}?seed=7&target=kitchen%20counter")
        page.wait_for_selector("#plan .room")
        page.keyboard.press("n")
        for key in ("h", "r"):
            page.wait_for_function("() => ui.episode && ui.episode.status === 'waiting_for_operator' && !ui.busy")
            page.keyboard.press(key)
        page.wait_for_function("() => ui.episode.status === 'waiting_for_operator' && !ui.busy")
        page.locator("#chat .robot .bubble").last.hover()
        time.sleep(0.3)
        page.screenshot(path=str(DOCS / "operator.png"))
        while True:
            page.wait_for_function("() => ui.episode.status !== 'robot_moving' && !ui.busy")
            if page.evaluate("ui.episode.status") == "finished":
                break
            e = state.episodes[page.evaluate("ui.episode.id")]
            room = house.viewpoints[e.pose // N_VIEWS].region
            page.locator(f'#rooms button[data-room="{room}"]').click()
            time.sleep(0.2)
        page.mouse.move(5, 795)
        time.sleep(0.3)
        page.screenshot(path=str(DOCS / "operator-outcome.png"))
        browser.close()
    server.should_exit = True


if __name__ == "__main__":
    main()
