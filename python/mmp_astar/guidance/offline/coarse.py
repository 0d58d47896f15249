"""The offline LLM stand-in ``coarse``: waypoints from a search on a coarse
abstraction of the grid (deterministic, no network, no key; docs/design.md section 8).

``CoarseGuide``
    Abstracts the map into blocks of ``block`` x ``block`` cells. A block
    whose free cells fall apart into several pieces (a wall through it) gives
    one abstract node per piece: the nodes are (block, component) pairs, the
    components labelled with the search's own moves restricted to the block
    (HPA*-style). Two nodes of neighbouring blocks are joined exactly when a
    free cell of one is one legal move from a free cell of the other, so a
    one-cell gap is kept and a wall splitting a block is never crossed:
    the abstract graph is connected exactly where the grid is. Each node gets
    a representative cell (the most open cell of the component, then the one
    nearest its centroid) and each edge a portal (the most open crossing, then
    the one nearest the middle of the shared border). The node route comes
    from a route table built with the abstraction, once per map (a Dijkstra
    from every node, edge cost = distance between representatives; maps of
    at most ``ROUTE_TABLE_MAX_NODES`` nodes) when ``route_table=True``; by
    default (and on a bigger map) an A* over the nodes per query: the table
    pays back only after about 1,400 queries on one map, never on one (design.md
    section 8.5). Built eagerly, not on a map's second query, so that the routes and counts do not depend on the
    order in which threads reach a map; its cell route is start -> the portal cells of its
    edges -> goal (the Proposal's ``route``). Line-of-sight string pulling keeps only
    its turning points; those closer than ``rep_clearance`` free cells to a
    wall (default 0: none) are nudged to the nearest open cell within
    ``block`` cells that keeps the chain of free segments; points near the
    start or goal or nearly collinear are dropped (only where their
    neighbours see each other), and the first ``max_waypoints`` are emitted
    (default: all). A goal in straight sight of the start costs one line
    check and gives no waypoint.
    It returns the LLM slot's ``Proposal`` (guidance/stages.py).
    ``guide_operations`` (per query) = coarse A* pops (stale pops included) or
    route-table entries read + straight-line checks made while pulling,
    nudging and thinning the route (each counted as one operation, though it
    walks the cells of the segment); ``guide_storage`` = abstract nodes generated.
    ``guide_build_operations`` (once per map, reused by every query on it while the
    map stays in the guide's cache) = one per free cell labelled + one per
    abstract edge + the route table's Dijkstra pops.
    The abstraction is built by the core (``_core.BlockAbstraction``,
    cpp/src/block_abstraction.cpp) and kept with the map's Grid, so every
    guide and query on that Grid shares one build.
    Memory: about 11 bytes per cell at the peak of the build at block 6 (int32
    labels, int8 gap, a byte of row distances, the edges), ~9 held afterwards
    (``perf/bench_guide_memory.py``).

The guide's seams are modules of their own: the abstraction and the per-map
cache (``coarse_abstraction``), route shaping (``coarse_shape``) and the block
corridor (``coarse_corridor``); their public names are importable from here.

Defaults: every turning point is emitted; docs/benchmarks.md ("Guidance against
weighted A*") has the measurement behind that choice.
"""

from __future__ import annotations

import copy
import math
from typing import Optional, Tuple

import numpy as np

from ... import _core
from ...errors import InputError
from ..stages import Proposal
from .coarse_abstraction import ROUTE_TABLE_MAX_NODES as ROUTE_TABLE_MAX_NODES  # importable from here, as before
from .coarse_abstraction import AbstractionCache, _Abstraction, check_memory, free_point, map_of
from .coarse_abstraction import all_pairs_routes as all_pairs_routes
from .coarse_corridor import MAX_CORRIDOR_BLOCK, MAX_CORRIDOR_RING, BlockCorridor, block_corridor, check_corridor_args
from .coarse_shape import RouteShaping, cell_route
from .grid import Point, _check_diagonal

__all__ = ["BlockCorridor", "CoarseGuide", "MAX_CORRIDOR_BLOCK", "MAX_CORRIDOR_RING"]

# Filled from perf/bench_offline_guides.py before the decay schedules existed
# (defaults then: max_waypoints 1, rep_clearance 1, min_clearance 1, segments
# checked); the current defaults are measured in docs/benchmarks.md.

_ALL = 1 << 30  # max_waypoints None: every turning point


class CoarseGuide(RouteShaping):
    """LLM stand-in: waypoints from an A* over a (block, component) abstraction of the map.

    ``block``: block side in cells. ``max_waypoints``: at most this many
    waypoints (the first ones along the route). ``min_separation``: turning
    points closer than this (cells, Euclidean) to the start or the goal are
    dropped. ``min_turn_deg``: a turning point whose route turns by less
    than this is dropped when the straight segment past it is free.
    ``rep_clearance``: representatives prefer cells with this many free cells
    to the nearest wall (match the clearance filter's ``min_clearance``).
    ``diagonal``: the main search's move rule (always | no-corner-cut | never).
    ``memory_limit``: bytes the map's build may take (default: the memory
    available now); a map whose build may need more (the core's bound against
    the block side, ``_core.abstraction_bytes``) is an InputError before any work.
    """

    name = "coarse"

    def __init__(
        self,
        block: int = 6,
        max_waypoints: Optional[int] = None,
        *,
        min_separation: float = 4.0,
        min_turn_deg: float = 20.0,
        rep_clearance: int = 0,
        diagonal: str = "always",
        cache_size: int = 8,
        route_table: bool = False,
        memory_limit: Optional[int] = None,
    ):
        if int(block) != block or block < 1:
            raise InputError(f"block must be a positive integer, got {block!r}")
        if max_waypoints is not None and (int(max_waypoints) != max_waypoints or max_waypoints < 0):
            raise InputError(f"max_waypoints must be a non-negative integer or None (all), got {max_waypoints!r}")
        if min_separation < 0 or not math.isfinite(min_separation):
            raise InputError(f"min_separation must be >= 0, got {min_separation!r}")
        if not 0 <= min_turn_deg <= 180:
            raise InputError(f"min_turn_deg must be in [0, 180], got {min_turn_deg!r}")
        if int(rep_clearance) != rep_clearance or not 0 <= rep_clearance <= 100:
            raise InputError(f"rep_clearance must be an integer in 0..100, got {rep_clearance!r}")
        self.block = int(block)
        self.max_waypoints = None if max_waypoints is None else int(max_waypoints)
        self.min_separation = float(min_separation)
        self.min_turn_deg = float(min_turn_deg)
        self.rep_clearance = int(rep_clearance)
        self.route_table = bool(route_table)
        self.memory_limit = memory_limit  # bytes; None = what the machine has available now
        self.diagonal = _check_diagonal(diagonal)
        self._cache = AbstractionCache(cache_size)  # shared by with_max_waypoints' copies

    def __repr__(self) -> str:
        return (
            f"CoarseGuide(block={self.block}, max_waypoints={self.max_waypoints}, "
            f"min_separation={self.min_separation:g}, min_turn_deg={self.min_turn_deg:g}, "
            f"rep_clearance={self.rep_clearance}, diagonal={self.diagonal!r})"
        )

    # The abstraction depends on the map only: reuse it across queries of one map.
    def _abstraction(self, scene_or_occupancy, block: Optional[int] = None) -> Tuple[_Abstraction, bool]:
        """The map's abstraction and whether this guide had it already
        (``block``: another block side than the guide's, a corridor's own)."""
        grid, occ = map_of(scene_or_occupancy)
        return self._abstraction_of(grid, occ, block)

    def _abstraction_of(
        self,
        grid: _core.Grid,
        occ: Optional[np.ndarray],
        block: Optional[int] = None,
        costs: Optional[_core.CellCosts] = None,
    ) -> Tuple[_Abstraction, bool]:
        """``_abstraction`` of a map read by ``map_of``: built by ``grid`` (the
        map's own Grid: its abstraction cache is shared with every other guide
        on that Grid, or one made from ``occ``) after the memory check;
        ``costs``: of the cells they leave free (a corridor's on travel costs)."""
        side = self.block if block is None else block

        def make() -> _Abstraction:
            check_memory(self.memory_limit, (grid.height, grid.width), side)
            return _Abstraction(grid, side, self.diagonal, self.rep_clearance, self.route_table, costs=costs)

        return self._cache.get(grid, occ, side, make, costs=costs)

    def with_max_waypoints(self, max_waypoints: Optional[int]) -> "CoarseGuide":
        """This guide emitting at most ``max_waypoints`` (None: all), sharing its
        per-map abstractions (the methods /wpN of one run build each map once)."""
        if max_waypoints is not None and (int(max_waypoints) != max_waypoints or max_waypoints < 0):
            raise InputError(f"max_waypoints must be a non-negative integer or None (all), got {max_waypoints!r}")
        other = copy.copy(self)  # shallow: one _cache
        other.max_waypoints = None if max_waypoints is None else int(max_waypoints)
        return other

    def propose(self, scene_or_occupancy, start, goal, *, max_waypoints: Optional[int] = None) -> Proposal:
        """Waypoints for one query (``max_waypoints`` overrides the guide's own);
        the LLM slot's stage ``coarse``."""
        grid, occ = map_of(scene_or_occupancy)
        start = free_point(grid, occ, start, "start")
        goal = free_point(grid, occ, goal, "goal")
        if start == goal:
            return Proposal([], note="start equals goal: no waypoints needed", route=[start])
        limit = self.max_waypoints if max_waypoints is None else int(max_waypoints)
        if limit is None:
            limit = _ALL
        if limit < 0:
            raise InputError(f"max_waypoints must be >= 0, got {max_waypoints!r}")
        ab, cached = self._abstraction_of(grid, occ)
        stats = {
            "nodes": ab.n,
            "edges": ab.n_edges,
            "cells_labelled": ab.cells_labelled,
            "abstraction_cached": int(cached),
        }
        # In sight of each other: the route is the straight segment, nothing to
        # turn around. One line check instead of a coarse search and a pull
        # (on open queries, where A* itself is cheap, that work was most of the cost).
        # segment_free lets a line pass a corner, as only the 'always' move rule does.
        if self.diagonal == "always" and _core.segment_free(grid, start, goal):
            stats["segment_checks"] = 1
            return Proposal(
                [],
                guide_operations=1,
                guide_build_operations=ab.build_operations,
                note="goal in sight of the start: no waypoints needed",
                route=[start, goal],
                stats=stats,
            )
        s_node = int(ab.label[start[1], start[0]])
        g_node = int(ab.label[goal[1], goal[0]])

        if ab.route_table is not None:
            route_nodes, pops, generated = ab.table_route(s_node, g_node)
        else:
            # The core's A* over abstract nodes (cpp/src/coarse_route.cpp: positions the
            # representatives, the start and goal cells for their nodes; OPEN by (f, g, node);
            # stale pops counted): (node route or None, pops, nodes generated).
            route_nodes, pops, generated = ab.core.coarse_route(s_node, g_node, start, goal)
        stats["coarse_pops"] = pops
        stats["coarse_generated"] = generated
        if route_nodes is None:
            return Proposal(
                [],
                guide_operations=pops,
                guide_build_operations=ab.build_operations,
                note=f"goal unreachable from start on the coarse map (block {self.block}): no waypoints",
                guide_storage=generated,
                stats=stats,
            )
        route = cell_route(ab, route_nodes, start, goal)

        checks = [0]

        def free_seg(a: Point, b: Point) -> bool:
            checks[0] += 1
            return _core.segment_free(grid, a, b)

        turns = self._string_pull(route, free_seg)
        # Only the turning points that can be emitted are worth nudging (the
        # nudge's line checks were ~80% of the guide's per-query work); one
        # spare, since thinning may drop the first.
        turns = self._nudge(ab, turns, free_seg, limit=limit + 1)
        waypoints = self._thin(turns, start, goal, free_seg)[:limit]
        stats["segment_checks"] = checks[0]
        stats["turning_points"] = len(turns) - 2
        ops = pops + checks[0]
        route_work = "route-table reads" if ab.route_table is not None else "coarse pops"
        note = (
            f"coarse route over {len(route_nodes)} of {ab.n} (block, component) nodes "
            f"(block {self.block}); {len(turns) - 2} turning points, {len(waypoints)} kept "
            f"(max {'all' if limit >= _ALL else limit}); work: {pops} {route_work} + {checks[0]} line checks"
            f"{'' if cached else f'; map abstraction built ({ab.build_operations} operations)'}"
        )
        return Proposal(
            waypoints,
            guide_operations=ops,
            guide_build_operations=ab.build_operations,
            note=note,
            guide_storage=generated,
            route=route,
            stats=stats,
        )

    def corridor(
        self,
        scene_or_occupancy,
        start,
        goal,
        ring: int = 1,
        block: Optional[int] = None,
        costs: Optional[_core.CellCosts] = None,
    ) -> BlockCorridor:
        """The block corridor of one query: the nodes of the coarse route from
        start to goal (the route ``propose`` follows, without its line checks:
        no shortcut for a goal in sight) and ``ring`` rings (0..MAX_CORRIDOR_RING)
        of neighbouring nodes, found breadth first over the abstract graph
        (each ring reads the neighbour lists of the nodes the last one added).
        ``block``: the abstraction's block side (1..MAX_CORRIDOR_BLOCK; default
        the guide's own), built once per map and side. ``costs``: the travel
        costs the search reads (a CellCosts of the map): the abstraction is
        then of the cells they leave free (a robot's inflated zone is a wall
        to it), built once per map, side and costs. The search it is for
        falls back to the full map when the goal is not reached inside
        (design.md section 5.8)."""
        side = check_corridor_args(ring, block)
        if costs is not None and not isinstance(costs, _core.CellCosts):
            raise InputError(f"corridor costs must be a CellCosts of the map, got {type(costs).__name__}")
        grid, occ = map_of(scene_or_occupancy)
        start = free_point(grid, occ, start, "start")
        goal = free_point(grid, occ, goal, "goal")
        # The map's own Grid builds it (as for propose): no second Grid, one cache per map.
        ab, _ = self._abstraction_of(grid, occ, side, costs)
        if costs is not None:  # a cell the costs block is in no node: the search's own words
            for (x, y), what in ((start, "start"), (goal, "goal")):
                if ab.label[y, x] < 0:
                    raise InputError(f"{what} ({x}, {y}) costs inf (blocked)")
        return block_corridor(ab, start, goal, int(ring))

    def native_corridor(self, diagonal: str) -> bool:
        """Whether a corridor search with this move rule may run as one native
        call (``CorridorSpec``) with this guide's counts: no route table (the
        core has none) and the guide's move rule (the core builds the
        abstraction with the search's)."""
        return not self.route_table and self.diagonal == diagonal

    def corridor_abstraction(self, scene_or_occupancy, block: Optional[int] = None) -> None:
        """The map's abstraction for a ``CorridorSpec`` search, in this guide's
        cache (its memory guard, its bound on the maps kept): the core then
        reads it from the map's Grid."""
        side = check_corridor_args(0, block)
        grid, occ = map_of(scene_or_occupancy)
        self._abstraction_of(grid, occ, side)

    @staticmethod
    def _table_route(ab: _Abstraction, s: int, g: int):
        """The node route from the map's route table (``_Abstraction.table_route``)."""
        return ab.table_route(s, g)
