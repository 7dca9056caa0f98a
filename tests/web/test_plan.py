"""The plan: rooms outlined from their viewpoints' cells, named objects, targets."""

from __future__ import annotations

import math

import pytest

from gvdn.web.floor_plan import CELL_RADIUS_M, house_plan
from gvdn.world.house import House
from gvdn.world.task import choose_targets

from ..conftest import requires_data

pytestmark = requires_data


def _inside(p: list[float], poly: list[list[float]]) -> bool:
    """Point in a convex polygon (either orientation), edges included."""
    signs = set()
    for a, b in zip(poly, poly[1:] + poly[:1], strict=True):
        cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        if abs(cross) > 1e-9:
            signs.add(cross > 0)
    return len(signs) <= 1


@pytest.fixture(scope="module", params=["house_i", "house_ii"])
def plan_and_house(request: pytest.FixtureRequest) -> tuple[dict, House]:
    house = request.getfixturevalue(request.param)
    return house_plan(house, choose_targets(house)), house


def test_every_viewpoint_lies_in_its_own_cell_only(plan_and_house) -> None:
    plan, house = plan_and_house
    cells = [(r["id"], c) for r in plan["rooms"] for c in r["cells"]]
    assert len(cells) == house.n_viewpoints
    for vp in house.viewpoints:
        at = [vp.position[0], vp.position[1]]
        holders = [room for room, c in cells if c["floor"] == vp.floor and _inside(at, c["points"])]
        assert holders == [vp.region]


def test_outlines_run_between_rooms_or_around_them_never_inside(plan_and_house) -> None:
    plan, house = plan_and_house
    for room in plan["rooms"]:
        for seg in room["outline"]:
            m = [(seg["from"][i] + seg["to"][i]) / 2 for i in range(2)]
            on = [vp for vp in house.viewpoints if vp.floor == seg["floor"]]
            mine = min(math.dist(m, vp.position[:2]) for vp in on if vp.region == room["id"])
            others = [math.dist(m, vp.position[:2]) for vp in on if vp.region != room["id"]]
            on_disc = abs(mine - CELL_RADIUS_M) < 0.05 or mine > CELL_RADIUS_M * 0.95
            on_border = bool(others) and abs(mine - min(others)) < 0.02
            assert on_disc or on_border, (room["name"], seg)


def test_objects_are_the_named_ones_with_the_operators_rooms(plan_and_house) -> None:
    """The plan draws the objects of the dialog vocabulary (those a person can place: not
    ``floor/other room``) and the targets, in the operator's rooms."""
    from gvdn.dialog.vocabulary import dialog_vocabulary

    plan, house = plan_and_house
    sayable = set(dialog_vocabulary(house))
    targets = {t["object"] for t in plan["targets"]}
    named = [o for o in house.objects if o.category in sayable or (o.category is not None and o.id in targets)]
    assert [(o["id"], o["category"], o["room"]) for o in plan["objects"]] == [
        (o.id, o.category, o.region) for o in named
    ]
    assert len(named) < sum(o.category is not None for o in house.objects)  # a note left out
    for r in plan["rooms"]:
        assert set(r["categories"]) == set(house.room_categories[r["id"]]) & sayable
    assert sum(o["target"] for o in plan["objects"]) == len(plan["targets"]) == 4
