"""What exists and how you can move: houses, navigation, targets, observations.

Nothing here knows about rewards' use, dialogs, Gymnasium or torch.
"""

from __future__ import annotations

from gvdn.world.house import House, HouseObject, ObjectViews, Room, Viewpoint
from gvdn.world.loaders import HOUSE_SCANS, load_house
from gvdn.world.procedural import generate_house

__all__ = [
    "HOUSE_SCANS",
    "House",
    "HouseObject",
    "ObjectViews",
    "Room",
    "Viewpoint",
    "generate_house",
    "load_house",
]
