"""Distances in metres along a house's viewpoint graph: the geometry of the field's metrics.

R2R's ``tasks/R2R/eval.py`` measures paths on the connectivity graph, each edge weighted by the
straight-line distance between its two viewpoints, with networkx's shortest paths; so do we.
Only ``forward`` moves the robot between viewpoints, so a path's length counts metres moved
between viewpoints and a turn in place counts nothing (docs/navigation.md §9).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from gvdn.world.house import House


def viewpoint_graph(house: House) -> nx.Graph:
    """The unobstructed edges between viewpoints, weighted by their distance in metres."""
    graph = nx.Graph()
    graph.add_nodes_from(range(house.n_viewpoints))
    for v, vp in enumerate(house.viewpoints):
        for other in vp.neighbors:
            u = house.viewpoint_index[other]
            graph.add_edge(v, u, weight=math.dist(vp.position, house.viewpoints[u].position))
    return graph


def geodesic_m(house: House) -> NDArray[np.float64]:
    """``(viewpoints, viewpoints)`` shortest-path distances in metres (inf: unreachable), cached
    on the house."""
    if "geodesic_m" not in house.cache:
        table = nx.floyd_warshall_numpy(viewpoint_graph(house), nodelist=range(house.n_viewpoints))
        house.cache["geodesic_m"] = np.asarray(table, dtype=np.float64)
    return house.cache["geodesic_m"]
