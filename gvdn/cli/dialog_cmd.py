"""``gvdn dialog``: play one dialog with the simulated operator and print it readably.

Two modes:

* ``gvdn dialog --house house-I --pose VIEWPOINT,H,E --target fireplace`` plays the rule-based
  dialog (RBD) from that pose and prints the transcript, the operator's commands, success and
  the believed / true room; without ``--pose`` (or ``--target``) a start is drawn at random
  (``--seed`` fixes it) and printed, and ``gvdn houses --house H --viewpoints`` lists the
  viewpoints a pose can name;
* ``gvdn dialog --train --house H --turns N --seed S [--config F] [--json]`` trains the
  config's dialog DQN on ``gvdn/Dialog-v0`` alone and plays its greedy dialog from every
  viewpoint (`gvdn.experiments.dialog_alone`): viewpoints, successes and misled dialogs, beside
  the RBD script's and the ceiling's (docs/dialog.md §10);
* ``gvdn dialog --interactive`` lets a person be the robot: a numbered menu lists the feasible
  dialog actions, each line typed (a number or a name) is one turn, the operator answers, until
  the dialog ends. ``quit`` or end of input stops cleanly. Without ``--pose``/``--target`` a
  start is drawn at random (``--seed`` fixes it). It reads plain lines from stdin, so a program
  can drive it through a pipe or a terminal.

What the robot lists (and informs, in the script) is what ``--perception`` sees
(line-of-sight by default, or annotated: REVERIE's boxes only).

Options: `gvdn.cli.parsers.dialog_args`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TextIO

import numpy as np

from gvdn.cli.common import config_overrides, print_json
from gvdn.dialog.nlg import render, render_transcript
from gvdn.dialog.rule_policy import RuleDialogPolicy
from gvdn.dialog.session import DialogResult, DialogSession, run_dialog
from gvdn.dialog.state import visible_categories
from gvdn.envs.setup import resolve_house
from gvdn.errors import ConfigError
from gvdn.experiments.config import build_config, perception_override
from gvdn.experiments.dialog_alone import train_dialog_alone
from gvdn.provenance import with_commit
from gvdn.world.house import N_ELEVATIONS, N_HEADINGS, House
from gvdn.world.navigation import pose_index, pose_parts
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target, choose_targets, draw_fixed_episode, make_target

QUIT_WORDS = ("quit", "exit", "q")
MENU_WORDS = ("menu", "help", "?")


def run(args: argparse.Namespace) -> int:
    """Play the dialog (see the module docstring)."""
    perception = make_perception(args.perception)
    house = resolve_house(args.house, args.data_dir)
    if args.train:
        return train(args, house)
    rng = np.random.default_rng(args.seed)
    targets = choose_targets(house)
    named = _named_target(house, targets, args.target)
    start = parse_pose(house, args.pose) if args.pose else None
    target, pose = draw_fixed_episode(targets, house.name, rng, named, start)
    if not args.interactive and not (args.pose and args.target):
        v, h, e = pose_parts(pose)
        how = f"seed {args.seed}" if args.seed is not None else "at random; --seed S repeats a draw"
        print(f"drawn ({how}): --target {target.category!r} --pose "
              f"{house.viewpoints[v].id},{h},{e}  (`gvdn houses --house {args.house} --viewpoints` "
              "lists the viewpoints)")
    if args.interactive:
        return interactive(house, target, pose, sys.stdin, sys.stdout, perception)
    return play(house, target, pose, sys.stdout, perception)


# -- training alone -------------------------------------------------------------------------


def train(args: argparse.Namespace, house: House) -> int:
    """``--train``: the dialog DQN on gvdn/Dialog-v0 alone, then the probe (module docstring)."""
    if args.interactive:
        raise ConfigError("--train and --interactive exclude each other")
    config = build_config(args.config, **config_overrides(
        args, seed=0 if args.seed is None else args.seed, task=perception_override(args.perception)))
    every = args.probe_every
    at = tuple(range(every, args.turns + 1, every)) if every else ()
    result = train_dialog_alone(house, config, args.turns, probe_at=at)
    if args.json:
        print_json(with_commit(result))
        return 0
    print(f"{house.name}: dialog DQN trained alone for {args.turns} turns ({result['dialogs']} dialogs), "
          f"seed {config.seed}; greedy dialog from {result['viewpoints']} viewpoints")  # fmt: skip
    for label, counts in (("learned", result), ("RBD script", result["script"])):
        print(f"  {label:<11} succeeded {counts['success']:>3}, misled {counts['misled']:>3}")
    print(f"  {'ceiling':<11} succeeded {result['ceiling']['success']:>3}, misled   0")
    for p in result.get("probes", []):
        print(f"  after {p['turns']:>7} turns: succeeded {p['success']}, misled {p['misled']}")
    return 0


# -- arguments ------------------------------------------------------------------------------


def parse_pose(house: House, text: str) -> int:
    """``VIEWPOINT,H,E`` → pose integer; the viewpoint may be a unique prefix of its id."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3 or not all(parts):
        raise ConfigError(f"--pose must be VIEWPOINT,HEADING,ELEVATION, got {text!r}")
    vp, heading, elevation = parts
    if not (heading.isdigit() and elevation.isdigit()):
        raise ConfigError(
            f"--pose heading and elevation must be whole numbers, got {heading!r}, {elevation!r}"
        )
    h, e = int(heading), int(elevation)
    if not (0 <= h < N_HEADINGS and 0 <= e < N_ELEVATIONS):
        raise ConfigError(f"--pose heading must be 0..11 and elevation 0..2, got {h}, {e}")
    return pose_index(_viewpoint(house, vp), h, e)


def _viewpoint(house: House, text: str) -> int:
    if text in house.viewpoint_index:
        return house.viewpoint_index[text]
    matches = [vp.id for vp in house.viewpoints if vp.id.startswith(text)]
    if len(matches) == 1:
        return house.viewpoint_index[matches[0]]
    if matches:
        raise ConfigError(
            f"viewpoint prefix {text!r} matches {len(matches)} viewpoints of {house.name}"
        )
    raise ConfigError(f"viewpoint {text!r} is not in {house.name}")


def _named_target(house: House, targets: list[Target], category: str | None) -> Target | None:
    if category is None:
        return None
    for t in targets:
        if t.category == category:
            return t
    try:
        return make_target(house, category)
    except ConfigError as exc:
        names = ", ".join(t.category for t in targets)
        raise ConfigError(f"--target: {exc} (default targets: {names})") from None


# -- printing -------------------------------------------------------------------------------


def describe_start(
    house: House, target: Target, pose: int, perception: Perception | str | None = None
) -> str:
    """Where the robot stands and what it sees (not its room: the operator must find that)."""
    v, h, e = pose_parts(pose)
    perception = make_perception(perception)
    seen = visible_categories(house, v, perception)
    return "\n".join(
        [
            f"{house.name}: target {target.category}",
            f"robot at viewpoint {house.viewpoints[v].id}, heading {h} ({30 * h}°), "
            f"elevation {e} ({30 * (e - 1):+d}°)",
            f"target {int(target.distance[pose])} actions away",
            f"robot sees ({perception.name}; all around, largest first): "
            + (", ".join(seen) if seen else "nothing"),
        ]
    )


def _room(house: House, room: int | None) -> str:
    if room is None:
        return "none (no single room was left)"
    return f"{house.rooms[room].name} (region {room})"


def summary(house: House, result: DialogResult) -> str:
    """Commands, success, believed and true room, turns and reward of a finished dialog."""
    verdict = "yes" if result.success else "no"
    if (
        not result.success
        and result.believed_room is not None
        and result.believed_room != result.true_room
    ):
        verdict += " (wrong room: the commands mislead)"
    return "\n".join(
        [
            f"commands:      {', '.join(result.commands) if result.commands else 'none'}",
            f"success:       {verdict}",
            f"believed room: {_room(house, result.believed_room)}",
            f"true room:     {_room(house, result.true_room)}",
            f"turns:         {result.turns}, dialog reward {result.total_reward:+g}",
        ]
    )


def play(
    house: House,
    target: Target,
    pose: int,
    out: TextIO,
    perception: Perception | str | None = None,
) -> int:
    """The rule-based dialog from a pose, printed."""
    result = run_dialog(house, target, pose, RuleDialogPolicy(), perception=perception)
    out.write(describe_start(house, target, pose, perception) + "\n\n")
    out.write(render_transcript(result.transcript) + "\n\n")
    out.write(summary(house, result) + "\n")
    return 0


# -- interactive ----------------------------------------------------------------------------


def menu(names: tuple[str, ...], line_width: int = 80) -> str:
    """The feasible dialog actions as a numbered menu."""
    width = max(len(n) for n in names) + 6
    columns = max(1, (line_width - 2) // width)
    cells = [f"{i:>2} {n}".ljust(width) for i, n in enumerate(names)]
    rows = [cells[i : i + columns] for i in range(0, len(cells), columns)]
    return "\n".join("  " + "".join(row).rstrip() for row in rows)


def parse_action(text: str, names: tuple[str, ...]) -> int | None:
    """A typed action: its number, its name, ``inform X``/``inform(X)`` or just a category."""
    text = " ".join(text.strip().split())
    if text.isdigit():
        return int(text) if int(text) < len(names) else None
    lowered = text.lower()
    for candidate in (lowered, f"inform({lowered})", _inform_words(lowered)):
        if candidate in names:
            return names.index(candidate)
    return None


def _inform_words(text: str) -> str:
    """``inform sofa`` / ``inform ( sofa )`` → ``inform(sofa)``."""
    if text.startswith("inform"):
        rest = text.removeprefix("inform").strip().removeprefix("(").removesuffix(")").strip()
        return f"inform({rest})"
    return text


def interactive(
    house: House,
    target: Target,
    pose: int,
    inp: TextIO,
    out: TextIO,
    perception: Perception | str | None = None,
) -> int:
    """A person plays the robot: one typed act per turn until the dialog ends or they quit."""
    session = DialogSession(house, target, pose, perception=perception)
    names = session.action_names
    say = _writer(out)
    say(describe_start(house, target, pose, session.perception))
    say(
        "\nYou are the robot. Each turn, type one dialog act by number or name\n"
        "('inform sofa' works too); 'menu' lists them again, 'quit' stops."
    )
    say(menu(names))
    while not session.done:
        line = _read(inp, out, f"turn {session.state.turn + 1}/{session.config.max_turns} robot> ")
        if line is None or line.strip().lower() in QUIT_WORDS:
            say("\nbye: dialog stopped before it ended")
            return 0
        if line.strip().lower() in MENU_WORDS or not line.strip():
            say(menu(names))
            continue
        action = parse_action(line, names)
        if action is None:
            say(
                f"unknown dialog act {line.strip()!r}: type a number 0..{len(names) - 1} "
                "or a name ('menu' lists them)"
            )
            continue
        session.step(action)
        for speaker, act in session.transcript[-2:]:
            say(f"{speaker.capitalize()}: {render(speaker, act)}")
    say("\ndialog over\n" + summary(house, session.result()))
    return 0


def _writer(out: TextIO) -> Callable[[str], None]:
    def say(text: str) -> None:
        out.write(text + "\n")
        out.flush()

    return say


def _read(inp: TextIO, out: TextIO, prompt: str) -> str | None:
    """One line from the user (None at end of input); the prompt is flushed first."""
    out.write(prompt)
    out.flush()
    line = inp.readline()
    if not line:
        out.write("\n")
        return None
    return line
