"""R2R's scan split as named house sets (docs/data.md, "House sets"): committed, checked against the metadata."""

from __future__ import annotations

import pytest

from gvdn.errors import ConfigError
from gvdn.experiments.layout import run_name
from gvdn.world.house_sets import expand_houses, house_set, house_sets, houses_label

from ..conftest import requires_all_scans


def test_the_sets_are_r2rs_split_sizes_and_disjoint() -> None:
    sets = house_sets()
    assert {n: len(s.scans) for n, s in sets.items()} == {"r2r-train": 61, "r2r-val-unseen": 11, "r2r-test": 18}
    scans = [c for s in sets.values() for c in s.scans]
    assert len(set(scans)) == 90
    assert "8194nk5LbLH" in sets["r2r-val-unseen"].scans  # house-I is a val-unseen scan
    assert "JF19kD82Mey" in sets["r2r-train"].scans  # house-II is a train scan


@requires_all_scans
def test_the_committed_sets_match_the_sstk_metadata_and_name_what_needs_a_word() -> None:
    from gvdn.world.loaders import load_houses, scan_splits
    from gvdn.world.task import choose_targets

    splits = scan_splits()
    houses = {h.scan: h for h in load_houses()}
    for s in house_sets().values():
        in_split = sorted(c for c, split in splits.items() if split == s.split)
        assert sorted([*s.scans, *s.left_out]) == in_split
        for scan in in_split:
            unlabelled = all(r.name.startswith("region ") for r in houses[scan].rooms)
            assert (scan in s.notes) == (unlabelled or not choose_targets(houses[scan]))


def test_a_set_name_stands_for_its_scans_wherever_a_house_list_does() -> None:
    val = list(house_set("r2r-val-unseen").scans)
    assert expand_houses("r2r-val-unseen") == val
    assert expand_houses("procedural-3,r2r-val-unseen") == ["procedural-3", *val]
    with pytest.raises(ConfigError, match="named twice"):
        expand_houses("r2r-val-unseen,8194nk5LbLH")


def test_an_unknown_set_is_an_error_that_lists_the_sets() -> None:
    with pytest.raises(ConfigError, match="unknown house set 'r2r-val'.*r2r-train, r2r-val-unseen, r2r-test"):
        expand_houses("r2r-val")


def test_run_directories_are_named_by_the_set_and_long_lists_are_shortened() -> None:
    assert run_name("gvdn-a", "r2r-train", 0) == "gvdn-a__r2r-train__0"
    joined = ",".join(house_set("r2r-train").scans)
    name = run_name("gvdn-a", joined, 1)
    assert len(name) < 64 and name.startswith("gvdn-a__") and name.endswith("__1")
    assert houses_label(joined) != houses_label(",".join(house_set("r2r-test").scans))
    eight = ",".join(house_set("r2r-train").scans[:8])  # the published cross-house runs' names stay
    assert houses_label(eight) == eight
