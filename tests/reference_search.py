"""An independent, deliberately plain re-implementation of reference-mode
search, written from SPEC section 5 (and the structure of the authors'
published LLM-A* code: a dict of g values, a CLOSED list, heapq entries
(f, (x, y))). It shares no code with the native core; tests compare the two
query by query. Slow on purpose: clarity over speed.
"""

from __future__ import annotations

import heapq
import math

MOTIONS = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]


def reference_search(blocked, start, goal, waypoints=(), alpha=1.0, weights=None):
    """blocked: set of (x, y) cells (the map's border included); the map is
    assumed closed by its border so neighbours never leave it. ``weights``:
    a function (k, targets) -> weight of the waypoint term, for decay
    schedules other than the paper's alpha**k."""
    start, goal = tuple(start), tuple(goal)
    targets = [start] + [tuple(w) for w in waypoints if tuple(w) not in blocked] + [goal]
    state = {"i": 1, "k": 0}

    def target():
        return targets[state["i"]]

    # The authors' A* is a separate class with f = g + h; their LLM-A* with
    # waypoints adds alpha^k * |s - t|, the goal being the last target.
    guided = len(targets) > 2

    def f_value(s, g):
        if not guided:
            return g[s] + math.hypot(goal[0] - s[0], goal[1] - s[1])
        t = target()
        h = math.hypot(goal[0] - s[0], goal[1] - s[1])
        ht = math.hypot(t[0] - s[0], t[1] - s[1])
        wk = alpha ** state["k"] if weights is None else weights(state["k"], targets)
        return g[s] + (h + wk * ht)

    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    pops = 0
    open_heap = [(f_value(start, g), start)]
    switches = []
    found = False
    while open_heap:
        _, s = heapq.heappop(open_heap)
        pops += 1
        closed.add(s)
        if s == goal:
            found = True
            break
        for dx, dy in MOTIONS:
            n = (s[0] + dx, s[1] + dy)
            if n == target() and target() != goal:
                state["i"] += 1
                state["k"] += 1
                switches.append((pops, s, n))
                open_heap = [(f_value(c, g), c) for _, c in open_heap]
                heapq.heapify(open_heap)
            if n in closed:
                continue
            if n not in g:
                g[n] = math.inf
            step = math.inf if n in blocked else math.hypot(dx, dy)
            new_cost = g[s] + step
            if new_cost < g[n]:
                g[n] = new_cost
                parent[n] = s
                heapq.heappush(open_heap, (f_value(n, g), n))
    path = []
    if found:
        path = [goal]
        while path[-1] != start:
            path.append(parent[path[-1]])
        path.reverse()
    length = sum(math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) for a, b in zip(path, path[1:]))
    return {"found": found, "operations": pops, "storage": len(g), "path": path,
            "length": length, "switches": switches, "k": state["k"], "targets": targets}
