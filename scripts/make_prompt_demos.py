#!/usr/bin/env python3
"""Write the LLM prompt templates (prompts/llm_*.txt) with our own demonstrations.

Each demonstration is a made-up 51 x 31 map (border cells blocked, like the
LLM-A* dataset) with a start and a goal whose straight line is blocked. Its
waypoints are the turning points of an optimal 8-connected path, thinned
greedily: a turning point is skipped when the straight (Bresenham) line from
the previous kept point to the next one is free. A Bresenham line between two
cells is itself an octile-optimal path, so the thinned polyline keeps the
optimal length and every demonstration is correct by construction. The
Thought / Evaluation sentences are generated from the same geometry, so they
always agree with the numbers.

The optimal path comes from ``mmp_astar.search`` when the native core is
built; otherwise from a small Dijkstra below with the same move model
(8-connected, diagonal cost sqrt(2), diagonal steps allowed between blocked
cells that touch at a corner, target cell must be free). Both give optimal
paths; they may pick different ones among equals, so the demo waypoints can
differ slightly, but each set is valid (tests/guidance/test_prompts.py checks that with
``mmp_astar.search``).

Usage: ``python scripts/make_prompt_demos.py`` (writes) or ``--check`` (exit 1
when the files on disk differ from what would be written).
"""

from __future__ import annotations

import argparse
import heapq
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
WIDTH, HEIGHT = 51, 31

# Our own maps: barriers [y, x_start, x_end] / [x, y_start, y_end], inclusive.
DEMOS = [
    {"horizontal": [[14, 1, 32]], "vertical": [[38, 5, 29]], "start": (6, 6), "goal": (44, 24)},
    {"horizontal": [[8, 10, 40], [22, 10, 40]], "vertical": [[25, 9, 21]], "start": (5, 15), "goal": (45, 16)},
    {"horizontal": [[20, 12, 34]], "vertical": [[12, 1, 20], [34, 8, 20]], "start": (22, 12), "goal": (45, 14)},
    {
        "horizontal": [[10, 1, 18], [10, 24, 49], [24, 8, 30]],
        "vertical": [[30, 11, 24]],
        "start": (10, 4),
        "goal": (36, 27),
    },
    {"horizontal": [[16, 12, 38]], "vertical": [[20, 4, 15]], "start": (26, 6), "goal": (23, 27)},
]
N_STANDARD, N_REASONING = 5, 3

ORDINALS = ["First", "Second", "Third", "Fourth", "Fifth", "Sixth", "Seventh", "Eighth", "Ninth", "Tenth"]

HEADER = (
    "Find a path from the start point to the goal point that goes around every obstacle and is as "
    "short as possible.\n"
    "Horizontal barriers are written as [y, x_start, x_end] and vertical barriers as "
    "[x, y_start, y_end]; a barrier blocks every cell from its start to its end, both included.\n"
    'End your answer with the path in the form "Generated Path: [[x1, y1], [x2, y2], ...]".\n'
)
HEADER_COT = HEADER + (
    "Before the path, write a Thought that names the barriers in the way and how the path gets around them.\n"
)
HEADER_REPE = HEADER + (
    "Build the path one point at a time: in each iteration give a Thought, the Selected Point and an "
    "Evaluation of that point; then give the whole path.\n"
)


# ------------------------------------------------------------------ geometry


def occupancy(demo: dict) -> np.ndarray:
    occ = np.zeros((HEIGHT, WIDTH), dtype=bool)
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    for y, a, b in demo["horizontal"]:
        occ[y, a : b + 1] = True
    for x, a, b in demo["vertical"]:
        occ[a : b + 1, x] = True
    return occ


def _dijkstra(occ: np.ndarray, start, goal) -> list:
    """Private fallback: optimal 8-connected path, diagonal sqrt(2), corner cutting allowed."""
    h, w = occ.shape
    dist = {start: 0.0}
    parent = {start: None}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, cell = heapq.heappop(heap)
        if cell in done:
            continue
        done.add(cell)
        if cell == goal:
            break
        x, y = cell
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == dy == 0:
                    continue
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or occ[ny, nx]:
                    continue
                nd = d + (math.sqrt(2.0) if dx and dy else 1.0)
                if nd < dist.get((nx, ny), math.inf) - 1e-12:
                    dist[(nx, ny)] = nd
                    parent[(nx, ny)] = cell
                    heapq.heappush(heap, (nd, (nx, ny)))
    if goal not in done:
        raise SystemExit(f"demo goal {goal} is unreachable from {start}")
    path = [goal]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    return path[::-1]


def shortest_path(occ: np.ndarray, start, goal) -> list:
    try:
        import mmp_astar
        import mmp_astar._core  # noqa: F401
    except ImportError:
        return _dijkstra(occ, start, goal)
    result = mmp_astar.search(occ, start, goal, mode="reference")
    if not result.found:
        raise SystemExit(f"demo goal {goal} is unreachable from {start}")
    return [tuple(p) for p in result.path]


def line_cells(a, b) -> list:
    """Bresenham cells from a to b, both included (max(|dx|, |dy|) + 1 cells)."""
    (x0, y0), (x1, y1) = a, b
    dx, dy = abs(x1 - x0), -abs(y1 - y0)
    sx, sy = (1 if x1 > x0 else -1), (1 if y1 > y0 else -1)
    err = dx + dy
    cells = [(x0, y0)]
    while (x0, y0) != (x1, y1):
        e2 = 2 * err
        if e2 >= dy:
            err += dy
            x0 += sx
        if e2 <= dx:
            err += dx
            y0 += sy
        cells.append((x0, y0))
    return cells


def line_clear(occ: np.ndarray, a, b) -> bool:
    return all(not occ[y, x] for x, y in line_cells(a, b))


def turning_points(path: list) -> list:
    pts = [path[0]]
    for prev, cur, nxt in zip(path, path[1:], path[2:]):
        if (cur[0] - prev[0], cur[1] - prev[1]) != (nxt[0] - cur[0], nxt[1] - cur[1]):
            pts.append(cur)
    pts.append(path[-1])
    return pts


def coarse_waypoints(occ: np.ndarray, path: list) -> list:
    """Turning points of ``path``, keeping only those the straight lines need."""
    pts = turning_points(path)
    kept = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not line_clear(occ, pts[i], pts[j]):
            j -= 1
        kept.append(pts[j])
        i = j
    return kept


def octile(a, b) -> float:
    dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


# ------------------------------------------------------------------ wording


def pt(p) -> str:
    return f"[{p[0]}, {p[1]}]"


def plist(ps) -> str:
    return "[" + ", ".join(pt(p) for p in ps) + "]"


def describe(kind: str, bar) -> str:
    if kind == "h":
        return f"the horizontal barrier at y={bar[0]} (x from {bar[1]} to {bar[2]})"
    return f"the vertical barrier at x={bar[0]} (y from {bar[1]} to {bar[2]})"


def barrier_at(demo: dict, cell):
    x, y = cell
    for bar in demo["horizontal"]:
        if bar[0] == y and bar[1] <= x <= bar[2]:
            return "h", bar
    for bar in demo["vertical"]:
        if bar[0] == x and bar[1] <= y <= bar[2]:
            return "v", bar
    return None


def first_blocker(demo: dict, occ: np.ndarray, a, b):
    for cell in line_cells(a, b):
        if occ[cell[1], cell[0]]:
            return barrier_at(demo, cell)
    return None


def nearest_barrier(demo: dict, p):
    """The barrier closest to p (Chebyshev distance to its cells) and the end of it p is beside."""
    best = None
    for kind, bars in (("h", demo["horizontal"]), ("v", demo["vertical"])):
        for bar in bars:
            line, a, b = bar
            along, across = (p[0], p[1]) if kind == "h" else (p[1], p[0])
            d = max(abs(across - line), max(a - along, 0, along - b))
            end = a if abs(along - a) < abs(along - b) else b
            if best is None or d < best[0]:
                best = (d, kind, bar, end)
    _, kind, bar, end = best
    return kind, bar, end


def end_phrase(kind: str, bar, end: int) -> str:
    axis = "x" if kind == "h" else "y"
    return f"the {axis}={end} end of {describe(kind, bar)}"


def cot_thought(demo: dict, occ: np.ndarray, wps: list) -> str:
    s, g = wps[0], wps[-1]
    blockers = []
    for cell in line_cells(s, g):
        hit = barrier_at(demo, cell) if occ[cell[1], cell[0]] else None
        if hit and hit not in blockers:
            blockers.append(hit)
    parts = [
        f"The straight line from {pt(s)} to {pt(g)} runs into "
        + " and then ".join(describe(k, b) for k, b in blockers)
        + "."
    ]
    # Consecutive waypoints around the same barrier end are told as one turn.
    groups: list = []
    for w in wps[1:-1]:
        where = nearest_barrier(demo, w)
        if groups and groups[-1][0] == where:
            groups[-1][1].append(w)
        else:
            groups.append((where, [w]))
    prev = s
    for (kind, bar, end), pts in groups:
        via = " and ".join(pt(w) for w in pts)
        parts.append(f"From {pt(prev)}, pass {end_phrase(kind, bar, end)} through {via}.")
        prev = pts[-1]
    parts.append(f"From {pt(wps[-2])} the goal {pt(g)} is in clear view, so go straight to it.")
    return " ".join(parts)


def repe_block(demo: dict, occ: np.ndarray, wps: list) -> list:
    lines = []
    g = wps[-1]
    for i, (cur, nxt) in enumerate(zip(wps, wps[1:])):
        lines.append(f"-- {ORDINALS[i]} Iteration on {pt(cur)}")
        if nxt == g:
            lines.append(f"Thought: The straight line from {pt(cur)} to the goal {pt(g)} crosses no barrier.")
            lines.append(f"Selected Point: {pt(g)}")
            lines.append("Evaluation: The goal is reached.")
            break
        hit = first_blocker(demo, occ, cur, g)
        kind, bar, end = nearest_barrier(demo, nxt)
        blocked_by = describe(*hit) if hit else "a barrier"
        lines.append(
            f"Thought: The straight line from {pt(cur)} to the goal {pt(g)} is blocked by "
            f"{blocked_by}. Go around {end_phrase(kind, bar, end)}."
        )
        lines.append(f"Selected Point: {pt(nxt)}")
        lines.append(
            f"Evaluation: The segment from {pt(cur)} to {pt(nxt)} is free, and {pt(nxt)} "
            f"clears {end_phrase(kind, bar, end)}."
        )
    return lines


def barriers_text(bars) -> str:
    return "[" + ", ".join("[" + ", ".join(str(v) for v in b) + "]" for b in bars) + "]"


def render(variant: str, solved: list) -> str:
    header = {"standard": HEADER, "cot": HEADER_COT, "repe": HEADER_REPE}[variant]
    n = N_STANDARD if variant == "standard" else N_REASONING
    blocks = []
    for demo, occ, wps in solved[:n]:
        lines = [
            f"Start Point: {pt(demo['start'])}",
            f"Goal Point: {pt(demo['goal'])}",
            f"Horizontal Barriers: {barriers_text(demo['horizontal'])}",
            f"Vertical Barriers: {barriers_text(demo['vertical'])}",
        ]
        if variant == "cot":
            lines.append("Thought: " + cot_thought(demo, occ, wps))
        elif variant == "repe":
            lines.extend(repe_block(demo, occ, wps))
        lines.append(f"Generated Path: {plist(wps)}")
        blocks.append("\n".join(lines))
    query = [
        "{size_line}Start Point: {start}",
        "Goal Point: {goal}",
        "Horizontal Barriers: {horizontal_barriers}",
        "Vertical Barriers: {vertical_barriers}",
    ]
    # Where the model's answer begins: the reasoning variants start with their first step.
    query.append({"standard": "Generated Path:", "cot": "Thought:", "repe": "-- First Iteration on {start}"}[variant])
    return header + "\n" + "\n\n".join(blocks) + "\n\n" + "\n".join(query) + "\n"


def solve_all() -> list:
    solved = []
    for demo in DEMOS:
        occ = occupancy(demo)
        s, g = demo["start"], demo["goal"]
        if occ[s[1], s[0]] or occ[g[1], g[0]]:
            raise SystemExit(f"demo start/goal blocked: {demo}")
        if line_clear(occ, s, g):
            raise SystemExit(f"demo straight line is not blocked: {demo}")
        path = shortest_path(occ, s, g)
        wps = coarse_waypoints(occ, path)
        solved.append((demo, occ, wps))
    return solved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the files on disk, write nothing")
    ap.add_argument("--out", type=Path, default=ROOT / "prompts")
    args = ap.parse_args(argv)
    solved = solve_all()
    stale = []
    for variant in ("standard", "cot", "repe"):
        text = render(variant, solved)
        path = args.out / f"llm_{variant}.txt"
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(path)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    if stale:
        print("out of date: " + ", ".join(map(str, stale)), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
