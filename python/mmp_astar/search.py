"""The Python entry to the native search: arrays or grids in, SearchResult out.

Options (keywords, reference mode by default; SPEC section 5):
``alpha`` decay in (0, 1] (1 = LLM-A*), ``decay`` per-switch (default, the
paper's alpha^k) | normalised (alpha^(k/n)) | progress (alpha^(share of the
guide's length passed)), ``heuristic`` euclidean|octile|manhattan,
``diagonal`` always|no-corner-cut|never, ``weight`` >= 1 on the goal term,
``prefer_larger_g``, ``skip_stale``, ``switch_on_free_only``,
``admissible_finish``, ``record_sets`` (fill closed_cells / open_cells).

``mode`` names a bundle of those: ``"reference"`` (default: the paper's
rules, counts comparable with its tables) or ``"fast"`` (``prefer_larger_g``
and ``skip_stale``: the same path cost, far fewer expansions where f ties
abound, e.g. open 4-connected maps; counts no longer the paper's). An option
given explicitly beside ``mode`` wins over the mode's setting.
"""

from __future__ import annotations

from typing import Iterable, Sequence, Tuple, Union

import numpy as np

from . import _core
from .errors import InputError

Point = Tuple[int, int]
GridLike = Union[np.ndarray, _core.Grid]


def as_point(p, what: str) -> Point:
    """(x, y) as two integers (Python or NumPy), or InputError naming ``what``."""
    try:
        x, y = p
    except (TypeError, ValueError):
        raise InputError(f"{what} must be an (x, y) pair, got {p!r}") from None
    ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in (x, y))
    if not ok:
        raise InputError(f"{what} must have integer coordinates, got {p!r}")
    return int(x), int(y)


def as_grid(occupancy: GridLike) -> _core.Grid:
    """A native Grid from a bool array [y, x] (True = blocked), or the Grid itself."""
    if isinstance(occupancy, _core.Grid):
        return occupancy
    return _core.Grid(np.asarray(occupancy))


def _with_mode(mode: str, options: dict) -> dict:
    if not isinstance(mode, str):
        raise InputError(f"search mode must be a string (reference or fast), got {mode!r}")
    return {**_core.mode_options(mode), **options}


def search(occupancy: GridLike, start: Point, goal: Point, *, waypoints: Iterable[Point] = (),
           alpha: float = 1.0, heuristic: str = "euclidean", diagonal: str = "always",
           mode: str = "reference", **options) -> _core.SearchResult:
    """Plan one query. No waypoints = A*; waypoints with alpha 1 = LLM-A*; alpha < 1 = MMP-A*.

    The array is the map: no border is added. Raises InputError for a start
    or goal outside the map or blocked, waypoints outside the map, alpha
    outside (0, 1]; waypoints on blocked cells are dropped (see
    ``result.dropped_waypoints``).
    """
    options = _with_mode(mode, options)
    return _core.search_grid(as_grid(occupancy), as_point(start, "start"), as_point(goal, "goal"),
                             [as_point(w, f"waypoint {i}") for i, w in enumerate(waypoints, 1)], alpha=alpha,
                             heuristic=heuristic, diagonal=diagonal, **options)


def search_batch(occupancy: GridLike,
                 queries: Sequence[Tuple[Point, Point, Iterable[Point]]], *,
                 threads: int = 0, mode: str = "reference", **options) -> list:
    """Plan many (start, goal, waypoints) queries on one map on a thread pool.

    ``threads=0`` uses every core. Results come back in query order and equal
    what ``search`` gives one by one.
    """
    prepared = [(as_point(s, f"query {q} start"), as_point(g, f"query {q} goal"),
                 [as_point(w, f"query {q} waypoint {i}") for i, w in enumerate(ws, 1)])
                for q, (s, g, ws) in enumerate(queries)]
    return _core.search_batch(as_grid(occupancy), prepared, threads=threads, **_with_mode(mode, options))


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
