"""Draw docs/figures/perception_house-II.png: one viewpoint's line-of-sight sightings as rays.

The plan of the viewpoint's floor (viewpoints coloured by room, unobstructed edges), and a
ray from the chosen viewpoint to every named object it sees in any of its 36 views, coloured
by the object's room; a diamond marks objects REVERIE annotates from there, a triangle the
ones only line of sight adds. Without --viewpoint it picks, among the viewpoints with a
REVERIE box, the one that sees the most objects of other rooms. Usage::

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python docs/figures/plot_perception.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gvdn.experiments.demo import room_labels
from gvdn.world import load_house
from gvdn.world.house import House
from gvdn.world.perception import make_perception, sightings

OUT = Path(__file__).resolve().parent / "perception_house-II.png"


def pick_viewpoint(house: House, perception: str) -> int:
    """Among viewpoints with a REVERIE box, the one seeing the most named objects of other
    rooms (ties: most objects)."""
    seen = sightings(house, perception).seen_from
    boxed = sightings(house, "annotated").seen_from

    def key(v: int) -> tuple[int, int]:
        other = sum(house.objects[o].region != house.viewpoints[v].region for o in seen[v])
        return other, len(seen[v])

    return max((v for v in range(house.n_viewpoints) if boxed[v]), key=key)


def plot(house: House, v: int, perception: str) -> Figure:
    """The figure described in the module docstring."""
    seen = sightings(house, perception)
    here = house.viewpoints[v]
    on_floor = [i for i, vp in enumerate(house.viewpoints) if vp.floor == here.floor]
    rooms = sorted({house.viewpoints[i].region for i in on_floor}
                   | {house.objects[o].region for o in seen.seen_from[v]})  # fmt: skip
    palette = list(colormaps["tab10"].colors) + list(colormaps["tab20"].colors[1::2])
    colour = {r: palette[i % len(palette)] for i, r in enumerate(rooms)}
    labels = room_labels(house)
    fig = Figure(figsize=(9.0, 7.5), layout="constrained")
    ax = fig.subplots()
    xy = np.array([vp.position[:2] for vp in house.viewpoints])
    index = house.viewpoint_index
    for i in on_floor:
        for n in house.viewpoints[i].neighbors:
            j = index[n]
            if j > i and house.viewpoints[j].floor == here.floor:
                ax.plot(xy[[i, j], 0], xy[[i, j], 1], color="#cccccc", lw=0.8, zorder=1)
    ax.scatter(xy[on_floor, 0], xy[on_floor, 1], s=28, zorder=3, edgecolors="black", linewidths=0.4,
               c=[colour[house.viewpoints[i].region] for i in on_floor])  # fmt: skip
    annotated = {int(o) for o, a, p in zip(seen.object_id, seen.annotated, seen.pose, strict=True)
                 if a and p // 36 == v}  # fmt: skip
    other_rooms = 0
    for oid in seen.seen_from[v]:
        obj = house.objects[oid]
        x, y = obj.position[:2]
        c = colour[obj.region]
        dashed = obj.region != here.region
        other_rooms += dashed
        ax.plot([here.position[0], x], [here.position[1], y], color=c, lw=1.2,
                ls="--" if dashed else "-", alpha=0.85, zorder=2)  # fmt: skip
        ax.scatter([x], [y], s=60, marker="D" if oid in annotated else "^", color=c,
                   edgecolors="black", linewidths=0.6, zorder=4)  # fmt: skip
        ax.annotate(obj.category, (x, y), xytext=(4, 3), textcoords="offset points", fontsize=6.5,
                    color="#333333", zorder=5)  # fmt: skip
    ax.scatter([here.position[0]], [here.position[1]], s=260, marker="*", color="gold",
               edgecolors="black", linewidths=0.8, zorder=6)  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.2)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    p = make_perception(perception)
    ax.set_title(
        f"{house.name}, floor {here.floor}: what viewpoint {here.id[:8]} "
        f"({labels[here.region]}) sees by {p.name} ({p.range_m:g} m)\n"
        f"{len(seen.seen_from[v])} named objects, {len(annotated)} of them annotated by "
        f"REVERIE, {other_rooms} in another room (dashed rays)",
        fontsize=10,
    )
    handles = [Line2D([], [], marker="s", ls="", markersize=8, markerfacecolor=colour[r],
                      markeredgecolor="black", label=labels[r]) for r in rooms]  # fmt: skip
    handles += [
        Line2D([], [], marker="o", ls="", markersize=5, color="white", markeredgecolor="black",
               label="viewpoint (room colour)"),
        Line2D([], [], marker="*", ls="", markersize=13, color="gold", markeredgecolor="black",
               label="the robot's viewpoint"),
        Line2D([], [], marker="D", ls="", color="grey", label="object with a REVERIE box here"),
        Line2D([], [], marker="^", ls="", color="grey", label="object added by line of sight"),
        Line2D([], [], ls="--", color="grey", label="ray to an object of another room"),
    ]  # fmt: skip
    fig.legend(handles=handles, loc="outside right center", fontsize="small", frameon=False)
    return fig


def main(argv: list[str] | None = None) -> int:
    """Draw and save."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--house", default="house-II")
    parser.add_argument("--viewpoint", help="viewpoint id or prefix (default: see the docstring)")
    parser.add_argument("--perception", default="line-of-sight")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    house = load_house(args.house)
    if args.viewpoint:
        (v,) = [i for i, vp in enumerate(house.viewpoints) if vp.id.startswith(args.viewpoint)]
    else:
        v = pick_viewpoint(house, args.perception)
    plot(house, v, args.perception).savefig(args.out, dpi=130)
    print(f"{args.out}: viewpoint {house.viewpoints[v].id}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
