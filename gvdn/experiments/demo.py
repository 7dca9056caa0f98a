"""One narrated episode of a trained agent and a top-down map of it (the paper's Fig. 3).

The episode is an evaluation episode (`gvdn.experiments.evaluation.run_episodes`, the one
evaluation path): one robot, the run's greedy policies and the operator, action noise on,
with a recorder that keeps every step and each dialog's transcript. The map shows viewpoints
coloured by room, one panel per floor, the unobstructed edges, the path, where dialogs
happened, the start and the target's viewpoints.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gvdn.dialog.nlg import describe_commands, render_transcript
from gvdn.dialog.session import DialogResult
from gvdn.errors import ConfigError
from gvdn.experiments.config import build_config, perception_override
from gvdn.experiments.evaluation import StepRecord, run_episodes
from gvdn.experiments.layout import run_name
from gvdn.experiments.methods import METHODS
from gvdn.experiments.runner import train
from gvdn.experiments.storage import atomic_write_bytes, atomic_write_text, figure_bytes
from gvdn.world.house import N_VIEWS, House
from gvdn.world.navigation import (
    MOVE_NAMES,
    N_MOVES,
    TransitionTable,
    elevation_deg,
    heading_deg,
    pose_parts,
    transitions,
)
from gvdn.world.perception import DEFAULT_PERCEPTION, Perception, sightings
from gvdn.world.task import Target, draw_fixed_episode

if TYPE_CHECKING:
    from gvdn.experiments.policies import Policy

log = logging.getLogger(__name__)

DEMO_METHOD = "gvdn-d"
"""trained when no run is given: the GVDN variant that learns fastest at small budgets here"""
DEMO_FRAMES = 100_000
"""about 15 s on one core of this machine"""
_ACTION_WORDS = {"left": "turn left", "right": "turn right", "up": "look up", "down": "look down",
                 "forward": "go forward", "dialog": "talk to the operator"}  # fmt: skip


@dataclass
class DemoStep:
    """One central step of the episode."""

    number: int
    action: str
    """a move name or ``dialog``"""
    source: str
    """``policy``, ``operator command`` (an executed advised action) or ``rule trigger``"""
    pose_before: int
    pose_after: int
    note: str = ""
    """``action noise: stayed still``, ``no effect: ...`` or empty"""
    dialog: DialogResult | None = None


@dataclass
class DemoEpisode:
    """A whole narrated episode."""

    house: House
    method: str
    frames_trained: int
    target: Target
    start_pose: int
    optimal_distance: int
    steps: list[DemoStep] = field(default_factory=list)
    success: bool = False
    perception: Perception = DEFAULT_PERCEPTION
    """what the robot saw (the run's perception): the narration lists it at each dialog"""

    @property
    def dialogs(self) -> list[DemoStep]:
        """The steps that were dialogs."""
        return [s for s in self.steps if s.dialog is not None]

    @property
    def cost(self) -> int:
        """Total cost: 2 per locomotive step, 1 per dialog turn (paper A.2)."""
        moves = sum(1 for s in self.steps if s.dialog is None)
        return 2 * moves + sum(s.dialog.turns for s in self.dialogs if s.dialog is not None)


def choose_episode(targets: list[Target], target: str | None, seed: int, house: str = "the house") -> tuple[int, int]:
    """(target index, start pose): the named target (or one drawn by ``seed``), a seeded start."""
    rng = np.random.default_rng(seed)
    chosen = None
    if target is not None:
        names = [t.category for t in targets]
        matches = [i for i, name in enumerate(names) if name.lower() == target.lower()]
        if target.isdigit() and int(target) < len(targets):
            matches = [int(target)]
        if not matches:
            raise ConfigError(f"unknown target {target!r}: this house's targets are {', '.join(names)}")
        chosen = targets[matches[0]]
    drawn, start = draw_fixed_episode(targets, house, rng, chosen)
    return targets.index(drawn), start


def run_episode(policy: Policy, target: str | None = None, seed: int = 0) -> DemoEpisode:
    """Play one greedy episode (noise on) of a trained run through the evaluation path
    (`gvdn.experiments.evaluation.run_episodes`), recording every step and dialog."""
    t = policy
    config = t.config
    index, start = choose_episode(t.targets, target, seed, t.house.name)
    optimal = int(t.targets[index].distance[start])
    episode = DemoEpisode(t.house, config.method, t.frames, t.targets[index], start, optimal,
                          perception=config.task.perception)  # fmt: skip
    table = transitions(t.house)

    def record(step: StepRecord) -> None:
        if not step.live[0]:
            return
        action = int(step.actions[0])
        source = ("operator command" if step.decision.commanded[0]
                  else "rule trigger" if step.decision.triggered[0] else "policy")  # fmt: skip
        before, after = int(step.poses_before[0]), int(step.poses_after[0])
        dialog = step.outcome.results.get(0) if step.outcome is not None else None
        name = "dialog" if action == N_MOVES else MOVE_NAMES[action]
        note = _move_note(table, before, after, action) if action < N_MOVES else ""
        episode.steps.append(DemoStep(step.number, name, source, before, after, note, dialog))
        if step.terminated[0] or step.truncated[0]:
            episode.success = bool(step.terminated[0])

    run_episodes(t.world, config, t.central, t.dialog_agent,
                 (np.array([index]), np.array([start])), noise_seed=seed, progress=t.progress,
                 recorder=record, vocabulary=t.vocabulary)  # fmt: skip
    return episode


SEED_SEARCH = 20
"""seeds `pick_episode` tries when none is given"""


def pick_episode(policy: Policy, target: str | None = None) -> tuple[DemoEpisode, int, str]:
    """An illustrative episode like the paper's Fig. 3: the first of seeds 0..19 that succeeds
    with a dialog, else the first that succeeds, else seed 0; with the seed and why it was chosen."""
    episodes = [run_episode(policy, target, seed) for seed in range(SEED_SEARCH)]
    for seed, e in enumerate(episodes):
        if e.success and e.dialogs:
            return e, seed, f"seed {seed}: the first of seeds 0-{SEED_SEARCH - 1} whose episode succeeds with a dialog"
    for seed, e in enumerate(episodes):
        if e.success:
            return e, seed, f"seed {seed}: no episode of seeds 0-{SEED_SEARCH - 1} succeeds with a dialog; the first that succeeds"
    return episodes[0], 0, f"seed 0: no episode of seeds 0-{SEED_SEARCH - 1} succeeds"


def _move_note(table: TransitionTable, before: int, after: int, action: int) -> str:
    expected = table.next(before, action)
    if expected == before:
        return "no effect: " + ("no viewpoint ahead" if MOVE_NAMES[action] == "forward" else "elevation at its limit")
    if after == before:
        return "action noise: the robot stayed still"
    return ""


# -- narration ---------------------------------------------------------------------------------


def plural(n: int, noun: str) -> str:
    """``1 dialog``, ``2 dialogs``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def describe_pose(house: House, pose: int) -> str:
    """``viewpoint 7 (kitchen, floor 1), heading 120°, elevation 0°`` (floors from 1, as the
    operator's page and `gvdn houses --viewpoints` number them)."""
    v, heading, elevation = pose_parts(pose)
    vp = house.viewpoints[v]
    room = house.rooms[vp.region].name
    return f"viewpoint {v} ({room}, floor {vp.floor + 1}), heading {heading_deg(heading)}°, elevation {_signed(elevation_deg(elevation))}°"


def narrate(episode: DemoEpisode) -> str:
    """The episode as text: the task, every step, each dialog's transcript, the outcome."""
    house = episode.house
    name = METHODS[episode.method].label if episode.method in METHODS else episode.method
    lines = [
        f"{name} on {house.name} (trained {episode.frames_trained:,} frames): find the {episode.target.category}.",
        f"Start: {describe_pose(house, episode.start_pose)}; {episode.optimal_distance} optimal actions from the target.",
    ]
    for s in episode.steps:
        lines += _narrate_step(house, s, episode.perception)
    moves = sum(1 for s in episode.steps if s.dialog is None)
    turns = sum(s.dialog.turns for s in episode.dialogs if s.dialog is not None)
    outcome = "Success: the robot faces the" if episode.success else "Failure: the episode ended without reaching the"
    lines.append(f"{outcome} {episode.target.category} after {plural(len(episode.steps), 'step')} ({moves} "
                 f"locomotive, {plural(len(episode.dialogs), 'dialog')} with {plural(turns, 'turn')}; total cost "
                 f"{episode.cost}).")  # fmt: skip
    return "\n".join(lines)


def _narrate_step(house: House, s: DemoStep, perception: Perception) -> list[str]:
    tag = {"policy": "", "operator command": " [executed operator command]", "rule trigger": " [rule trigger]"}[s.source]
    head = f"{s.number:2d}. {_ACTION_WORDS.get(s.action, s.action)}{tag}"
    if s.dialog is None:
        where = describe_pose(house, s.pose_after)
        return [f"{head}: {s.note + '; ' if s.note else ''}now at {where}"]
    d = s.dialog
    turns = plural(d.turns, "turn")
    if d.success:
        result = f"dialog succeeded in {turns}: {describe_commands(d.commands)}"
    elif d.commands:
        result = (f"dialog failed in {turns}: the operator placed the robot in the wrong room and said: "
                  f"{describe_commands(d.commands)}")  # fmt: skip
    else:
        result = f"dialog failed in {turns}: no commands"
    transcript = ["      " + line for line in render_transcript(d.transcript).splitlines()]
    seen = sightings(house, perception).visible_categories[s.pose_before // N_VIEWS]
    sees = f"      (the robot sees, {perception.name}, largest first: {', '.join(seen) or 'nothing'})"
    return [f"{head}: {result}", sees, *transcript]


# -- the map -----------------------------------------------------------------------------------


def room_labels(house: House) -> dict[int, str]:
    """Room id → legend label (duplicated names get their room id)."""
    names = [r.name for r in house.rooms]
    return {r.id: (f"{r.name} (room {r.id})" if names.count(r.name) > 1 else r.name) for r in house.rooms}


def plot_map(episode: DemoEpisode) -> Figure:
    """Top-down map: floors side by side, rooms coloured, edges, path, dialogs, start, target."""
    house = episode.house
    floors = sorted({vp.floor for vp in house.viewpoints})
    fig = Figure(figsize=(6.0 * len(floors), 6.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(floors), squeeze=False)[0])
    rooms = sorted({vp.region for vp in house.viewpoints})
    palette = list(colormaps["tab10"].colors) + list(colormaps["tab20"].colors[1::2])  # strong, then light
    colors = {r: palette[i % len(palette)] for i, r in enumerate(rooms)}
    xy = np.array([vp.position[:2] for vp in house.viewpoints])
    path = [episode.start_pose // N_VIEWS] + [s.pose_after // N_VIEWS for s in episode.steps]
    targets = sorted({int(p) // N_VIEWS for p in episode.target.poses})
    for ax, floor in zip(axes, floors, strict=True):
        on = [i for i, vp in enumerate(house.viewpoints) if vp.floor == floor]
        _draw_edges(ax, house, xy, floor)
        ax.scatter(xy[on, 0], xy[on, 1], s=70, c=[colors[house.viewpoints[i].region] for i in on],
                   edgecolors="black", linewidths=0.5, zorder=3)  # fmt: skip
        _draw_path(ax, house, xy, path, floor)
        _draw_markers(ax, house, xy, episode, targets, floor)
        ax.set_title(f"floor {floor + 1}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.2)
    labels = room_labels(house)
    handles = [Line2D([], [], marker="o", linestyle="", markersize=8, markerfacecolor=colors[r],
                      markeredgecolor="black", label=labels[r]) for r in rooms]  # fmt: skip
    handles += _marker_handles()
    fig.legend(handles=handles, loc="outside lower center", ncol=min(6, len(handles)), frameon=False, fontsize="small")
    name = METHODS[episode.method].label if episode.method in METHODS else episode.method
    outcome = "reached" if episode.success else "did not reach"
    fig.suptitle(f"{house.name}: {name} {outcome} the {episode.target.category} in {plural(len(episode.steps), 'step')} "
                 f"({plural(len(episode.dialogs), 'dialog')}, total cost {episode.cost})")  # fmt: skip
    return fig


def _draw_edges(ax: Axes, house: House, xy: np.ndarray, floor: int) -> None:
    index = house.viewpoint_index
    for i, vp in enumerate(house.viewpoints):
        if vp.floor != floor:
            continue
        for nb in vp.neighbors:
            j = index[nb]
            other = house.viewpoints[j]
            if other.floor == floor and j > i:
                ax.plot(xy[[i, j], 0], xy[[i, j], 1], color="#bbbbbb", linewidth=0.8, zorder=1)
            elif other.floor != floor:  # stairs: the edge leaves this panel
                ax.scatter(xy[i, 0], xy[i, 1], marker="^", s=140, facecolors="none", edgecolors="#7f3fbf",
                           linewidths=1.2, zorder=2)  # fmt: skip


def _draw_path(ax: Axes, house: House, xy: np.ndarray, path: list[int], floor: int) -> None:
    for a, b in zip(path, path[1:], strict=False):
        if a == b or house.viewpoints[a].floor != floor or house.viewpoints[b].floor != floor:
            continue
        ax.annotate("", xy=xy[b], xytext=xy[a], zorder=4,
                    arrowprops={"arrowstyle": "-|>", "color": "black", "linewidth": 1.8,
                                "shrinkA": 6, "shrinkB": 6})  # fmt: skip


def _draw_markers(ax: Axes, house: House, xy: np.ndarray, episode: DemoEpisode, targets: list[int], floor: int) -> None:
    start = episode.start_pose // N_VIEWS
    if house.viewpoints[start].floor == floor:
        ax.scatter(xy[start, 0], xy[start, 1], marker="o", s=340, facecolors="none", edgecolors="black", linewidths=2.5, zorder=5)
    for t in targets:
        if house.viewpoints[t].floor == floor:
            ax.scatter(xy[t, 0], xy[t, 1], marker="*", s=560, color="#ffd700", edgecolors="black", linewidths=0.8, zorder=2.5)
    at: dict[int, list[tuple[int, bool]]] = {}  # viewpoint -> (step, success) of its dialogs
    for s in episode.dialogs:
        v = s.pose_before // N_VIEWS
        if house.viewpoints[v].floor == floor and s.dialog is not None:
            at.setdefault(v, []).append((s.number, bool(s.dialog.success)))
    placed: list[tuple[np.ndarray, int]] = []
    for v, dialogs in sorted(at.items(), key=lambda item: item[1][0][0]):
        color = "#1f77b4" if dialogs[-1][1] else "#ff7f0e"
        for _, ok in dialogs:
            edge = "#1f77b4" if ok else "#ff7f0e"
            ax.scatter(xy[v, 0], xy[v, 1], marker="s", s=200, facecolors="none", edgecolors=edge, linewidths=2, zorder=5)
        steps = [str(n) for n, _ in dialogs]
        text = f"dialog{'s' if len(steps) > 1 else ''} at step{'s' if len(steps) > 1 else ''} {', '.join(steps)}"
        slot = _label_slot(xy[v], placed, np.ptp(xy, axis=0))
        placed.append((xy[v], slot))
        dx, dy, ha, va = LABEL_SLOTS[slot]
        ax.annotate(text, xy[v], xytext=(dx, dy), textcoords="offset points", ha=ha, va=va,
                    fontsize="small", color=color, zorder=7,
                    bbox={"facecolor": "white", "alpha": 0.75, "edgecolor": "none", "pad": 1})  # fmt: skip


LABEL_SLOTS = ((8, 8, "left", "bottom"), (8, -8, "left", "top"), (-8, 8, "right", "bottom"), (-8, -8, "right", "top"))
"""where a dialog label may go around its viewpoint: above right, below right, above left, below left"""
LABEL_BOX = (0.35, 0.08)
"""the room a label takes, as a fraction of the house's extent in x and y: the labels of
viewpoints nearer than this take different slots, so that they do not overlap"""


def _label_slot(point: np.ndarray, placed: list[tuple[np.ndarray, int]], extent: np.ndarray) -> int:
    """The first slot that no label already placed within `LABEL_BOX` of ``point`` uses."""
    box = np.asarray(LABEL_BOX) * np.maximum(extent, 1.0)
    near = {slot for p, slot in placed if bool(np.all(np.abs(p - point) < box))}
    return next((s for s in range(len(LABEL_SLOTS)) if s not in near), len(placed) % len(LABEL_SLOTS))


def _marker_handles() -> list[Line2D]:
    def h(**kw: Any) -> Line2D:
        return Line2D([], [], linestyle="", **kw)

    return [
        Line2D([], [], color="#bbbbbb", linewidth=0.8, label="unobstructed edge"),
        Line2D([], [], color="black", linewidth=1.8, marker=">", label="path taken"),
        h(marker="o", markersize=14, markerfacecolor="none", markeredgecolor="black", markeredgewidth=2.5, label="start"),
        h(marker="*", markersize=17, color="#ffd700", markeredgecolor="black", label="target's viewpoints"),
        h(marker="s", markersize=11, markerfacecolor="none", markeredgecolor="#1f77b4", markeredgewidth=2, label="dialog (succeeded)"),
        h(marker="s", markersize=11, markerfacecolor="none", markeredgecolor="#ff7f0e", markeredgewidth=2, label="dialog (failed)"),
        h(marker="^", markersize=10, markerfacecolor="none", markeredgecolor="#7f3fbf", label="stairs to another floor"),
    ]


# -- putting it together -----------------------------------------------------------------------


def train_demo_run(house: str, out: str | Path, *, method: str = DEMO_METHOD, frames: int = DEMO_FRAMES,
                   data_dir: str | None = None, perception: str | None = None) -> Path:  # fmt: skip
    """Train (or reuse) a small run for the demo into ``out/<method>__<house>__0``
    (``__annotated`` appended under annotated perception, so the two never share a directory)."""
    if METHODS.get(method) is None:
        raise ConfigError(f"unknown method {method!r}: use {', '.join(METHODS)}")
    config = build_config(method=method, house=house, frames=frames, data_dir=data_dir,
                          task=perception_override(perception))  # fmt: skip
    mode = config.task.perception.mode
    suffix = "" if mode == "line-of-sight" else f"__{mode}"
    return train(config, Path(out) / (run_name(method, house, 0) + suffix))


def demo_name(episode: DemoEpisode, seed: int) -> str:
    """A file stem naming the house, target and seed."""
    target = episode.target.category.replace(" ", "-").replace("/", "-")
    return f"demo_{episode.house.name}_{target}_seed{seed}"


def save_demo(episode: DemoEpisode, out: str | Path, seed: int) -> tuple[Path, Path]:
    """Write the map (PNG) and the narration (text) into ``out``; return both paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stem = demo_name(episode, seed)
    png = out / f"{stem}.png"
    atomic_write_bytes(png, figure_bytes(plot_map(episode), "png", dpi=150))  # whole or not at all
    text = out / f"{stem}.txt"
    atomic_write_text(text, narrate(episode) + "\n")
    return png, text


def _signed(degrees: int) -> str:
    return f"{degrees:+d}" if degrees else "0"
