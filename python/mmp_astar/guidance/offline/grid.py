"""What both offline stand-ins read from a map: its occupancy and native grid,
start and goal checked, the diagonal rule, and wall clearance.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np

from ... import _core
from ...errors import InputError
from ...search import DIAGONALS as _DIAGONALS

Point = Tuple[int, int]


# ----------------------------------------------------------------- inputs ---


def _occupancy_of(scene_or_occupancy) -> Tuple[np.ndarray, "_core.Grid"]:
    """(bool array [y, x], native Grid) from a Scene-like object, a Grid or an array."""
    obj = scene_or_occupancy
    grid = None
    if isinstance(obj, _core.Grid):
        grid = obj
        occ = obj.occupancy
    elif hasattr(obj, "occupancy") and not isinstance(obj, np.ndarray):
        occ = obj.occupancy
        g = getattr(obj, "grid", None)
        grid = g if isinstance(g, _core.Grid) else None
    else:
        occ = obj
    try:
        occ = np.asarray(occ)
    except Exception as exc:  # pragma: no cover - exotic objects
        raise InputError(f"the map is not an array: {exc}") from None
    if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
        raise InputError(f"the map must be a non-empty 2-D array [y, x], got shape {occ.shape}")
    if occ.dtype != bool:
        if not (np.issubdtype(occ.dtype, np.number) or occ.dtype == np.bool_):
            raise InputError(f"the map must be a bool or numeric array, got dtype {occ.dtype}")
        occ = occ != 0
    occ = np.ascontiguousarray(occ, dtype=bool)
    if grid is None or grid.width != occ.shape[1] or grid.height != occ.shape[0]:
        grid = _core.Grid(occ)
    return occ, grid


def _check_diagonal(diagonal: str) -> str:
    if diagonal not in _DIAGONALS:
        raise InputError(f"diagonal policy {diagonal!r} is not one of {', '.join(_DIAGONALS)}")
    return diagonal


# -------------------------------------------------------------- clearance ---


def clearance_at(occupancy: np.ndarray, cell: Point) -> float:
    """Free cells between ``cell`` and the nearest wall: exact Euclidean distance
    from its centre to the nearest blocked cell centre (the map edge counts as a
    wall just outside the map) minus one. 0.0 next to a wall, -1.0 on a blocked cell.
    """
    occ = np.asarray(occupancy, dtype=bool)
    h, w = occ.shape
    x, y = cell
    if occ[y, x]:
        return -1.0
    best2 = float(min(x + 1, y + 1, w - x, h - y)) ** 2
    r = int(math.ceil(math.sqrt(best2)))
    # Only blocked cells inside the square of half-size r can be nearer than the edge.
    y0, y1 = max(0, y - r), min(h, y + r + 1)
    x0, x1 = max(0, x - r), min(w, x + r + 1)
    ys, xs = np.nonzero(occ[y0:y1, x0:x1])
    if ys.size:
        d2 = (xs + x0 - x) ** 2 + (ys + y0 - y) ** 2
        best2 = min(best2, float(d2.min()))
    return math.sqrt(best2) - 1.0
