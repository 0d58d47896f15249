"""The coarse guide's block corridor (``CoarseGuide.corridor``, docs/design.md
section 5.8): the coarse route's nodes and rings of their neighbours, the
core's ``corridor=(labels, allowed)`` search option.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ... import _core
from ...errors import InputError
from .coarse_abstraction import _Abstraction
from .grid import Point

# The most rings of neighbouring nodes a corridor takes (CoarseGuide.corridor)
# and the largest block side it may ask for (a bigger block is one node for a
# whole small map: no corridor at all): the core's (cpp/include/mmp/coarse_route.hpp).
MAX_CORRIDOR_RING: int = _core.MAX_CORRIDOR_RING
MAX_CORRIDOR_BLOCK: int = _core.MAX_CORRIDOR_BLOCK


@dataclass(frozen=True)
class BlockCorridor:
    """A block corridor for one query (``CoarseGuide.corridor``), the core's
    ``corridor=(labels, allowed)`` search option (design.md section 5.8).

    ``labels``: the map's per-cell node labels (blocked cells -1) in the
    core's layout, built once per map and cached with its abstraction;
    ``label_array``: the same labels as a read-only int32 array [y, x]. ``allowed``: the node ids of the
    corridor (sorted): the coarse route's nodes and ``ring`` rings of their
    neighbours in the abstract graph. ``route_nodes``: the route's length in
    nodes (0: no coarse route; the corridor is then the start's and the goal's
    nodes, and the search falls back to the full map). ``guide_operations``:
    the per-query work, counted as ``propose`` counts it (route-table entries
    read, or coarse A* pops) plus one per adjacency entry read for the rings;
    ``guide_build_operations``: the map's abstraction build (paid once per map).
    """

    labels: _core.BlockLabels
    label_array: np.ndarray
    allowed: Tuple[int, ...]
    ring: int
    block: int  # the abstraction's block side
    route_nodes: int
    guide_operations: int
    guide_build_operations: int
    nodes: int  # the map's abstract nodes

    @property
    def search_option(self) -> Tuple[_core.BlockLabels, Tuple[int, ...]]:
        """``mmp_astar.search(..., corridor=corridor.search_option)``."""
        return self.labels, self.allowed


def check_corridor_args(ring, block) -> Optional[int]:
    """``ring`` checked (0..MAX_CORRIDOR_RING) and ``block`` as an int or None
    (1..MAX_CORRIDOR_BLOCK), else InputError."""
    if isinstance(ring, bool) or not isinstance(ring, (int, np.integer)) or not 0 <= ring <= MAX_CORRIDOR_RING:
        raise InputError(f"corridor ring must be an integer in 0..{MAX_CORRIDOR_RING}, got {ring!r}")
    if block is None:
        return None
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or not 1 <= block <= MAX_CORRIDOR_BLOCK:
        raise InputError(f"corridor block must be an integer in 1..{MAX_CORRIDOR_BLOCK}, got {block!r}")
    return int(block)


def block_corridor(ab: _Abstraction, start: Point, goal: Point, ring: int) -> BlockCorridor:
    """The corridor of one query on ``ab`` (start and goal checked free). The
    route and its rings are the core's (cpp/src/coarse_route.cpp), as
    mmp_plan --corridor finds them; the route table stays here."""
    if ab.route_table is None:
        allowed, route_nodes, work = ab.core.corridor(start, goal, ring)
    else:
        s_node = int(ab.label[start[1], start[0]])
        g_node = int(ab.label[goal[1], goal[0]])
        route, work, _ = ab.table_route(s_node, g_node)
        allowed, ring_work = ab.core.corridor_rings(route if route is not None else [s_node, g_node], ring)
        work += ring_work
        route_nodes = 0 if route is None else len(route)
    # The frozen dataclass's own __init__ sets each field through
    # object.__setattr__ (a tenth of the guide's per-query time on small
    # maps); the fields go into the new instance's dict at once instead.
    out = object.__new__(BlockCorridor)
    out.__dict__.update(
        labels=ab.block_labels(),
        label_array=ab.label_array,
        allowed=allowed,
        ring=ring,
        block=ab.block,
        route_nodes=route_nodes,
        guide_operations=work,
        guide_build_operations=ab.build_operations,
        nodes=ab.n,
    )
    return out
