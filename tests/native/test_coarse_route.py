"""The coarse route and the block corridor in the core (cpp/src/coarse_route.cpp,
design.md sections 5.8 and 8.5) against a plain Python re-implementation of
the rules the coarse guide followed before it called the core: an A* over the
abstract nodes with a heap of (f, g, node) tuples and math.hypot, stale pops
counted, and the rings found breadth first over the neighbour lists."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from mmp_astar import InputError, _core
from mmp_astar.guidance.offline.coarse import MAX_CORRIDOR_BLOCK, MAX_CORRIDOR_RING, CoarseGuide
from mmp_astar.guidance.planner import CORRIDOR_BLOCK, CORRIDOR_RING


def plain_route(ab, s, g, start, goal):
    """(route or None, pops, generated): the A* the guide ran in Python."""
    reps = ab.reps

    def pos(n):
        if n == s:
            return start
        if n == g:
            return goal
        return int(reps[n, 0]), int(reps[n, 1])

    def dist(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1])

    gx, parent, closed = {s: 0.0}, {s: -1}, set()
    heap = [(dist(start, goal), 0.0, s)]
    pops = 0
    while heap:
        _, gc, n = heapq.heappop(heap)
        pops += 1
        if n in closed:
            continue
        closed.add(n)
        if n == g:
            out = [n]
            while parent[out[-1]] != -1:
                out.append(parent[out[-1]])
            return out[::-1], pops, len(gx)
        for m in ab.neighbours(n):
            if m in closed:
                continue
            ng = gc + dist(pos(n), pos(m))
            if ng < gx.get(m, math.inf):
                gx[m] = ng
                parent[m] = n
                heapq.heappush(heap, (ng + dist(pos(m), goal), ng, m))
    return None, pops, len(gx)


def plain_rings(ab, seed, ring):
    nodes = set(seed)
    frontier = sorted(nodes)
    work = 0
    for _ in range(ring):
        added = []
        for n in frontier:
            near = ab.neighbours(n)
            work += len(near)
            added += [m for m in near if m not in nodes]
            nodes.update(near)
        frontier = sorted(set(added))
    return tuple(sorted(nodes)), work


def random_map(rng, w, h, density):
    occ = rng.random((h, w)) < density
    # A few walls with gaps make long routes and ties between equal detours.
    for x in range(3, w - 1, 7):
        occ[:, x] = True
        occ[rng.integers(0, h), x] = False
    return occ


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut", "never"])
def test_route_and_corridor_match_the_plain_rules(diagonal):
    rng = np.random.default_rng(7)
    compared = 0
    for trial in range(12):
        w, h = int(rng.integers(8, 40)), int(rng.integers(8, 40))
        occ = random_map(rng, w, h, float(rng.choice([0.0, 0.15, 0.3])))
        grid = _core.Grid(occ)
        block = int(rng.integers(1, 7))
        ab = grid.block_abstraction(block, diagonal=diagonal)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        for _ in range(15):
            (sy, sx), (gy, gx) = free[rng.integers(len(free))], free[rng.integers(len(free))]
            start, goal = (int(sx), int(sy)), (int(gx), int(gy))
            s, g = int(ab.labels[sy, sx]), int(ab.labels[gy, gx])
            want = plain_route(ab, s, g, start, goal)
            route, pops, generated = ab.coarse_route(s, g, start, goal)
            assert (route, pops, generated) == want, (trial, start, goal)
            ring = int(rng.integers(0, 4))
            allowed, ring_work = plain_rings(ab, want[0] if want[0] is not None else [s, g], ring)
            assert ab.corridor(start, goal, ring) == (allowed, 0 if want[0] is None else len(want[0]), pops + ring_work)
            compared += 1
    assert compared > 100


def test_a_route_through_a_one_cell_gap_by_hand():
    # Two 3 x 3 blocks joined through the one free cell (2, 1) of a wall at x 2..3:
    # blocks of side 2 give nodes left of the wall, the gap, right of it.
    occ = np.zeros((3, 6), dtype=bool)
    occ[:, 2:4] = True
    occ[1, 2] = occ[1, 3] = False
    ab = _core.Grid(occ).block_abstraction(2)
    s, g = int(ab.labels[1, 0]), int(ab.labels[1, 5])
    route, pops, generated = ab.coarse_route(s, g, (0, 1), (5, 1))
    # Blocks x 0..1, 2..3, 4..5 of rows 0..1: the route is the start's block, the
    # gap's (cells (2, 1) and (3, 1)), the goal's. By hand: pop the start (f 5), push the
    # gap (g 2, f 2 + 3) and the node below (rep (0, 2): f 1 + hypot(5, 1)); pop the gap,
    # push the goal (f 5) and the node below the goal (f 2 + hypot(2, 1) + hypot(1, 1));
    # pop the goal: 3 pops, all 5 nodes generated.
    assert route == [s, int(ab.labels[1, 2]), g]
    assert (pops, generated) == (3, 5)
    # Walled off: the gap closed, no route; the corridor is the start's and the goal's nodes.
    occ[1, 2] = True
    ab = _core.Grid(occ).block_abstraction(2)
    s, g = int(ab.labels[1, 0]), int(ab.labels[1, 5])
    assert ab.coarse_route(s, g, (0, 1), (5, 1))[0] is None
    allowed, route_nodes, _ = ab.corridor((0, 1), (5, 1), 0)
    assert allowed == tuple(sorted({s, g})) and route_nodes == 0


def test_the_defaults_and_limits_come_from_the_core():
    assert (CORRIDOR_RING, CORRIDOR_BLOCK) == (_core.CORRIDOR_RING, _core.CORRIDOR_BLOCK) == (0, 3)
    assert (MAX_CORRIDOR_RING, MAX_CORRIDOR_BLOCK) == (_core.MAX_CORRIDOR_RING, _core.MAX_CORRIDOR_BLOCK) == (100, 256)


def test_bad_input_is_one_line():
    occ = np.zeros((4, 4), dtype=bool)
    occ[0, 0] = True
    ab = _core.Grid(occ).block_abstraction(2)
    with pytest.raises(InputError, match="blocked"):
        ab.corridor((0, 0), (3, 3), 0)
    with pytest.raises(InputError, match="outside"):
        ab.corridor((9, 0), (3, 3), 0)
    with pytest.raises(InputError, match="ring"):
        ab.corridor((1, 1), (3, 3), MAX_CORRIDOR_RING + 1)
    with pytest.raises(InputError, match="node"):
        ab.coarse_route(0, ab.node_count, (1, 1), (3, 3))
    with pytest.raises(InputError, match="node"):
        ab.corridor_rings([-1], 1)


def test_route_table_corridor_is_the_search_corridor():
    """The route table's corridor (its rings from the core too) equals the
    per-query search's where the two routes agree."""
    occ = np.zeros((20, 30), dtype=bool)
    occ[5:15, 10] = True
    occ[0:12, 20] = True
    plain, table = CoarseGuide(), CoarseGuide(route_table=True)
    for ring in (0, 1, 2):
        a = plain.corridor(occ, (1, 1), (28, 18), ring=ring, block=3)
        b = table.corridor(occ, (1, 1), (28, 18), ring=ring, block=3)
        assert a.route_nodes == b.route_nodes > 0
        ab = _core.Grid(occ).block_abstraction(3)
        s, g = int(ab.labels[1, 1]), int(ab.labels[18, 28])
        route = plain_route(ab, s, g, (1, 1), (28, 18))[0]
        assert a.allowed == plain_rings(ab, route, ring)[0] == ab.corridor_rings(route, ring)[0]
        assert ab.corridor_rings(route, ring)[1] == plain_rings(ab, route, ring)[1]
