"""A house's statistics, as `gvdn houses` prints them."""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.errors import ConfigError
from gvdn.world.house import House
from gvdn.world.task import choose_targets, graph_diameter


def house_summary(house: House) -> dict[str, Any]:
    """Viewpoints, floors, rooms, objects, categories, targets, mean optimal start distance
    (uniform target, then uniform start pose, as episodes are drawn) and graph diameter.

    Also the scan's Matterport ``split`` and ``unnamed_rooms``, the number of rooms no public
    source labels (named ``region <id>``). Where the target rule finds nothing, ``targets``
    is empty, ``mean_optimal_distance`` is None and ``no_targets`` says why in one line.
    """
    try:
        targets, no_targets = choose_targets(house), None
    except ConfigError as exc:
        targets, no_targets = [], str(exc)
    summary = {
        "name": house.name,
        "scan": house.scan,
        "split": house.split,
        "viewpoints": house.n_viewpoints,
        "floors": house.n_floors,
        "viewpoints_per_floor": [
            sum(vp.floor == f for vp in house.viewpoints) for f in range(house.n_floors)
        ],
        "rooms": [
            {"id": r.id, "label": r.label, "name": r.name, "viewpoints": list(r.all_viewpoints)}
            for r in house.rooms
        ],
        "unnamed_rooms": sum(r.label is None for r in house.rooms),
        "objects": len(house.objects),
        "objects_with_views": sum(bool(o.views) for o in house.objects),
        "categories": len(house.vocabulary),
        "targets": [
            {
                "category": t.category,
                "object_id": t.object_id,
                "target_poses": int(t.poses.size),
                "start_poses": int(t.start_poses.size),
                "mean_optimal_distance": round(t.mean_optimal_distance, 3),
            }
            for t in targets
        ],
        "mean_optimal_distance": round(
            float(np.mean([t.mean_optimal_distance for t in targets])), 3
        )
        if targets
        else None,
        "diameter": graph_diameter(house),
    }
    if no_targets is not None:
        summary["no_targets"] = no_targets
    return summary
