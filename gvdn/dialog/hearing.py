"""What the simulated operator hears of the robot: TC-Bot's NLU error model.

TC-Bot (Li et al. 2017) puts a noisy language-understanding channel between its agent and its
user simulator: ``--intent_err_prob`` replaces an act's intent by a random one and
``--slot_err_prob`` a slot's value by a random value of that slot. The paper ran TC-Bot at the
semantic level, without errors, so both probabilities default to 0
(`gvdn.dialog.operator.OperatorConfig.intent_error`, ``slot_error``). Per robot act:

1. with probability ``intent_error`` the act becomes one of the eight robot acts, drawn
   uniformly (it may stay the same); an act that becomes ``inform`` gets a random category as
   its object, an ``inform`` that becomes another act loses its object;
2. then, if what is heard is an ``inform``, with probability ``slot_error`` its object becomes a
   category of the vocabulary drawn uniformly (it may stay the same).

Only the operator mishears: the robot's own dialog state keeps what it said (it cannot know
what was heard). Every act costs exactly `DRAWS_PER_ACT` uniform draws from its dialog's
generator, so a dialog's stream advances the same way whatever was misheard. The one function
`hear` serves one dialog (`gvdn.dialog.session.DialogSession`) and many
(`gvdn.dialog.batch.DialogBatch`) alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gvdn.dialog.acts import ROBOT_ACTS, DialogAct, inform_object
from gvdn.dialog.operator import OperatorConfig

DRAWS_PER_ACT = 4
"""uniforms per robot act: intent error?, new intent, slot error?, new category"""
INFORM = ROBOT_ACTS.index("inform")


def hear(
    kind: NDArray[np.int64],
    category: NDArray[np.int64],
    draws: NDArray[np.float64],
    config: OperatorConfig,
    n_categories: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """What the operator hears of robot acts (``kind``: index in ROBOT_ACTS; ``category``: the
    inform's category index, -1 for a slotless act), given ``(n, DRAWS_PER_ACT)`` uniforms."""
    u = np.asarray(draws, dtype=np.float64).reshape(-1, DRAWS_PER_ACT)
    new_kind = np.minimum((u[:, 1] * len(ROBOT_ACTS)).astype(np.int64), len(ROBOT_ACTS) - 1)
    new_category = np.minimum((u[:, 3] * n_categories).astype(np.int64), max(n_categories - 1, 0))
    kind = np.where(u[:, 0] < config.intent_error, new_kind, kind)
    informs = kind == INFORM
    category = np.where(informs, np.where(category >= 0, category, new_category), -1)
    category = np.where(informs & (u[:, 2] < config.slot_error), new_category, category)
    return kind.astype(np.int64), category.astype(np.int64)


def hear_act(
    act: DialogAct, vocabulary: Sequence[str], config: OperatorConfig, rng: np.random.Generator
) -> DialogAct:
    """What the operator hears of one robot act (``act`` itself when errors are off)."""
    if not config.mishears:
        return act
    index = {c: i for i, c in enumerate(vocabulary)}
    kind = np.array([ROBOT_ACTS.index(act.act)])
    category = np.array([index.get(str(act.inform_slots.get("object")), -1) if act.act == "inform" else -1])
    heard_kind, heard_category = hear(kind, category, rng.random(DRAWS_PER_ACT), config, len(vocabulary))
    k, c = int(heard_kind[0]), int(heard_category[0])
    if k == INFORM:
        return inform_object(vocabulary[c])
    return DialogAct(ROBOT_ACTS[k])


class BatchHearing:
    """`hear` for the rows of a `DialogBatch`, each row drawing from its own stream's generator
    (a seed of a group: a seed's draws do not depend on the other seeds' dialogs)."""

    def __init__(self, config: OperatorConfig, n_categories: int) -> None:
        self.config = config
        self.n_categories = n_categories
        self.rngs: list[np.random.Generator] = []

    @property
    def active(self) -> bool:
        """Whether acts can be misheard."""
        return self.config.mishears

    def __call__(
        self, kind: NDArray[np.int64], category: NDArray[np.int64], streams: NDArray[np.int64]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """What is heard of each row's act; each stream's rows draw in row order."""
        if not self.active:
            return kind, category
        if not self.rngs:
            raise RuntimeError("the operator mishears (slot_error/intent_error > 0) but no generator was given")
        draws = np.empty((len(kind), DRAWS_PER_ACT))
        for s in np.unique(streams).tolist():
            rows = streams == s
            draws[rows] = self.rngs[s].random((int(rows.sum()), DRAWS_PER_ACT))
        return hear(kind, category, draws, self.config, self.n_categories)
