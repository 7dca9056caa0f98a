"""A house's statistics, as `gvdn houses` prints them."""

from __future__ import annotations

from typing import Any

import numpy as np

from gvdn.world.house import House
from gvdn.world.task import choose_targets, graph_diameter


def house_summary(house: House) -> dict[str, Any]:
    """Viewpoints, floors, rooms, objects, categories, targets, mean optimal start distance
    (uniform target, then uniform start pose, as episodes are drawn) and graph diameter."""
    targets = choose_targets(house)
    return {
        "name": house.name,
        "scan": house.scan,
        "viewpoints": house.n_viewpoints,
        "floors": house.n_floors,
        "viewpoints_per_floor": [
            sum(vp.floor == f for vp in house.viewpoints) for f in range(house.n_floors)
        ],
        "rooms": [
            {"id": r.id, "label": r.label, "viewpoints": list(r.all_viewpoints)}
            for r in house.rooms
        ],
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
        ),
        "diameter": graph_diameter(house),
    }
