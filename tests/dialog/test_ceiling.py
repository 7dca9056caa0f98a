"""The ceiling: the best dialog any policy could have at a viewpoint, checked against the
operator itself and against an exhaustive search over what the robot could say."""

from __future__ import annotations

import itertools
import json

import pytest

from gvdn.cli import main
from gvdn.dialog.acts import inform_object
from gvdn.dialog.ceiling import (
    best_informs,
    ceiling_dialogs,
    ceiling_summary,
    probe_pose,
    probe_viewpoints,
)
from gvdn.dialog.session import DialogSession
from gvdn.dialog.state import visible_categories
from gvdn.dialog.vocabulary import dialog_vocabulary
from gvdn.world.house import House
from gvdn.world.task import choose_targets


def _play_informs(house: House, target: object, pose: int, categories: list[str]) -> tuple[bool, int]:
    """Inform ``categories`` in order through the real operator (until it ends the dialog):
    whether the dialog succeeded, and the turns it took."""
    session = DialogSession(house, target, pose)  # type: ignore[arg-type]
    for c in categories:
        if session.done:
            break
        session.step(session.action_names.index(inform_object(c).name))
    return session.result().success, session.state.turn


def test_the_ceiling_dialog_succeeds_with_the_real_operator(real_house: House) -> None:
    target = choose_targets(real_house)[0]
    for d in ceiling_dialogs(real_house, target):
        if d.success:
            assert _play_informs(real_house, target, probe_pose(d.viewpoint), list(d.informs)) == (
                True, len(d.informs))  # fmt: skip


def test_nothing_beats_the_ceiling(real_house: House) -> None:
    """Every sequence of visible objects (up to 3 long in house-I, 2 in house-II) fails where
    the ceiling fails, and none succeeds in fewer turns than the ceiling's."""
    target = choose_targets(real_house)[0]
    depth = 3 if real_house.n_viewpoints <= 20 else 2
    tried = 0
    for d in ceiling_dialogs(real_house, target):
        sayable = set(dialog_vocabulary(real_house))
        seen = [c for c in visible_categories(real_house, d.viewpoint, None) if c in sayable]
        for k in range(1, min(depth, len(seen)) + 1):
            for said in itertools.permutations(seen, k):
                success, turns = _play_informs(real_house, target, probe_pose(d.viewpoint), list(said))
                tried += 1
                if success:
                    assert d.success, (d.viewpoint, said)
                    assert turns >= len(d.informs), (d.viewpoint, said)
    assert tried > 1000


def test_the_ceilings_of_the_paper_houses(house_i: House, house_ii: House) -> None:
    """Line of sight, the probe of every viewpoint with neighbours: the counts the docs quote."""
    assert ceiling_summary(house_i, choose_targets(house_i)[0]) == {
        "viewpoints": 20, "success": 19, "script_success": 18, "script_misled": 2}  # fmt: skip
    assert ceiling_summary(house_ii, choose_targets(house_ii)[0]) == {
        "viewpoints": 49, "success": 38, "script_success": 33, "script_misled": 8}  # fmt: skip
    assert len(probe_viewpoints(house_ii)) == house_ii.n_viewpoints - 1  # the isolated one


def test_a_room_no_object_singles_out_has_no_ceiling(door_house: House) -> None:
    """door_house: the kitchen's sink singles it out; a robot that sees only chairs cannot say
    where it is."""
    assert best_informs(door_house, 0) == ["sink"]
    for v in range(door_house.n_viewpoints):
        seen = visible_categories(door_house, v, None)
        if set(seen) <= {"chair"}:
            assert best_informs(door_house, v) is None


def test_perception_json_carries_the_ceiling(capsys: pytest.CaptureFixture[str], data_dir: object) -> None:
    assert main(["perception", "--house", "house-II", "--json", "--data-dir", str(data_dir)]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["ceiling"] == {"viewpoints": 49, "success": 38, "script_success": 33, "script_misled": 8}
