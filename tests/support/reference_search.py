"""An independent, deliberately plain re-implementation of reference-mode
search, written from docs/design.md section 5 (and the structure of the authors'
published LLM-A* code: a dict of g values, a CLOSED list, heapq entries
(f, (x, y))). It shares no code with the native core; tests compare the two
query by query. Slow on purpose: clarity over speed.
"""

from __future__ import annotations

import heapq
import math

MOTIONS = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]


def reference_search(
    blocked,
    start,
    goal,
    waypoints=(),
    alpha=1.0,
    weights=None,
    *,
    compat=False,
    diagonal="always",
    switch_on_free_only=False,
    admissible_finish=False,
    costs=None,
):
    """blocked: set of (x, y) cells (the map's border included); the map is
    assumed closed by its border so neighbours never leave it.

    Options beyond the authors' code, from their one-line definitions in the
    core's SearchOptions: ``diagonal="no-corner-cut"`` (a diagonal step needs
    both cells beside it free; otherwise the cell is generated like a blocked
    one), ``switch_on_free_only`` (only a collision-free step onto the target
    advances it) and ``admissible_finish`` (no waypoint term once the target
    is the goal). ``weights``: a function (k, targets) -> weight of the
    waypoint term, for decay schedules other than the paper's alpha**k.

    ``costs``: a dict (x, y) -> cost of every free cell (docs/design.md
    section 5.9): a step costs its length times the cost of the cell it
    enters, and both heuristic terms are multiplied by the least cost.

    compat=True is the published LLM-A* (docs/design.md section 5, compat llm-astar):
    ``waypoints`` is the full target list that ``llm_astar_targets`` builds,
    used as it is, and the goal term is doubled even when it holds no waypoint."""
    assert diagonal in ("always", "no-corner-cut")
    start, goal = tuple(start), tuple(goal)
    if compat:
        targets = [tuple(w) for w in waypoints]
        assert targets[0] == start and targets[-1] == goal
    else:
        targets = [start] + [tuple(w) for w in waypoints if tuple(w) not in blocked] + [goal]
    state = {"i": 1, "k": 0}

    def target():
        return targets[state["i"]]

    # The authors' A* is a separate class with f = g + h; their LLM-A* with
    # waypoints adds alpha^k * |s - t|, the goal being the last target (and
    # with none, the only one: f = g + 2h).
    guided = len(targets) > 2 or compat
    least = 1.0 if not costs else min(costs.values())

    def f_value(s, g):
        if not guided:
            return g[s] + least * math.hypot(goal[0] - s[0], goal[1] - s[1])
        t = target()
        if admissible_finish and t == goal:
            return g[s] + least * math.hypot(goal[0] - s[0], goal[1] - s[1])
        h = least * math.hypot(goal[0] - s[0], goal[1] - s[1])
        ht = math.hypot(t[0] - s[0], t[1] - s[1])
        wk = alpha ** state["k"] if weights is None else weights(state["k"], targets)
        return g[s] + (h + wk * least * ht)

    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    pops = 0
    open_heap = [(f_value(start, g), start)]
    switches = []
    rekeys = 0  # heap entries rewritten at switches (the core's `rekeys`)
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
            free_step = n not in blocked
            if free_step and diagonal == "no-corner-cut" and dx and dy:
                free_step = (s[0] + dx, s[1]) not in blocked and (s[0], s[1] + dy) not in blocked
            if n == target() and target() != goal and (free_step or not switch_on_free_only):
                state["i"] += 1
                state["k"] += 1
                switches.append((pops, s, n))
                rekeys += len(open_heap)
                open_heap = [(f_value(c, g), c) for _, c in open_heap]
                heapq.heapify(open_heap)
            if n in closed:
                continue
            if n not in g:
                g[n] = math.inf
            step = math.hypot(dx, dy) if free_step else math.inf
            if costs is not None and free_step:
                step = step * costs[n]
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
    return {
        "found": found,
        "operations": pops,
        "storage": len(g),
        "path": path,
        "length": length,
        "switches": switches,
        "k": state["k"],
        "rekeys": rekeys,
        "targets": targets,
    }


def blocked_cells(scene):
    """A Scene's blocked cells as the set of (x, y) the reference reads."""
    ys, xs = scene.occupancy.nonzero()
    return set(zip(xs.tolist(), ys.tolist()))


def schedule_weight(decay, alpha):
    """The decay schedules of docs/design.md section 5 and search.hpp written out again, independently:
    (k, targets) -> weight of the waypoint term while targets[k + 1] is the target."""

    def weight(k, targets):
        n = len(targets) - 2
        legs = [math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2) for a, b in zip(targets, targets[1:])]
        if decay == "per-switch":
            e = k
        elif decay == "normalised" or sum(legs) == 0:
            e = k / n
        else:  # progress: share of the guide polyline passed
            e = sum(legs[:k]) / sum(legs)
        return alpha**e

    return weight


# ------------------------------------------------------------------ compat llm-astar, from the raw JSON


def _border(width, height):
    cells = {(x, y) for x in range(width) for y in (0, height - 1)}
    return cells | {(x, y) for x in (0, width - 1) for y in range(height)}


def llm_astar_blocked(env):
    """Blocked cells of a map as compat rule 1 reads it: the border and every
    barrier cell, both ends included, except barriers of zero length."""
    width, height = env["range_x"][1], env["range_y"][1]
    blocked = _border(width, height)
    for y, a, b in env["horizontal_barriers"]:
        if a != b:
            blocked |= {(x, y) for x in range(min(a, b), max(a, b) + 1)}
    for x, a, b in env["vertical_barriers"]:
        if a != b:
            blocked |= {(x, y) for y in range(min(a, b), max(a, b) + 1)}
    return {(x, y) for x, y in blocked if 0 <= x < width and 0 <= y < height}


def llm_astar_targets(env, start, goal, nodes):
    """The target list compat rule 2 builds from model waypoints: drop nodes in
    the obstacle set (border + barrier cells with the end excluded) or outside
    1 < x < W-2, 1 < y < H-2; keep the rest as given; start first unless it is
    already first, goal last unless it is already last."""
    width, height = env["range_x"][1], env["range_y"][1]
    obstacles = _border(width, height)
    for y, a, b in env["horizontal_barriers"]:
        obstacles |= {(x, y) for x in range(a, b)}
    for x, a, b in env["vertical_barriers"]:
        obstacles |= {(x, y) for y in range(a, b)}
    targets = [tuple(n) for n in nodes if tuple(n) not in obstacles and 1 < n[0] < width - 2 and 1 < n[1] < height - 2]
    if not targets or targets[0] != tuple(start):
        targets.insert(0, tuple(start))
    if targets[-1] != tuple(goal):
        targets.append(tuple(goal))
    return targets
