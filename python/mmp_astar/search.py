"""The Python entry to the native search: arrays or grids in, SearchResult out.

Options (keywords, reference mode by default; docs/design.md section 5):
``alpha`` decay in (0, 1] (1 = LLM-A*), ``decay`` per-switch (default, the
paper's alpha^k) | normalised (alpha^(k/n)) | progress (alpha^(share of the
guide's length passed)), ``heuristic`` euclidean|octile|manhattan,
``diagonal`` always|no-corner-cut|never, ``weight`` >= 1 on the goal term,
``prefer_larger_g``, ``skip_stale``, ``switch_on_free_only``,
``admissible_finish``, ``record_sets`` (fill closed_cells / open_cells),
``compat`` "off" | "llm-astar" (the published code's quirks, docs/design.md section 5),
``corridor`` (labels, allowed_labels): search only the cells whose block label
is allowed first, the full map when the goal is not reached there (issue 23;
the rules are in cpp/include/mmp/search.hpp).

``mode`` names a bundle of those: ``"reference"`` (default: the paper's
rules, counts comparable with its tables) or ``"fast"`` (``prefer_larger_g``
and ``skip_stale``: the same path cost, far fewer expansions where f ties
abound, e.g. open 4-connected maps; counts no longer the paper's). An option
given explicitly beside ``mode`` wins over the mode's setting.
"""

from __future__ import annotations

from typing import Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from .errors import InputError

Point = Tuple[int, int]
GridLike = Union[np.ndarray, _core.Grid]

# The option vocabularies of the core (SearchOptions), spelled once: the CLI's
# choices, the bench's method grammar and the offline guide read them here.
DIAGONALS = ("always", "no-corner-cut", "never")
HEURISTICS = ("euclidean", "octile", "manhattan")
DECAYS = ("per-switch", "normalised", "progress")
MODES = ("reference", "fast")
COMPAT_MODES = ("off", "llm-astar")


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


def as_grid(occupancy: GridLike) -> _core.Grid:
    """A native Grid from a bool array [y, x] (True = blocked), the Grid
    itself, or a Scene's grid."""
    if isinstance(occupancy, _core.Grid):
        return occupancy
    grid = getattr(occupancy, "grid", None)
    if isinstance(grid, _core.Grid):
        return grid
    return _core.Grid(np.asarray(occupancy))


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


Labels = Union[np.ndarray, _core.BlockLabels]


def corridor_keywords(corridor: Optional[Tuple[Labels, Iterable[int]]]) -> dict:
    """The core's ``labels`` / ``allowed_labels`` keywords for ``corridor``, a
    (labels, allowed_labels) pair: labels an integer array [y, x] of the map's
    shape (negative = in no block) or a ``BlockLabels`` built once from one
    (for many queries on a map: the array is converted on every call),
    allowed_labels the label ids whose cells the search may enter. None: no
    corridor. InputError for anything else."""
    if corridor is None:
        return {}
    if not isinstance(corridor, tuple) or len(corridor) != 2:
        raise InputError(f"corridor must be a (labels, allowed_labels) pair, got {type(corridor).__name__}")
    labels, allowed = corridor
    if not isinstance(labels, (np.ndarray, _core.BlockLabels)):
        raise InputError(
            f"corridor labels must be an integer array [y, x] or a BlockLabels, got {type(labels).__name__}"
        )
    try:
        ids = list(allowed)
    except TypeError:
        raise InputError(f"corridor allowed_labels must be label ids, got {type(allowed).__name__}") from None
    for i in ids:
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise InputError(f"corridor allowed label {i!r} is not an integer")
    return {"labels": labels, "allowed_labels": [int(i) for i in ids]}


def _with_mode(mode: str, options: dict) -> dict:
    if not isinstance(mode, str):
        raise InputError(f"search mode must be a string (reference or fast), got {mode!r}")
    return {**_core.mode_options(mode), **options}


def search(
    occupancy: GridLike,
    start: Point,
    goal: Point,
    *,
    waypoints: Optional[Iterable[Point]] = None,
    alpha: float = 1.0,
    heuristic: str = "euclidean",
    diagonal: str = "always",
    compat: Optional[str] = None,
    mode: str = "reference",
    corridor: Optional[Tuple[Labels, Iterable[int]]] = None,
    **options,
) -> _core.SearchResult:
    """Plan one query. No waypoints = A*; waypoints with alpha 1 = LLM-A*; alpha < 1 = MMP-A*.

    ``occupancy`` is a bool array [y, x] (the array is the map: no border is
    added), a Grid, or a Scene. Raises InputError for a start or goal outside
    the map or blocked, waypoints outside the map, alpha outside (0, 1];
    waypoints on blocked cells are dropped (see ``result.dropped_waypoints``).

    ``compat="llm-astar"``: a waypoint list, even an empty one, makes this the
    published LLM-A* (or MMP-A*): the waypoints are filtered as that code does
    (``llm_astar_waypoints``; its drops are ``result.dropped_waypoints``) and
    with none left the goal stays the target, f = g + 2h. ``waypoints=None``
    is A* in either mode.

    ``corridor=(labels, allowed_labels)``: the search enters only cells whose
    label is in ``allowed_labels`` (start and goal always); if the goal is not
    reached so, the full map is searched and the result counts both
    (``result.corridor_fallback``, ``result.corridor_operations``).
    """
    compat = check_compat(occupancy, compat)
    options = {**_with_mode(mode, options), **corridor_keywords(corridor)}
    s, g = as_point(start, "start"), as_point(goal, "goal")
    points = [as_point(w, f"waypoint {i}") for i, w in enumerate(waypoints or (), 1)]
    grid = as_grid(occupancy)
    if compat == "off" or waypoints is None:
        return _core.search_grid(grid, s, g, points, alpha=alpha, heuristic=heuristic, diagonal=diagonal, **options)
    kept, dropped = llm_astar_waypoints(occupancy, s, g, points)
    result = _core.search_grid(
        grid, s, g, kept, alpha=alpha, heuristic=heuristic, diagonal=diagonal, compat=compat, **options
    )
    result.dropped_waypoints = dropped
    return result


def search_batch(
    occupancy: GridLike,
    queries: Sequence[Tuple[Point, Point, Iterable[Point]]],
    *,
    threads: int = 0,
    mode: str = "reference",
    **options,
) -> list:
    """Plan many (start, goal, waypoints) queries on one map on a thread pool.

    ``threads=0`` uses every core. Results come back in query order and equal
    what ``search`` gives one by one (with ``compat="llm-astar"`` every query
    is a guided one, as ``search`` with a waypoint list).
    """
    compat = check_compat(occupancy, options.pop("compat", None))
    if options.keys() & {"corridor", "labels", "allowed_labels"}:
        raise InputError("search_batch takes no corridor: call search() (or Searcher.search) per query")
    prepared = [
        (
            as_point(s, f"query {q} start"),
            as_point(g, f"query {q} goal"),
            [as_point(w, f"query {q} waypoint {i}") for i, w in enumerate(ws, 1)],
        )
        for q, (s, g, ws) in enumerate(queries)
    ]
    if compat == "off":
        return _core.search_batch(as_grid(occupancy), prepared, threads=threads, **_with_mode(mode, options))
    filtered = [(s, g, llm_astar_waypoints(occupancy, s, g, ws)) for s, g, ws in prepared]
    results = _core.search_batch(
        as_grid(occupancy),
        [(s, g, kept) for s, g, (kept, _) in filtered],
        threads=threads,
        compat=compat,
        **_with_mode(mode, options),
    )
    for r, (_, _, (_, dropped)) in zip(results, filtered):
        r.dropped_waypoints = dropped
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
