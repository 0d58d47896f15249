"""The coarse guide's map abstraction: a thin view of the core's
``BlockAbstraction`` (cpp/src/block_abstraction.cpp, docs/design.md section
8.5), the optional all-pairs route table, and the guide's per-map cache of
them (``AbstractionCache``).

A map given as a Grid (or a Scene, whose occupancy is its grid's cells) is
known by the grid's ``cells_version``: its identity and a count of the writes
to its cells, so a query on an unchanged map costs no pass over the cells.
A bare array (which the caller may write in place, unseen) and a grid with a
writable view open (writes through it are counted only when it closes) are
known by a digest of their cells instead.
"""

from __future__ import annotations

import hashlib
import heapq
import math
import threading
from typing import Dict, List, Optional, Tuple

import numpy as np

from ... import _core
from ...errors import InputError
from ...maps import Scene
from ...search import check_free
from .grid import Point, _occupancy_of

# The all-pairs coarse route table (n x n int32) is built for maps with at most
# this many abstract nodes (4 MiB); bigger maps search the coarse graph per query.
ROUTE_TABLE_MAX_NODES = 1024


class _Adjacency:
    """Neighbour lists of the abstract graph: the core's CSR arrays (int64
    offsets, int32 targets; read-only views, no copy). ``adj[u]`` is the
    sorted list of u's neighbours."""

    def __init__(self, core: _core.BlockAbstraction):
        self.indptr = core.adj_offsets
        self.indices = core.adj_targets

    def __len__(self) -> int:
        return self.indptr.size - 1

    def __getitem__(self, u: int) -> List[int]:
        return self.indices[self.indptr[u] : self.indptr[u + 1]].tolist()

    def __iter__(self):
        return (self[u] for u in range(len(self)))


class _Portals:
    """portal[(u, v)] (u < v): the crossing ((x, y) in u, (x, y) in v) of the
    core's edge (u, v); KeyError if there is none."""

    def __init__(self, core: _core.BlockAbstraction):
        self._core = core

    def __getitem__(self, uv: Tuple[int, int]) -> Tuple[Point, Point]:
        return self._core.portal(int(uv[0]), int(uv[1]))


class _Points:
    """An (n, 2) int32 array read as (x, y) tuples."""

    def __init__(self, xy: np.ndarray):
        self.xy = xy

    def __len__(self) -> int:
        return self.xy.shape[0]

    def __getitem__(self, i: int) -> Point:
        return int(self.xy[i, 0]), int(self.xy[i, 1])


def all_pairs_routes(n: int, rep, adj) -> Tuple[np.ndarray, int]:
    """toward[g, u] = the next node from u on a shortest coarse route to g
    (-1: unreachable; edge cost = distance between representatives ``rep[u]``;
    neighbours ``adj[u]``), by a Dijkstra from every node; returns the table
    and the pops it took."""
    weighted = [[(v, math.hypot(rep[u][0] - rep[v][0], rep[u][1] - rep[v][1])) for v in adj[u]] for u in range(n)]
    toward = np.full((n, n), -1, dtype=np.int32)
    pops = 0
    for g in range(n):
        dist = {g: 0.0}
        row = toward[g]
        row[g] = g
        heap = [(0.0, g)]
        done = set()
        while heap:
            d, u = heapq.heappop(heap)
            pops += 1
            if u in done:
                continue
            done.add(u)
            for v, w in weighted[u]:
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    row[v] = u  # from v, step to u on the way to g
                    heapq.heappush(heap, (nd, v))
    return toward, pops


class _Abstraction:
    """(block, component) nodes of one map, their adjacency and representatives:
    a thin view of the core's ``BlockAbstraction`` (cpp/src/block_abstraction.cpp,
    design.md section 8.5), which the map's Grid builds once per parameter set
    and keeps for every later query on it, plus the optional route table.

    Build work, counted as a search counts it: one operation per free cell
    labelled (a flood fill pops each once) and one per abstract edge given its
    portal (``build_operations``). Memory: the core keeps 4 bytes a padded cell
    of labels and 1 of gap; the arrays here are read-only views of its own."""

    def __init__(
        self,
        grid,
        block: int,
        diagonal: str,
        rep_clearance: int,
        route_table: bool = False,
        costs: Optional[_core.CellCosts] = None,
    ):
        if not isinstance(grid, _core.Grid):  # an occupancy array [y, x]
            grid = _core.Grid(np.ascontiguousarray(grid, dtype=bool))
        # With costs: the cells they leave free (a robot's inflated zone is a wall).
        core = grid.block_abstraction(block, diagonal=diagonal, rep_clearance=rep_clearance, costs=costs)
        self.core = core
        self.costs = costs  # kept: the cache knows them by their identity
        self._grid = grid
        self.shape = (core.height, core.width)
        self.block = block
        self.label = core.labels  # int32 [y, x], -1 on blocked cells
        # The same labels read-only, handed to every corridor of this map.
        self.label_array = core.labels.view()
        self.label_array.flags.writeable = False
        self.n = core.node_count
        self.cells_labelled = core.cells_labelled
        self.gap_map = core.gap  # int8 [y, x], Chebyshev gap capped at max(rep_clearance, 1)
        self.n_edges = core.edge_count
        self.adj = _Adjacency(core)
        self.portal = _Portals(core)
        self.build_operations = core.build_operations
        self.rep = _Points(core.reps)
        self.route_table: Optional[np.ndarray] = None
        self._lock = threading.Lock()
        if route_table:
            self.add_route_table()

    def release(self) -> None:
        """Let the Grid go of this abstraction (a guide evicting the map from its
        cache): the bench keeps every map of a dataset, and their grids would
        otherwise keep every abstraction for the whole run."""
        self._grid.release_block_abstraction(self.core)

    def block_labels(self) -> _core.BlockLabels:
        """``label`` in the core's layout (``BlockLabels``): the abstraction's own
        labels, no copy; one per map, shared by every query on it (design.md
        section 5.8)."""
        return self.core.block_labels

    def add_route_table(self) -> None:
        """Build the all-pairs route table (maps of at most ROUTE_TABLE_MAX_NODES
        nodes); its pops join the map's build work."""
        with self._lock:  # the bench's worker threads share one guide and its maps
            if self.route_table is None and self.n <= ROUTE_TABLE_MAX_NODES:
                table, table_pops = all_pairs_routes(self.n, self.rep, self.adj)
                self.build_operations += table_pops
                self.route_table = table

    def table_route(self, s: int, g: int):
        """The node route from the map's route table: one operation per table
        entry read (the search behind it was paid once, in the map's build)."""
        assert self.route_table is not None  # only called for a map that has one
        toward = self.route_table[g]
        if toward[s] < 0:
            return None, 1, 0
        route = [s]
        while route[-1] != g:
            route.append(int(toward[route[-1]]))
        return route, len(route), len(route)


def map_of(scene_or_occupancy) -> Tuple[_core.Grid, Optional[np.ndarray]]:
    """(the map's Grid, its cells as a bool array [y, x] or None). None: the
    Grid is the map's own (a Grid, or a Scene-like object's ``grid`` of its
    occupancy's shape), read in place; an array (or an object without a
    grid) comes back with a Grid made from it here."""
    obj = scene_or_occupancy
    if isinstance(obj, _core.Grid):
        return obj, None
    if isinstance(obj, Scene):  # its occupancy is a view of its grid's cells
        return obj.grid, None
    grid = getattr(obj, "grid", None)
    if isinstance(grid, _core.Grid) and not isinstance(obj, np.ndarray):
        occ = getattr(obj, "occupancy", None)
        if occ is not None and np.shape(occ) == (grid.height, grid.width):
            return grid, None
    occ, grid = _occupancy_of(obj)
    return grid, occ


def free_point(grid: _core.Grid, occ: Optional[np.ndarray], p, what: str) -> Point:
    """``p`` checked inside the map and free (``map_of``'s grid and cells), as
    ``check_free`` checks it, with its one message; a pair of ints on a free
    cell of the grid is answered without the general coercion (the
    guide's per-query cost on small maps was mostly such checks)."""
    if occ is None and type(p) is tuple and len(p) == 2:
        x, y = p
        if type(x) is int and type(y) is int and 0 <= x < grid.width and 0 <= y < grid.height:
            if not grid.blocked(x, y):
                return p
    return check_free(grid if occ is None else occ, p, what)


class AbstractionCache:
    """A guide's abstractions, one per (map, block side), the ``size`` most
    recent kept (0: none); what it lets go of, the Grid lets go of too (the
    guide's cache bounds the maps kept). Thread-safe: threads sharing a guide
    build each map once."""

    def __init__(self, size: int):
        self.entries: Dict[tuple, _Abstraction] = {}
        self.lock = threading.Lock()
        self.size = int(size)

    @staticmethod
    def key(grid: _core.Grid, occ: Optional[np.ndarray], block: int) -> tuple:
        """The map's key: its Grid's identity and write count where the Grid is
        the map's own and no writable view of it is open; else a digest of the
        cells read in place (32 bytes of BLAKE2b make a collision negligible)."""
        version = grid.cells_version if occ is None else None
        if version is not None:
            return ("grid", version, block)
        if occ is None:  # a writable view is open: the cells themselves say what the map is
            occ = np.ascontiguousarray(grid.occupancy_view(writeable=False))
        return ("cells", occ.shape, block, hashlib.blake2b(occ.data.cast("B"), digest_size=32).digest())

    def get(
        self,
        grid: _core.Grid,
        occ: Optional[np.ndarray],
        block: int,
        make,
        costs: Optional[_core.CellCosts] = None,
    ) -> Tuple[_Abstraction, bool]:
        """(the map's abstraction, whether it was cached); ``make()`` builds it
        on a miss (checks first, then the build). ``costs``: one built with
        them, known by their identity (the entry holds them, so no other
        costs take it while it is kept)."""
        key = self.key(grid, occ, block) + (("costs", id(costs)) if costs is not None else ())
        with self.lock:
            ab = self.entries.get(key)
            if ab is not None:
                return ab, True
            ab = make()
            if self.size > 0:
                if len(self.entries) >= self.size:
                    self.entries.pop(next(iter(self.entries))).release()
                self.entries[key] = ab
            else:
                ab.release()
            return ab, False

    def values(self):
        return self.entries.values()

    def __len__(self) -> int:
        return len(self.entries)


def check_memory(memory_limit: Optional[int], shape: Tuple[int, int], block: int) -> None:
    """Refuse a map whose build needs more than the limit (None: the memory
    available now), before any work: the core's bound of a build against its
    block side (the one rule, block_abstraction.hpp, which mmp_plan --corridor
    applies too)."""
    limit = memory_limit if memory_limit is not None else _core.available_memory()
    h, w = shape
    try:
        _core.check_abstraction_memory(w, h, block, limit)
    except InputError as exc:
        raise InputError(f"the coarse guide: {exc}: use --llm none or a model provider") from None
