"""Independent oracles for travel costs (docs/design.md sections 5.9 and
14): a plain heapq Dijkstra over per-cell costs under each diagonal rule
(a move costs its step length times the cost of the cell it enters), and
the inflation formula (Nav2's, SPEC section 14) on brute-force distances.
They share no code with the core."""

from __future__ import annotations

import heapq
import math

import numpy as np

STEPS = {
    "always": [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy],
    "no-corner-cut": [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy],
    "never": [(1, 0), (-1, 0), (0, 1), (0, -1)],
}


def passable(occ, costs, x, y):
    h, w = occ.shape
    return 0 <= x < w and 0 <= y < h and not occ[y, x] and math.isfinite(costs[y, x])


def legal(occ, costs, rule, x, y, dx, dy):
    """The move (x, y) -> (x + dx, y + dy) under the rule (design.md 3.2)."""
    if not passable(occ, costs, x + dx, y + dy):
        return False
    if rule == "no-corner-cut" and dx and dy:
        return passable(occ, costs, x + dx, y) and passable(occ, costs, x, y + dy)
    return True


def dijkstra(occ, costs, start, goal, rule):
    """The least path cost start -> goal (inf when unreachable)."""
    best = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) in done:
            continue
        if (x, y) == goal:
            return d
        done.add((x, y))
        for dx, dy in STEPS[rule]:
            if legal(occ, costs, rule, x, y, dx, dy):
                n = (x + dx, y + dy)
                nd = d + math.hypot(dx, dy) * float(costs[n[1], n[0]])
                if nd < best.get(n, math.inf):
                    best[n] = nd
                    heapq.heappush(heap, (nd, n))
    return math.inf


def nav2_costs(occ, res, robot_radius, inflation_radius=0.55, k=10.0, m=2.0):
    """Travel costs by the formula: inf within robot_radius of an obstacle
    centre, 1 + m * exp(-k (d - r)) in the band, 1 beyond (d brute force)."""
    ys, xs = np.nonzero(occ)
    h, w = occ.shape
    out = np.ones((h, w))
    for y in range(h):
        for x in range(w):
            d = math.sqrt(float(np.min((xs - x) ** 2 + (ys - y) ** 2))) * res if len(xs) else math.inf
            if d <= robot_radius:
                out[y, x] = math.inf
            elif d <= inflation_radius:
                out[y, x] = 1 + m * math.exp(-k * (d - robot_radius))
    return out.astype(np.float32), ys, xs


def path_cost(occ, costs, rule, path):
    """The path's cost, each move checked legal."""
    total = 0.0
    for (ax, ay), (bx, by) in zip(path, path[1:]):
        dx, dy = bx - ax, by - ay
        assert max(abs(dx), abs(dy)) == 1 and legal(occ, costs, rule, ax, ay, dx, dy), (path, (ax, ay))
        total += math.hypot(dx, dy) * float(costs[by, bx])
    return total
