"""What a trained run says: its greedy dialog from every viewpoint, beside the RBD script's
and the ceiling's.

Written at the end of a run as ``dialogs.json`` (small, committed as evidence with
metrics.csv), so that a report can say how often a method's dialogs name a room that is not
the robot's, what the learned dialog says that the script does not, and how far both are from
the best dialog possible there (`gvdn.dialog.ceiling`), without checkpoints or house data. The
dialog agent's state holds no target (acts, slots, what was informed, Objs, the turn), so what
it says depends on the viewpoint only: each viewpoint with neighbours is asked once, at heading
0 and level elevation, for the run's first target (the target changes only which commands the
operator gives). `probe` plays that for any dialog agent (`gvdn dialog --train` uses it too).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.agents.base import Agent
from gvdn.agents.dqn import reads_size_rank
from gvdn.agents.rule_dialog import RuleDialogAgent
from gvdn.dialog.batch import DialogBatch, play_lockstep
from gvdn.dialog.ceiling import ceiling_dialogs, probe_pose, probe_viewpoints
from gvdn.dialog.operator import OperatorConfig
from gvdn.dialog.session import DialogRewards
from gvdn.dialog.state import visible_categories
from gvdn.dialog.vocabulary import REVERIE, house_vocabulary
from gvdn.envs.setup import resolve_house
from gvdn.experiments.layout import DIALOGS_FILE  # noqa: F401  (re-exported: its file name)
from gvdn.world.house import House
from gvdn.world.perception import Perception, make_perception
from gvdn.world.task import Target, make_target


def dialog_record(trainer: Any, seed_index: int) -> dict[str, Any] | None:
    """The record of one seed of a `GroupTrainer` (None for a method without dialog)."""
    if trainer.dialog_agent is None:
        return None
    config = trainer.config
    script = RuleDialogAgent(trainer.houses, trainer.n_seeds, config.rule_dialog,
                             vocabulary=trainer.vocabulary, perception=config.task.perception)  # fmt: skip
    record: dict[str, Any] = {"method": config.method, "seed": config.seed,
                              "perception": config.task.perception.name,
                              "vocabulary": config.operator.vocabulary, "houses": []}  # fmt: skip
    if trainer.schedule is not None:
        record["dialog_schedule"] = trainer.schedule.record(seed_index)
    offsets = trainer.envs.rules.viewpoint_offset()
    for h, house in enumerate(trainer.houses):
        target = trainer.envs.rules.house_targets[h][0]
        args = (house, trainer.targets, target, config.operator, config.dialog_rewards,
                trainer.vocabulary, config.task.perception, int(offsets[h]), seed_index)  # fmt: skip
        policy = probe(trainer.dialog_agent, *args)
        rules = probe(script, *args)
        best = ceiling_dialogs(house, trainer.targets[target], config.task.perception, trainer.vocabulary)
        record["houses"].append({
            "house": house.name,
            "target": trainer.targets[target].category,
            "viewpoints": [
                {"viewpoint": house.viewpoints[b.viewpoint].id,
                 "room": house.rooms[house.viewpoints[b.viewpoint].region].name,
                 "policy": p, "script": s,
                 "ceiling": {"success": b.success, "acts": [f"inform({c})" for c in b.informs]}}
                for b, p, s in zip(best, policy, rules, strict=True)
            ],
        })  # fmt: skip
    return record


def probe(
    agent: Agent,
    house: House,
    targets: list[Target],
    target: int,
    operator: OperatorConfig,
    rewards: DialogRewards,
    vocabulary: tuple[str, ...],
    perception: Perception,
    viewpoint_offset: int = 0,
    seed_index: int = 0,
) -> list[dict[str, Any]]:
    """The greedy dialog of seed ``seed_index``'s agent from every probe viewpoint of a house
    (`gvdn.dialog.ceiling.probe_viewpoints`), for ``targets[target]``: acts, success, the room
    the operator settled on, whether it misled, and the objects it named that the robot does
    not see there (``unseen``: the operator cannot check, so a policy can name an object of its
    room that it infers rather than sees). The operator hears without NLU errors (the probe
    shows what the policy says, not what a noisy channel makes of it)."""
    viewpoints = probe_viewpoints(house)
    clean = OperatorConfig(max_commands=operator.max_commands, max_turns=operator.max_turns)
    batch = DialogBatch(house, targets, len(viewpoints), clean, rewards, record=True,
                        vocabulary=vocabulary, viewpoint_offset=viewpoint_offset,
                        perception=perception)  # fmt: skip
    batch.objs_by_size = reads_size_rank(agent)
    rows = np.arange(len(viewpoints))
    batch.start(rows, np.array([probe_pose(v) for v in viewpoints]), np.full(len(rows), target))
    play_lockstep([(batch, rows, np.full(len(rows), seed_index))], lambda s, k, c: agent.act(s, k, False, 1.0, c))
    out = []
    for r, v in enumerate(viewpoints):
        result = batch.result(r)
        believed = result.believed_room
        out.append({
            "acts": list(batch.history[r]),
            "success": result.success,
            "believed_room": None if believed is None else house.rooms[believed].name,
            "misled": result.misled,
            "unseen": unseen_informs(batch.history[r], set(visible_categories(house, v, perception))),
        })  # fmt: skip
    return out


def unseen_informs(acts: list[str], seen: set[str]) -> list[str]:
    """The objects a dialog's ``inform(...)`` acts name that are not among ``seen`` (Objs)."""
    named = [a[len("inform(") : -1] for a in acts if a.startswith("inform(")]
    return [c for c in named if c not in seen]


def with_ceiling(record: dict[str, Any], data_dir: str | None = None) -> dict[str, Any]:
    """A dialogs.json record with every viewpoint's ``"ceiling"`` entry and each dialog's
    ``"unseen"`` objects (re)computed from the house data: for records written before they were
    recorded (they depend on the house, the perception, the probe pose, the target and the acts
    recorded, not on anything else of the run)."""
    perception = make_perception(record["perception"])
    rule = record.get("vocabulary", REVERIE)  # records before the objects rule said every label
    out = dict(record, houses=[])
    for entry in record["houses"]:
        house = resolve_house(entry["house"], data_dir)
        best = {house.viewpoints[b.viewpoint].id: b
                for b in ceiling_dialogs(house, make_target(house, entry["target"]), perception,
                                         house_vocabulary(house, rule))}  # fmt: skip
        def seen(viewpoint: str) -> set[str]:
            return set(visible_categories(house, house.viewpoint_index[viewpoint], perception))

        viewpoints = [
            dict(v, ceiling={"success": best[v["viewpoint"]].success,
                             "acts": [f"inform({c})" for c in best[v["viewpoint"]].informs]},
                 **{side: dict(v[side], unseen=unseen_informs(v[side]["acts"], seen(v["viewpoint"])))
                    for side in ("policy", "script")})
            for v in entry["viewpoints"]
        ]  # fmt: skip
        out["houses"].append(dict(entry, viewpoints=viewpoints))
    return out


if __name__ == "__main__":  # python -m gvdn.experiments.dialog_record FILE...: add the ceiling
    import json
    import sys
    from pathlib import Path

    from gvdn.experiments.storage import atomic_write_text

    for name in sys.argv[1:]:
        with open(name, encoding="utf-8") as f:
            data = json.load(f)
        atomic_write_text(Path(name), json.dumps(with_ceiling(data), indent=1) + "\n")
