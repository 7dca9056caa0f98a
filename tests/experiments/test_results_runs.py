"""Loading runs: conditions from config.toml, the three layouts, and what is refused."""

from __future__ import annotations

import math
import shutil
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gvdn.errors import ConfigError
from gvdn.experiments.config import ExperimentConfig, dumps_toml, load_config
from gvdn.reporting.conditions import (
    UNRECORDED_CONDITION,
    Condition,
    condition_of_config,
)
from gvdn.reporting.runs import load_run_set

from .synthetic_runs import (
    ANNOTATED,
    LINE_OF_SIGHT,
    config_text,
    paper_like,
    write_grid,
    write_reproduce,
)

FRAMES = np.arange(0, 50_001, 10_000)


def test_condition_of_a_config() -> None:
    assert condition_of_config(
        {"task": {"visual": "scene", "perception": {"mode": "line-of-sight"}}}
    ) == Condition("line-of-sight", "scene")
    assert condition_of_config(
        {"task": {"visual": "scene", "perception": "annotated"}}
    ) == Condition("annotated", "scene")
    # before docs/design.md §4a: no perception = REVERIE's boxes only; no visual = the old default
    old = Condition("annotated", "semantic")
    assert condition_of_config({"task": {"visual": "semantic"}}) == old
    assert condition_of_config({"method": "gvdn-a"}) == old


def test_the_objects_vocabulary_is_a_condition_of_its_own() -> None:
    """Runs that say only objects (today's default) are never mixed with the runs published
    before the objects rule, which said REVERIE's every label (no vocabulary key)."""
    los = {"task": {"visual": "scene", "perception": {"mode": "line-of-sight"}}}
    base = Condition("line-of-sight", "scene")
    assert condition_of_config({**los, "operator": {"max_turns": 20}}) == base
    assert condition_of_config({**los, "operator": {"vocabulary": "reverie"}}) == base
    objects = Condition("line-of-sight", "scene", "objects-vocabulary")
    assert condition_of_config({**los, "operator": {"vocabulary": "objects"}}) == objects
    assert objects.name == "line-of-sight_scene_objects-vocabulary"
    assert objects.base == base
    # a named variant keeps its name, whatever its vocabulary
    named = {**los, "variant": "person-dialog", "operator": {"vocabulary": "objects"}}
    assert condition_of_config(named) == Condition("line-of-sight", "scene", "person-dialog")
    # the variant's config file names the same settings as the default config
    variant = load_config(Path(__file__).parents[2] / "configs" / "objects-vocabulary.toml")
    assert replace(variant, variant="") == ExperimentConfig()


def test_the_packages_own_config_gives_its_condition() -> None:
    """The condition read from a config.toml the package writes is the config's own."""
    config = ExperimentConfig()
    condition = condition_of_config(tomllib.loads(dumps_toml(config)))
    mode = getattr(config.task, "perception", None)
    assert condition.visual == config.task.visual
    assert condition.perception == (mode.mode if mode is not None else "annotated")
    objects = config.operator.vocabulary == "objects"
    assert condition.variant == ("objects-vocabulary" if objects else "")


def test_condition_folder_names_read_back() -> None:
    assert Condition("line-of-sight", "scene").name == "line-of-sight_scene"
    assert Condition("annotated", "semantic").name == "annotated_semantic"
    no_appearance = Condition("line-of-sight", "scene:no-appearance")
    assert no_appearance.name == "line-of-sight_scene-no-appearance"
    assert Condition("annotated", "resnet-tsv:/data/f.tsv").name == "annotated_resnet-tsv"
    for condition in (Condition("line-of-sight", "scene"), Condition("annotated", "semantic")):
        assert Condition.from_name(condition.name) == condition
    assert Condition.from_name("unrecorded") == UNRECORDED_CONDITION
    ordered = sorted(
        [Condition("annotated", "semantic"), Condition("x", "y"),
         Condition("line-of-sight", "scene")],
        key=Condition.sort_key,
    )
    assert [cond.perception for cond in ordered] == ["line-of-sight", "annotated", "x"]


def test_a_grid_and_its_invocations(tmp_path: Path) -> None:
    grid = write_grid(
        tmp_path / "g",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0, 1),
        frames=FRAMES,
        condition=LINE_OF_SIGHT,
    )
    write_reproduce(grid, "gvdn reproduce --out g")
    run_set = load_run_set(grid)
    assert [cond.name for cond in run_set.conditions] == ["line-of-sight_scene"]
    assert not run_set.by_condition and not run_set.figures_by_condition
    assert [i["command"] for i in run_set.invocations["line-of-sight_scene"]] == [
        "gvdn reproduce --out g"
    ]
    assert [(r.method, r.house, r.seed) for r in run_set.runs] == [
        ("gvdn-a", "house-I", 0),
        ("gvdn-a", "house-I", 1),
    ]


def test_a_tree_by_condition_and_the_old_flat_tree(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    write_grid(
        tree / "runs" / "line-of-sight_scene",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
        condition=LINE_OF_SIGHT,
    )
    write_grid(
        tree / "runs" / "annotated_semantic",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
    )  # fmt: skip  (no config: the folder names the condition)
    write_reproduce(tree / "runs" / "annotated_semantic", "gvdn reproduce --out a")
    run_set = load_run_set(tree)
    assert [c.name for c in run_set.conditions] == ["line-of-sight_scene", "annotated_semantic"]
    assert run_set.by_condition and run_set.figures_by_condition
    assert run_set.invocations == {
        "line-of-sight_scene": [],
        "annotated_semantic": run_set.invocations["annotated_semantic"],
    }
    assert len(run_set.invocations["annotated_semantic"]) == 1
    flat = tmp_path / "flat"
    write_grid(
        flat / "runs",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
        condition=ANNOTATED,
    )
    write_reproduce(flat, "gvdn reproduce --out old")
    old = load_run_set(flat)
    assert [cond.name for cond in old.conditions] == ["annotated_semantic"] and not old.by_condition
    assert len(old.invocations["annotated_semantic"]) == 1


def test_a_run_filed_under_the_wrong_condition_is_refused(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    write_grid(
        tree / "runs" / "annotated_semantic",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
        condition=LINE_OF_SIGHT,
    )
    with pytest.raises(ConfigError, match=r"config\.toml is condition line-of-sight_scene"):
        load_run_set(tree)


def test_mixed_layouts_are_refused(tmp_path: Path) -> None:
    write_grid(
        tmp_path / "runs" / "annotated_semantic",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
    )
    shutil.copytree(
        tmp_path / "runs" / "annotated_semantic" / "gvdn-a__house-I__0", tmp_path / "runs" / "x"
    )
    with pytest.raises(ConfigError, match="keep one layout"):
        load_run_set(tmp_path)


def test_empty_metrics_cells_are_nan_and_unknown_conditions_are_unrecorded(tmp_path: Path) -> None:
    write_grid(
        tmp_path, paper_like, methods=("nav-dqn",), houses=("house-I",), seeds=(0,), frames=FRAMES
    )
    [run] = load_run_set(tmp_path).runs
    assert run.condition == UNRECORDED_CONDITION
    assert run.has("td_loss") and all(math.isnan(v) for v in run.column("td_loss"))
    with pytest.raises(ConfigError, match="no column 'nope'"):
        run.column("nope")
    (tmp_path / "nav-dqn__house-I__0" / "config.toml").write_text(
        config_text("nav-dqn", "house-I", 0, None)
    )
    assert load_run_set(tmp_path).runs[0].condition == Condition("annotated", "semantic")


def test_merging_two_grids_refuses_a_run_twice(tmp_path: Path) -> None:
    a = write_grid(
        tmp_path / "a",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
        condition=ANNOTATED,
    )
    b = write_grid(
        tmp_path / "b",
        paper_like,
        methods=("gvdn-a",),
        houses=("house-I",),
        seeds=(0,),
        frames=FRAMES,
        condition=LINE_OF_SIGHT,
    )
    both = load_run_set(a).merged(load_run_set(b))
    assert len(both.conditions) == 2 and both.figures_by_condition
    with pytest.raises(ConfigError, match="given twice"):
        load_run_set(a).merged(load_run_set(a))


def test_a_seed_groups_wall_time_counts_once() -> None:
    """Runs trained as one group share a clock; summing them would count the process 10 times."""
    from gvdn.reporting.markdown import training_seconds
    from gvdn.reporting.runs import RunRecord

    def run(method: str, seed: int, wall: float) -> RunRecord:
        data = {"frames": FRAMES.astype(float), "wall_seconds": np.linspace(0, wall, len(FRAMES))}
        return RunRecord(method, "house-I", seed, Path(f"{method}{seed}"), data)

    group = [run("nav-dqn", seed, 600.0) for seed in range(10)]
    alone = [run("gvdn-d", 0, 300.0), run("gvdn-d", 1, 310.0)]
    assert training_seconds(group + alone) == (600.0 + 300.0 + 310.0, 3)
