"""The Python entry to the native search: arrays or grids in, SearchResult out.

Options (keywords, reference mode by default; SPEC section 5):
``alpha`` decay in (0, 1] (1 = LLM-A*), ``heuristic`` euclidean|octile|manhattan,
``diagonal`` always|no-corner-cut|never, ``weight`` >= 1 on the goal term,
``prefer_larger_g``, ``skip_stale``, ``switch_on_free_only``,
``admissible_finish``, ``record_sets`` (fill closed_cells / open_cells).
"""

from __future__ import annotations

from typing import Iterable, Sequence, Tuple, Union

import numpy as np

from . import _core

Point = Tuple[int, int]
GridLike = Union[np.ndarray, _core.Grid]


def as_grid(occupancy: GridLike) -> _core.Grid:
    """A native Grid from a bool array [y, x] (True = blocked), or the Grid itself."""
    if isinstance(occupancy, _core.Grid):
        return occupancy
    return _core.Grid(np.asarray(occupancy))


def search(occupancy: GridLike, start: Point, goal: Point, *, waypoints: Iterable[Point] = (),
           alpha: float = 1.0, heuristic: str = "euclidean", diagonal: str = "always",
           **options) -> _core.SearchResult:
    """Plan one query. No waypoints = A*; waypoints with alpha 1 = LLM-A*; alpha < 1 = MMP-A*.

    The array is the map: no border is added. Raises InputError for a start
    or goal outside the map or blocked, waypoints outside the map, alpha
    outside (0, 1]; waypoints on blocked cells are dropped (see
    ``result.dropped_waypoints``).
    """
    return _core.search_grid(as_grid(occupancy), tuple(start), tuple(goal),
                             [tuple(w) for w in waypoints], alpha=alpha,
                             heuristic=heuristic, diagonal=diagonal, **options)


def search_batch(occupancy: GridLike,
                 queries: Sequence[Tuple[Point, Point, Iterable[Point]]], *,
                 threads: int = 0, **options) -> list:
    """Plan many (start, goal, waypoints) queries on one map on a thread pool.

    ``threads=0`` uses every core. Results come back in query order and equal
    what ``search`` gives one by one.
    """
    prepared = [(tuple(s), tuple(g), [tuple(w) for w in ws]) for s, g, ws in queries]
    return _core.search_batch(as_grid(occupancy), prepared, threads=threads, **options)
