"""The random streams of a run seed, each spawned from it alone (docs/design.md §11).

A run seed gives independent generator seeds through numpy's `SeedSequence`: one each for the
environment (start draws and action noise), the central agent and the dialog agent, and from
the fourth child those of what the operator mishears and of the dialogs played away from
navigation (warm start, replay refresh). A seed's streams do not depend on the group it trains
in, so a seed trains the same alone and in a group.
"""

from __future__ import annotations

import numpy as np


def seed_streams(seed: int) -> tuple[int, int, int]:
    """(environment, central agent, dialog agent) generator seeds of a run seed."""
    env, central, dialog, _ = (int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(4))
    return env, central, dialog


def dialog_streams(seed: int) -> tuple[int, int]:
    """(what the operator mishears, offline dialogs' start draws) generator seeds of a run seed:
    children of the run seed's fourth stream, which `seed_streams` leaves unused."""
    fourth = np.random.SeedSequence(seed).spawn(4)[3]
    hearing, offline = (int(s.generate_state(1)[0]) for s in fourth.spawn(2))
    return hearing, offline
