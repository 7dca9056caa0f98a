"""Conditions: what a run's robot saw, read from its config.toml.

The grid is run in more than one experimental condition: the robot's perception
(``[task.perception] mode``, docs/design.md §4a: ``line-of-sight`` or ``annotated``) and its
visual features (``[task] visual``, e.g. ``scene`` or ``semantic``). A config written before
perception was configurable has no perception: its robot saw REVERIE's boxes only, so it is
``annotated`` (the rule of `gvdn.experiments.config.saved_config`); one without ``visual`` used
the features that were the default before ``scene``, ``semantic``. ("World" is the data layer's
word, `gvdn.world` and `gvdn.envs.rules.World`: the houses a run is played in.)

A condition's folder name in a results tree is ``<perception>_<features>``, e.g.
``line-of-sight_scene`` and ``annotated_semantic``: perception modes hold no ``_``, so the name
reads back (`Condition.from_name`). A features option after ``:`` is kept (``scene:no-appearance``
→ ``scene-no-appearance``) unless it is a file path (``resnet-tsv:/data/f.tsv`` → ``resnet-tsv``).

A run whose config names a ``variant`` (a configuration of ours that departs from the paper's,
a file under configs/) is in the *variant condition* ``<perception>_<features>_<variant>``, e.g.
``line-of-sight_scene_tcbot-dialog``. A variant condition need not rerun every method: the
methods it lacks are taken from its base condition (same perception and features, no variant),
because a variant changes what those methods do not use (the dialog DQN's training, say). Its
title says that it is ours.

The dialog vocabulary is part of a condition too. The paper's grid was published before the
objects rule of docs/dialog.md §11, when the robot said REVERIE's every label: those runs'
config.toml have no ``[operator] vocabulary`` and form the base condition. A run of the default
config today says only objects (``vocabulary = "objects"``, no variant): it is read into the
variant condition ``<perception>_<features>_objects-vocabulary``
(configs/objects-vocabulary.toml, which names the same settings), so that a fresh ``make
reproduce`` is never mixed with the runs published before the rule. A named variant keeps its
name (its config says its vocabulary).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

LEGACY_PERCEPTION = "annotated"
"""the perception of a config that names none (runs from before docs/design.md §4a)"""
LEGACY_VISUAL = "semantic"
"""the features of a config that names none (the default before ``scene``)"""
PERCEPTION_ORDER = ("line-of-sight", "annotated")
"""the new default perception first, then the previous one, then any other"""
UNRECORDED = "unrecorded"
OBJECTS_VOCABULARY = "objects-vocabulary"
"""the variant of a run with the objects vocabulary and no variant of its own (docstring above)"""


@dataclass(frozen=True, order=True)
class Condition:
    """A perception mode and a visual-features name."""

    perception: str
    visual: str
    variant: str = ""
    """a configuration of ours (configs/<variant>.toml); empty: the paper's settings"""

    @property
    def name(self) -> str:
        """The folder name: ``<perception>_<features>[_<variant>]`` (``unrecorded`` without a
        config)."""
        if self.perception == UNRECORDED:
            return UNRECORDED
        name = f"{_slug(self.perception)}_{_features_slug(self.visual)}"
        return f"{name}_{_slug(self.variant)}" if self.variant else name

    @property
    def title(self) -> str:
        """A heading: ``line-of-sight perception, scene features`` (and a variant's name)."""
        if self.perception == UNRECORDED:
            return "condition not recorded (runs without config.toml)"
        title = f"{self.perception} perception, {self.visual} features"
        return f"{title}, {self.variant} (ours: configs/{self.variant}.toml)" if self.variant else title

    @property
    def base(self) -> Condition:
        """The condition without the variant (the one a variant takes its other methods from)."""
        return Condition(self.perception, self.visual)

    @classmethod
    def from_name(cls, name: str) -> Condition:
        """The condition a folder name stands for (for runs without a config.toml)."""
        if name == UNRECORDED or "_" not in name:
            return UNRECORDED_CONDITION
        perception, visual, *variant = name.split("_", 2)
        return cls(perception, visual, variant[0] if variant else "")

    def sort_key(self) -> tuple[int, str, str, str]:
        """Line-of-sight, then annotated, then the others; features by name; a variant after
        its base condition."""
        rank = PERCEPTION_ORDER.index(self.perception) if self.perception in PERCEPTION_ORDER else 9
        return (rank, self.perception, self.visual, self.variant)


UNRECORDED_CONDITION = Condition(UNRECORDED, UNRECORDED)


def condition_of_config(config: dict[str, Any]) -> Condition:
    """The condition of a parsed config.toml (missing entries get the pre-§4a values)."""
    task = config.get("task")
    task = task if isinstance(task, dict) else {}
    perception = task.get("perception", LEGACY_PERCEPTION)
    if isinstance(perception, dict):
        perception = perception.get("mode", LEGACY_PERCEPTION)
    variant = str(config.get("variant", ""))
    operator = config.get("operator")
    if not variant and isinstance(operator, dict) and operator.get("vocabulary") == "objects":
        variant = OBJECTS_VOCABULARY
    return Condition(str(perception), str(task.get("visual", LEGACY_VISUAL)), variant)


def _features_slug(visual: str) -> str:
    kind, _, option = visual.partition(":")
    if option and ("/" in option or "." in option):
        option = ""
    return _slug(f"{kind}-{option}" if option else kind)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.-]+", "-", text).strip("-") or "unnamed"
