"""The offline VLM stand-in ``clearance``: the paper's VLM rules measured on
the grid (deterministic, no network, no key; docs/design.md section 8).

``ClearanceFilter``
    Keeps a candidate when, measured on the grid, (1) its wall clearance is at
    least ``min_clearance`` cells (default 0: any free cell; exact Euclidean distance from the cell
    centre to the nearest blocked cell centre or the map edge, minus one: the
    number of free cells between the point and the wall; 0.0 next to a wall),
    (2) it is not in a dead end, and (3) with ``check_segments`` (default off)
    the straight segment from the previous kept point (the start for the
    first one) is free (``segment_free``).

    Dead end, precisely: take the square window of Chebyshev radius R
    (``dead_end_radius``, default 6) around the candidate and the free cells
    connected to it inside the window (the search's moves). Its exits are the
    cells of that region with a legal move to a free cell outside the window.
    The candidate is in a dead end when there is no exit, or when all exits
    fit in a span of fewer than R cells (bounding box): the only way out is one
    narrow mouth, so a route through the candidate must come back out the way
    it went in (closed end of a corridor, a U pocket, a room with one door).
    Open space by a wall or a corner, or a corridor open at both ends, has
    exits on two or more sides of the window and passes. If the start or the
    goal lies in the region, the pocket is where the query has to go and the
    candidate passes. The test is local (what fits in the window), like a look
    at the picture; cost: one flood of at most (2R + 1)^2 cells.

Defaults: min_clearance 0 and check_segments off, since the wall-clearance and
straight-sight rules rejected exactly the corners a taut route turns around
(docs/benchmarks.md, "Guidance against weighted A*").
"""

from __future__ import annotations

import math
from typing import Dict, Iterable, List, Optional

import numpy as np

from ... import _core
from ...errors import InputError
from ...search import as_point, check_free
from ..stages import Selection
from .grid import (
    Point,
    _check_diagonal,
    _occupancy_of,
    clearance_at,
)


def _turn_deg(a: Point, b: Point, c: Point) -> float:
    """How far the route a -> b -> c turns at b, in degrees (0 = straight on)."""
    v1 = (b[0] - a[0], b[1] - a[1])
    v2 = (c[0] - b[0], c[1] - b[1])
    n1, n2 = math.hypot(*v1), math.hypot(*v2)
    if n1 == 0 or n2 == 0:
        return 0.0
    cosang = max(-1.0, min(1.0, (v1[0] * v2[0] + v1[1] * v2[1]) / (n1 * n2)))
    return math.degrees(math.acos(cosang))


# ------------------------------------------------------- clearance filter ---


class ClearanceFilter:
    """VLM stand-in: keeps candidates with wall clearance, out of dead ends, in sight of the previous kept point.

    ``min_clearance``: free cells required between a candidate and the
    nearest wall (see ``clearance_at``). ``dead_end_radius``: the Chebyshev radius R of
    the dead-end test's window (0 turns the test off). ``check_segments``: require
    a free straight segment from the previous kept point (the start first).
    """

    name = "clearance"

    def __init__(
        self,
        min_clearance: float = 0.0,
        *,
        dead_end_radius: int = 6,
        check_segments: bool = False,
        diagonal: str = "always",
    ):
        if not math.isfinite(min_clearance) or min_clearance < 0:
            raise InputError(f"min_clearance must be >= 0, got {min_clearance!r}")
        if int(dead_end_radius) != dead_end_radius or dead_end_radius < 0:
            raise InputError(f"dead_end_radius must be a non-negative integer, got {dead_end_radius!r}")
        self.min_clearance = float(min_clearance)
        self.dead_end_radius = int(dead_end_radius)
        self.check_segments = bool(check_segments)
        self.diagonal = _check_diagonal(diagonal)

    def __repr__(self) -> str:
        return (
            f"ClearanceFilter(min_clearance={self.min_clearance:g}, "
            f"dead_end_radius={self.dead_end_radius}, check_segments={self.check_segments})"
        )

    def select(self, scene_or_occupancy, start, goal, candidates: Iterable) -> Selection:
        occ, grid = _occupancy_of(scene_or_occupancy)
        start = check_free(occ, start, "start")
        goal = check_free(occ, goal, "goal")
        h, w = occ.shape
        cands = list(candidates)
        selected: List[int] = []
        reasons: Dict[int, str] = {}
        clearances: Dict[int, float] = {}
        prev = start
        for i, c in enumerate(cands, start=1):
            try:
                x, y = as_point(c, "candidate")
            except InputError:
                reasons[i] = f"not an (x, y) cell: {c!r}"
                continue
            if not (0 <= x < w and 0 <= y < h):
                reasons[i] = f"outside the {w} x {h} map"
                continue
            if occ[y, x]:
                reasons[i] = "on a blocked cell"
                clearances[i] = -1.0
                continue
            p = (x, y)
            if p == start or p == goal:
                reasons[i] = "is the start" if p == start else "is the goal"
                continue
            if p == prev:
                reasons[i] = "repeats the previous kept point"
                continue
            cl = clearance_at(occ, p)
            clearances[i] = cl
            if cl < self.min_clearance:
                reasons[i] = f"clearance {cl:.1f} < {self.min_clearance:g}"
                continue
            dead = self._dead_end(occ, p, start, goal)
            if dead:
                reasons[i] = dead
                continue
            if self.check_segments and not _core.segment_free(grid, prev, p):
                reasons[i] = "segment to previous blocked"
                continue
            selected.append(i)
            prev = p
        note = (
            f"kept {len(selected)} of {len(cands)} candidates (clearance >= "
            f"{self.min_clearance:g}, dead-end radius {self.dead_end_radius}, "
            f"segments {'checked' if self.check_segments else 'not checked'})"
        )
        return Selection(selected, note=note, reasons=reasons, clearances=clearances)

    def _dead_end(self, occ: np.ndarray, p: Point, start: Point, goal: Point) -> Optional[str]:
        """A reason string when ``p`` is in a dead end (see the module docstring), else None."""
        r = self.dead_end_radius
        if r <= 0:
            return None
        h, w = occ.shape
        x0, x1 = max(0, p[0] - r), min(w - 1, p[0] + r)
        y0, y1 = max(0, p[1] - r), min(h - 1, p[1] + r)
        diag = self.diagonal
        moves = [(1, 0), (-1, 0), (0, 1), (0, -1)]
        if diag != "never":
            moves += [(1, 1), (-1, 1), (1, -1), (-1, -1)]

        def legal(a: Point, dx: int, dy: int) -> bool:
            bx, by = a[0] + dx, a[1] + dy
            if not (0 <= bx < w and 0 <= by < h) or occ[by, bx]:
                return False
            if dx and dy and diag == "no-corner-cut":
                return not occ[a[1], bx] and not occ[by, a[0]]
            return True

        seen = {p}
        todo = [p]
        exits = []
        while todo:
            c = todo.pop()
            if c == start or c == goal:
                return None  # the pocket holds an end of the query: it is where we must go
            is_exit = False
            for dx, dy in moves:
                if not legal(c, dx, dy):
                    continue
                n = (c[0] + dx, c[1] + dy)
                if not (x0 <= n[0] <= x1 and y0 <= n[1] <= y1):
                    is_exit = True
                elif n not in seen:
                    seen.add(n)
                    todo.append(n)
            if is_exit:
                exits.append(c)
        if not exits:
            return f"dead end (enclosed: no way out within {r} cells)"
        xs = [c[0] for c in exits]
        ys = [c[1] for c in exits]
        spread = max(max(xs) - min(xs), max(ys) - min(ys))
        if spread < r:
            return f"dead end (one way out, {spread + 1} cells wide, within {r} cells)"
        return None
