"""What a trained run says: its greedy dialog from every viewpoint, beside the RBD script's.

Written at the end of a run as ``dialogs.json`` (small, committed as evidence with
metrics.csv), so that a report can say how often a method's dialogs name a room that is not
the robot's and what the learned dialog says that the script does not, without checkpoints
or house data. The dialog agent's state holds no target (SPEC §5: acts, slots, what was
informed, Objs, the turn), so what it says depends on the viewpoint only: each viewpoint with
neighbours is asked once, at heading 0 and level elevation, for the run's first target (the
target changes only which commands the operator gives).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.agents.base import Agent
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.batch import DialogBatch
from gvdn.world.navigation import pose_index

DIALOGS_FILE = "dialogs.json"


def dialog_record(trainer: Any, seed_index: int) -> dict[str, Any] | None:
    """The record of one seed of a `GroupTrainer` (None for a method without dialog)."""
    if trainer.dialog_agent is None:
        return None
    config = trainer.config
    script = RuleDialogAgent(trainer.houses, trainer.n_seeds, config.rule_dialog,
                             vocabulary=trainer.vocabulary, perception=config.task.perception)  # fmt: skip
    record: dict[str, Any] = {"method": config.method, "seed": config.seed,
                              "perception": config.task.perception.name,
                              "houses": []}  # fmt: skip
    offsets = trainer.envs.rules.viewpoint_offset()
    for h, house in enumerate(trainer.houses):
        targets = trainer.envs.rules.house_targets[h]
        viewpoints = [v for v, vp in enumerate(house.viewpoints) if vp.neighbors]
        policy = _play(trainer, h, trainer.dialog_agent, viewpoints, targets[0], int(offsets[h]), seed_index)
        rules = _play(trainer, h, script, viewpoints, targets[0], int(offsets[h]), seed_index)
        record["houses"].append({
            "house": house.name,
            "target": trainer.targets[targets[0]].category,
            "viewpoints": [
                {"viewpoint": house.viewpoints[v].id, "room": house.rooms[house.viewpoints[v].region].name,
                 "policy": p, "script": s}
                for v, p, s in zip(viewpoints, policy, rules, strict=True)
            ],
        })  # fmt: skip
    return record


def _play(trainer: Any, h: int, agent: Agent, viewpoints: list[int], target: int, offset: int,
          seed_index: int) -> list[dict[str, Any]]:  # fmt: skip
    house = trainer.houses[h]
    config = trainer.config
    batch = DialogBatch(house, trainer.targets, len(viewpoints), config.operator, config.dialog_rewards,
                        record=True, vocabulary=trainer.vocabulary, viewpoint_offset=offset,
                        perception=config.task.perception)  # fmt: skip
    rows = np.arange(len(viewpoints))
    poses = np.array([pose_index(v, 0, 1) for v in viewpoints])
    batch.start(rows, poses, np.full(len(rows), target))
    seeds = np.full(len(rows), seed_index)
    active = rows
    while active.size:
        acts = agent.act(batch.vectors[active].copy(), seeds[active], False, 1.0, batch.context(active))
        batch.step(active, acts)
        active = active[~batch.done[active]]
    out = []
    for r in rows.tolist():
        result = batch.result(r)
        believed = result.believed_room
        out.append({
            "acts": list(batch.history[r]),
            "success": result.success,
            "believed_room": None if believed is None else house.rooms[believed].name,
            "misled": believed is not None and believed != result.true_room,
        })  # fmt: skip
    return out
