"""The Python entry to the native search: arrays, grids or scenes in,
SearchResult out. Three entry points, one set of options with one meaning
(``options.SearchOptions``, the core's SearchOptions; docs/design.md 5.3):

- ``search(map, start, goal, waypoints=None, **options)``: one query;
- ``Searcher(map, **options).search(start, goal, waypoints=None, **options)``:
  many queries on one map, the pools reused, ``cancel()`` from another thread;
- ``search_batch(map, [(start, goal, waypoints), ...], threads=0, **options)``:
  many queries on a thread pool.

The three give identical results for identical inputs (tests/core/test_search_api.py).
Options may come as keywords or as ``options=SearchOptions(...)`` (keywords
win). Defaults: a waypoint list without alpha is the paper's MMP-A* (alpha
0.7, per-switch); the map's own move rule (``Scene.diagonal_convention``);
mode "fast" (``mode="reference"`` for the paper's counts).
"""

from __future__ import annotations

from typing import Callable, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from .errors import InputError
from .grids import as_grid  # noqa: F401  (the one coercion; search.as_grid is its old name)
from .options import (  # noqa: F401  (the vocabularies, re-exported where callers read them)
    COMPAT_MODES,
    DECAYS,
    DIAGONALS,
    HEURISTICS,
    MODES,
    CorridorSpec,
    SearchOptions,
)

Point = Tuple[int, int]
GridLike = Union[np.ndarray, _core.Grid]


def as_point(p, what: str) -> Point:
    """(x, y) as two integers, or InputError naming ``what``: the one point
    coercion. Python or NumPy integers, or floats with a whole value (3.0, as
    JSON may give); never a bool, a fraction or a non-finite number."""
    try:
        x, y = p
        coords = []
        for v in (x, y):
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError
            if int(v) != v:
                raise ValueError
            coords.append(int(v))
    except (TypeError, ValueError, OverflowError):  # OverflowError: int(inf)
        raise InputError(f"{what} must be an (x, y) pair of integers, got {p!r}") from None
    return coords[0], coords[1]


def cell_problem(occupancy, p, what: str) -> Optional[Tuple[str, str]]:
    """(reason, message) when ``p`` is outside the map or on a blocked cell,
    else None. ``occupancy``: a bool array [y, x], a Grid or a Scene. The
    reasons ("start outside the map", "goal blocked", ...) are the ones a
    benchmark row reports."""
    x, y = as_point(p, what)
    if isinstance(occupancy, _core.Grid):  # its occupancy property is a copy: ask the cell
        w, h = occupancy.width, occupancy.height
        blocked = lambda: occupancy.blocked(x, y)  # noqa: E731
    else:
        occ = occupancy if isinstance(occupancy, np.ndarray) else np.asarray(occupancy.occupancy)
        h, w = occ.shape
        blocked = lambda: bool(occ[y, x])  # noqa: E731
    if not (0 <= x < w and 0 <= y < h):
        return (f"{what} outside the map", f"{what} ({x}, {y}) is outside the {w} x {h} map")
    if blocked():
        return (f"{what} blocked", f"{what} ({x}, {y}) is on a blocked cell")
    return None


def check_free(occupancy, p, what: str) -> Point:
    """``p`` as (x, y) when it is inside the map and free, else InputError:
    the one start/goal check every stage and the benchmark use."""
    problem = cell_problem(occupancy, p, what)
    if problem is not None:
        raise InputError(problem[1])
    return as_point(p, what)


def llm_astar_waypoints(
    occupancy, start: Point, goal: Point, waypoints: Iterable[Point]
) -> Tuple[List[Point], List[Point]]:
    """Compat llm-astar rule 2: (kept, dropped) as the published LLM-A* code
    filters model waypoints. Kept are the waypoints between start and goal of
    its target list (a waypoint on a barrier's end cell stays; duplicates stay).
    A Scene's barrier lists give its obstacle set; for an array or Grid it is
    the blocked cells."""
    return _core.llm_astar_waypoints(
        as_grid(occupancy),
        getattr(occupancy, "horizontal_barriers", []),
        getattr(occupancy, "vertical_barriers", []),
        as_point(start, "start"),
        as_point(goal, "goal"),
        [as_point(w, f"waypoint {i}") for i, w in enumerate(waypoints, 1)],
    )


def check_compat(occupancy, compat: Optional[str]) -> str:
    """The compat mode's name; InputError when a barrier Scene was loaded in
    another mode (its grid would then mix the two map models)."""
    compat = _core.parse_compat(compat or "off")
    loaded = getattr(occupancy, "compat", compat)
    if getattr(occupancy, "barrier_source", "") == "barriers" and loaded != compat:
        raise InputError(
            f"{getattr(occupancy, 'name', 'the map')} was loaded with compat {loaded!r}, "
            f"searched with compat {compat!r}: load it with compat={compat!r}"
        )
    return compat


def _points(points: Iterable[Point], what: str) -> List[Point]:
    return [as_point(w, f"{what} {i}") for i, w in enumerate(points, 1)]


# The entry points' own argument names, for the nearest-name hint of an unknown keyword.
_ENTRY_ARGS = ("waypoints", "options", "threads", "start", "goal", "queries")


def _point(p, what: str) -> Point:
    """``as_point``, a pair of Python ints passed through as it is (the
    corridor searcher's per-query cost on small maps is mostly such checks)."""
    if type(p) is tuple and len(p) == 2 and type(p[0]) is int and type(p[1]) is int:
        return p
    return as_point(p, what)


def _corridor_searcher(grid: _core.Grid, opts: SearchOptions) -> _core.CorridorSearcher:
    """The core's searcher of ``opts.corridor`` (a CorridorSpec) with these
    options: route, corridor and search in one native call (design.md 5.8)."""
    spec = opts.corridor
    assert isinstance(spec, CorridorSpec)
    return _core.corridor_searcher(
        grid,
        ring=spec.ring,
        block=spec.block,
        rep_clearance=spec.rep_clearance,
        **opts.core_keywords(guided=False),
    )


def _one(run: Callable[..., _core.SearchResult], occupancy, opts: SearchOptions, start, goal, waypoints):
    """One query, as all three entry points run it (``run``: a core search of
    (start, goal, waypoints, **keywords)): compat's waypoint filter for a
    guided query, the core's drop of blocked waypoints otherwise; a
    CorridorSpec's query in one native call (no waypoints)."""
    s, g = as_point(start, "start"), as_point(goal, "goal")
    if isinstance(opts.corridor, CorridorSpec):
        if waypoints is not None:
            raise InputError("a CorridorSpec corridor searches without waypoints (A* or weighted A* only)")
        return _corridor_searcher(as_grid(occupancy), opts).search(s, g)
    guided = waypoints is not None
    points = _points(waypoints or (), "waypoint")
    if opts.compat == "off" or not guided:
        return run(s, g, points, **opts.core_keywords(guided=guided))
    kept, dropped = llm_astar_waypoints(occupancy, s, g, points)
    result = run(s, g, kept, **opts.core_keywords(guided=True))
    result.dropped_waypoints = dropped
    return result


def search(
    occupancy: GridLike,
    start: Point,
    goal: Point,
    waypoints: Optional[Iterable[Point]] = None,
    *,
    options: Optional[SearchOptions] = None,
    **keywords,
) -> _core.SearchResult:
    """Plan one query. No waypoints = A*; waypoints = MMP-A* (alpha 0.7 by
    default); ``alpha=1`` = LLM-A*. Keywords: the fields of ``SearchOptions``.

    ``occupancy`` is a bool array [y, x] (the array is the map: no border is
    added), a Grid, or a Scene (whose move rule is the default ``diagonal``).
    Raises InputError for a start or goal outside the map or blocked,
    waypoints outside the map, a bad option value; TypeError for an unknown
    keyword. Waypoints on blocked cells are dropped (``result.dropped_waypoints``).

    ``compat="llm-astar"``: a waypoint list, even an empty one, makes this the
    published LLM-A* (or MMP-A*): the waypoints are filtered as that code does
    (``llm_astar_waypoints``; its drops are ``result.dropped_waypoints``) and
    with none left the goal stays the target, f = g + 2h. ``waypoints=None``
    is A* in either mode.

    A bound (``max_operations``, ``time_limit``, ``cancel``) that stops the
    search gives ``found`` False, ``result.stopped`` the reason, and the
    counts so far.

    ``costs=`` (an array [y, x] or a CellCosts; a Grid's own otherwise): a
    move costs its step length times the entered cell's cost, ``inf``
    blocks a cell; ``result.cost`` is the path's cost, ``result.length``
    stays its Euclidean length.
    """
    opts = SearchOptions.of(options, keywords, "search", _ENTRY_ARGS).with_map(occupancy)
    check_compat(occupancy, opts.compat)
    grid = as_grid(occupancy)
    opts = opts.with_costs_for(grid)
    return _one(lambda *a, **k: _core.search_grid(grid, *a, **k), occupancy, opts, start, goal, waypoints)


class Searcher:
    """Many queries on one map: the search pools are kept between them.

    ``Searcher(map, **options)``: ``map`` as for ``search`` (a Scene's move
    rule is the default); the options are this Searcher's defaults, and each
    ``search`` call's keywords override them. ``cancel()`` stops the search
    running now from another thread (``result.stopped == "cancelled"``), or
    the next one when none runs. Not for concurrent searches: one per thread.
    """

    def __init__(self, occupancy, *, options: Optional[SearchOptions] = None, **keywords):
        self.map = occupancy
        self.grid = as_grid(occupancy)
        self.options = SearchOptions.of(options, keywords, "Searcher", _ENTRY_ARGS).with_map(occupancy)
        check_compat(occupancy, self.options.compat)
        self.options = self.options.with_costs_for(self.grid)  # an array converted once, for every query
        self._core = _core.Searcher(self.grid)
        # A CorridorSpec in the Searcher's own options: its native searcher, made
        # once (the option keywords parsed once), answers every plain query.
        self._corridor = (
            _corridor_searcher(self.grid, self.options) if isinstance(self.options.corridor, CorridorSpec) else None
        )

    def search(
        self,
        start: Point,
        goal: Point,
        waypoints: Optional[Iterable[Point]] = None,
        *,
        options: Optional[SearchOptions] = None,
        **keywords,
    ) -> _core.SearchResult:
        """One query, as ``search(map, start, goal, waypoints, ...)`` gives it."""
        if self._corridor is not None and waypoints is None and options is None and not keywords:
            return self._corridor.search(_point(start, "start"), _point(goal, "goal"))
        opts = SearchOptions.of(options or self.options, keywords, "Searcher.search", _ENTRY_ARGS)
        opts = opts.with_map(self.map)
        check_compat(self.map, opts.compat)
        opts = opts.with_costs_for(self.grid)
        return _one(self._core.search, self.map, opts, start, goal, waypoints)

    def cancel(self) -> None:
        """Stops the search running now (callable from another thread)."""
        self._core.cancel()
        if self._corridor is not None:
            self._corridor.cancel()


def _query(q: int, query) -> Tuple[Point, Point, Optional[List[Point]]]:
    """(start, goal, waypoints or None) of a batch entry: (start, goal) or
    (start, goal, waypoints); waypoints None = A*, as for ``search``."""
    if not isinstance(query, (tuple, list)) or len(query) not in (2, 3):
        raise InputError(f"query {q} must be (start, goal) or (start, goal, waypoints), got {query!r}")
    ws = query[2] if len(query) == 3 else None
    return (
        as_point(query[0], f"query {q} start"),
        as_point(query[1], f"query {q} goal"),
        None if ws is None else _points(ws, f"query {q} waypoint"),
    )


def search_batch(
    occupancy: GridLike,
    queries: Sequence[Tuple],
    *,
    threads: int = 0,
    options: Optional[SearchOptions] = None,
    **keywords,
) -> list:
    """Plan many (start, goal[, waypoints]) queries on one map on a thread pool.

    ``threads=0`` uses every core. Results come back in query order and equal
    what ``search`` gives one by one with the same options (a corridor, the
    bounds and a cancel token apply to each query).
    """
    opts = SearchOptions.of(options, keywords, "search_batch", _ENTRY_ARGS).with_map(occupancy)
    check_compat(occupancy, opts.compat)
    if isinstance(opts.corridor, CorridorSpec):
        raise InputError("search_batch takes no CorridorSpec corridor: use a Searcher with corridor=CorridorSpec(...)")
    if isinstance(threads, (bool, np.bool_)) or not isinstance(threads, (int, np.integer)) or not 0 <= threads < 2**31:
        raise InputError(f"threads must be a whole number >= 0 (0: every core), got {threads!r}")
    prepared = [_query(q, query) for q, query in enumerate(queries)]
    grid = as_grid(occupancy)
    opts = opts.with_costs_for(grid)
    results: list = [None] * len(prepared)
    # A* queries and guided ones differ only under compat (its filter, f = g + 2h):
    # there they go to the core as two batches.
    plain = [p[2] is None or opts.compat == "off" for p in prepared]
    groups = {False: [i for i, a in enumerate(plain) if a], True: [i for i, a in enumerate(plain) if not a]}
    for guided, indices in groups.items():
        if not indices:
            continue
        batch, drops = [], []
        for i in indices:
            s, g, ws = prepared[i]
            if guided:
                kept, dropped = llm_astar_waypoints(occupancy, s, g, ws or [])
                batch.append((s, g, kept))
                drops.append(dropped)
            else:
                batch.append((s, g, ws or []))
        out = _core.search_batch(grid, batch, threads=int(threads), **opts.core_keywords(guided=guided))
        for j, (i, r) in enumerate(zip(indices, out)):
            if guided:
                r.dropped_waypoints = drops[j]
            results[i] = r
    return results


def set_pool_cache_limit(nbytes: int) -> int:
    """Keep at most ``nbytes`` of finished searches' pools for the next search
    on a map of the same shape (0: keep none, and free what is kept).

    Every search needs a status byte and an 8-byte g per cell; reusing them
    saves the page faults of fresh memory on repeated calls. Returns the
    previous limit (the default is ``_core.DEFAULT_POOL_CACHE_BYTES``, 512 MiB).
    """
    if isinstance(nbytes, bool) or not isinstance(nbytes, (int, np.integer)) or nbytes < 0:
        raise InputError(f"pool cache limit must be a whole number of bytes >= 0, got {nbytes!r}")
    return _core.set_pool_cache_limit(min(int(nbytes), 2**63 - 1))


pool_cache_bytes = _core.pool_cache_bytes  # bytes of search pools the cache holds now
