"""Independent oracles for the block corridor (docs/design.md section 5.8):
the moves of docs/design.md section 3.2 written out again, a plain heapq
Dijkstra restricted to the cells of allowed blocks, and networkx on the
full map. Shared by the corridor tests of tests/core, tests/bench, tests/cli
and tests/native."""

from __future__ import annotations

import heapq
import math

import networkx as nx

STEPS = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]


def moves(occ, x, y, diagonal):
    """(neighbour, cost) of the free cell (x, y): the moves of docs/design.md
    section 3.2, written out again."""
    h, w = occ.shape
    for dx, dy in STEPS:
        nx_, ny = x + dx, y + dy
        if not (0 <= nx_ < w and 0 <= ny < h) or occ[ny, nx_]:
            continue
        diag = dx != 0 and dy != 0
        if diag and diagonal == "never":
            continue
        if diag and diagonal == "no-corner-cut" and (occ[y, nx_] or occ[ny, x]):
            continue
        yield (nx_, ny), (math.sqrt(2) if diag else 1.0)


def corridor_dijkstra(occ, labels, allowed, start, goal, diagonal):
    """Shortest path cost from start to goal through free cells whose label is
    in ``allowed`` (start and goal always allowed), and the set of cells
    reachable from start that way. A plain heapq Dijkstra."""
    ok = lambda c: c in (start, goal) or labels[c[1], c[0]] in allowed  # noqa: E731
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, c = heapq.heappop(heap)
        if c in done:
            continue
        done.add(c)
        for n, cost in moves(occ, c[0], c[1], diagonal):
            if ok(n) and d + cost < dist.get(n, math.inf):
                dist[n] = d + cost
                heapq.heappush(heap, (d + cost, n))
    return dist.get(goal, math.inf), done


def full_map_length(occ, start, goal, diagonal):
    """The full map's optimum by networkx."""
    g = nx.Graph()
    h, w = occ.shape
    for y in range(h):
        for x in range(w):
            if not occ[y, x]:
                g.add_node((x, y))
                for n, cost in moves(occ, x, y, diagonal):
                    g.add_edge((x, y), n, weight=cost)
    try:
        return nx.dijkstra_path_length(g, start, goal)
    except nx.NetworkXNoPath:
        return math.inf
