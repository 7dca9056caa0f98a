"""Dialogs with operators that are objects play through the one batched loop, as the array rules do.

`gvdn.dialog.session_batch.SessionBatch` (one `DialogSession` per row, for logged people) and
`gvdn.dialog.batch.DialogBatch` (the operators as array rules) are two row stores behind
`play_lockstep`: given the simulated or the person-like operator as an object, whole evaluations
give the same episodes, dialogs, turns, commands and outcomes as with the array rules.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.agents.scripted import FORWARD_MOVES, RandomMoves
from gvdn.dialog.operator import PERSON, SIMULATED, operator_class
from gvdn.experiments.config import ExperimentConfig
from gvdn.experiments.evaluation import evaluation_set, run_episodes
from gvdn.experiments.houses import build_world
from gvdn.world.house_sets import expand_houses

from ..conftest import requires_data


@requires_data
@pytest.mark.parametrize("mode", [SIMULATED, PERSON])
def test_an_operator_object_plays_the_same_dialogs_as_the_array_rules(mode: str) -> None:
    config = ExperimentConfig(method="nav-rbd-a2c")
    config = replace(config, operator=replace(config.operator, mode=mode),
                     trigger=replace(config.trigger, again_after_help=True))  # fmt: skip
    world = build_world(config, expand_houses("house-II"))
    episodes = evaluation_set(world, 7, 60)

    def play(operator: Any) -> Any:
        central = RandomMoves(range(2), FORWARD_MOVES)
        dialog = RuleDialogAgent(list(world.houses), 2, config.rule_dialog, perception=config.task.perception)
        return run_episodes(world, config, central, dialog, episodes, n_seeds=2, operator=operator)

    rules, objects = play(None), play(operator_class(config.operator))
    assert rules.dialogs.sum() > 100  # the script asks at every new viewpoint
    for name in ("success", "nav_steps", "dialog_turns", "dialogs", "dialog_successes", "misled_dialogs",
                 "repeated_turns"):  # fmt: skip
        np.testing.assert_array_equal(getattr(rules, name), getattr(objects, name), err_msg=name)
    assert rules.paths == objects.paths
