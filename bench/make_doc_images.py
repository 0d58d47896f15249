"""Regenerate the example pictures in docs/images/ (what the VLM sees, and a
result picture).

    PYTHONPATH=python python bench/make_doc_images.py [OUT_DIR]

Uses the public LLM-A* dataset map 0 (51 x 31) when present and a seeded
synthetic 400 x 240 map with irregular obstacles. The result pictures use
``mmp_astar.search(..., record_sets=True)`` when the native core is built,
else a small pure-Python stand-in of the reference search (SPEC section 5),
good enough for an illustration.
"""

from __future__ import annotations

import heapq
import json
import math
import os
import sys
from types import SimpleNamespace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))

from mmp_astar import render  # noqa: E402

DATASET = os.path.join(HERE, "..", "..", "shared", "datasets", "llm_astar", "environment_50_30.json")


def barrier_scene(w, h, horizontal, vertical, irregular=()):
    """Bordered map from [y, x0, x1] / [x, y0, y1] barriers (inclusive ends)."""
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for y, x0, x1 in horizontal:
        if 0 <= y < h:
            occ[y, max(0, x0):min(w - 1, x1) + 1] = True
    for x, y0, y1 in vertical:
        if 0 <= x < w:
            occ[max(0, y0):min(h - 1, y1) + 1, x] = True
    for ob in irregular:
        for x, y in ob.cells:
            occ[y, x] = True
    return SimpleNamespace(width=w, height=h, occupancy=occ, irregular_obstacles=list(irregular))


def circle(cx, cy, r, w, h):
    """Circle obstacle with its conservative raster (cell square meets the disc)."""
    cells = []
    for y in range(max(0, int(cy - r) - 1), min(h, int(cy + r) + 2)):
        for x in range(max(0, int(cx - r) - 1), min(w, int(cx + r) + 2)):
            dx = max(abs(x - cx) - 0.5, 0.0)
            dy = max(abs(y - cy) - 0.5, 0.0)
            if dx * dx + dy * dy <= r * r:
                cells.append((x, y))
    return SimpleNamespace(kind="circle", center=(cx, cy), radius=r, cells=cells)


def polygon(verts, w, h):
    """Polygon obstacle; raster by sampling each cell finely (illustration only)."""
    from PIL import Image, ImageDraw
    k = 8
    im = Image.new("1", (w * k, h * k), 0)
    ImageDraw.Draw(im).polygon([((u + 0.5) * k, (v + 0.5) * k) for u, v in verts], fill=1, outline=1)
    a = np.asarray(im, dtype=bool).reshape(h, k, w, k).any(axis=(1, 3))
    ys, xs = np.nonzero(a)
    return SimpleNamespace(kind="polygon", vertices=list(verts), cells=list(zip(xs.tolist(), ys.tolist())),
                           center=tuple(np.mean(verts, axis=0)))


def py_search(occ, start, goal, waypoints=(), alpha=1.0):
    """Reference-mode search stand-in (Euclidean h, target switch on generation)."""
    h, w = occ.shape
    targets = [tuple(start)] + [tuple(p) for p in waypoints if not occ[p[1], p[0]]] + [tuple(goal)]
    ti, k = 1, 0
    dist = lambda a, b: math.hypot(a[0] - b[0], a[1] - b[1])  # noqa: E731
    fkey = lambda g, s: g + (dist(s, goal) + alpha ** k * (dist(s, targets[ti]) if ti < len(targets) - 1 else 0.0))  # noqa: E731,E501
    gs = {tuple(start): 0.0}
    parent = {}
    heap = [(fkey(0.0, tuple(start)), start[0], start[1])]
    closed, seen = set(), {tuple(start)}
    ops = 0
    moves = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]
    while heap:
        _, x, y = heapq.heappop(heap)
        ops += 1
        s = (x, y)
        if s in closed:
            continue
        closed.add(s)
        if s == tuple(goal):
            break
        for dx, dy in moves:
            n = (x + dx, y + dy)
            if not (0 <= n[0] < w and 0 <= n[1] < h):
                continue
            seen.add(n)
            if ti < len(targets) - 1 and n == targets[ti]:
                ti, k = ti + 1, k + 1
                heap = [(fkey(gs[(a, b)], (a, b)), a, b) for _, a, b in heap]
                heapq.heapify(heap)
            if n in closed or occ[n[1], n[0]]:
                continue
            g = gs[s] + (1.0 if dx == 0 or dy == 0 else math.sqrt(2.0))
            if g < gs.get(n, math.inf):
                gs[n] = g
                parent[n] = s
                heapq.heappush(heap, (fkey(g, n), n[0], n[1]))
    found = tuple(goal) in closed
    path = []
    if found:
        p = tuple(goal)
        while p != tuple(start):
            path.append(p)
            p = parent[p]
        path = [tuple(start)] + path[::-1]
    length = sum(dist(a, b) for a, b in zip(path, path[1:]))
    opened = [c for c in gs if c not in closed]
    return SimpleNamespace(found=found, path=path, waypoints=targets, operations=ops, storage=len(seen),
                           expansions=len(closed), length=length, closed_cells=sorted(closed),
                           open_cells=sorted(opened))


def search(occ, start, goal, waypoints=(), alpha=1.0):
    try:
        import mmp_astar
        return mmp_astar.search(occ, start, goal, waypoints=waypoints, alpha=alpha, record_sets=True)
    except (ImportError, AttributeError, TypeError):
        return py_search(occ, start, goal, waypoints, alpha)


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)

    def save(img, name):
        data = render.to_png_bytes(img)
        with open(os.path.join(out_dir, name), "wb") as f:
            f.write(data)
        print(f"{name}: {img.width} x {img.height}, {len(data) // 1024} KB")

    # 51 x 31 map from the LLM-A* dataset (or a copy of its map 0).
    if os.path.exists(DATASET):
        with open(DATASET) as f:
            env = json.load(f)[0]
    else:
        env = {"range_x": [0, 51], "range_y": [0, 31], "horizontal_barriers": [[10, 0, 25], [15, 30, 50]],
               "vertical_barriers": [[25, 10, 22]], "start_goal": [[[5, 5], [20, 20]]]}
    w, h = env["range_x"][1], env["range_y"][1]
    blob = circle(38.0, 24.0, 3.2, w, h)
    small = barrier_scene(w, h, env["horizontal_barriers"], env["vertical_barriers"], [blob])
    start, goal = tuple(env["start_goal"][0][0]), tuple(env["start_goal"][0][1])
    cands = [(12, 6), (28, 8), (27, 14), (24, 21)]  # 4 is a bad one: next to the wall
    clean, marked = render.vlm_images(small, start, goal, cands)
    save(clean, "vlm_clean_51x31.png")
    save(marked, "vlm_waypoints_51x31.png")
    _, ticked = render.vlm_images(small, start, goal, cands, ticks=True)
    save(ticked, "vlm_waypoints_51x31_ticks.png")

    # 400 x 240 synthetic map with barriers, a polygon and a circle.
    rng = np.random.default_rng(7)
    W, H = 400, 240
    hb = [[int(rng.integers(10, H - 10)), int(x0), int(x0 + rng.integers(30, 120))]
          for x0 in rng.integers(0, W - 60, 14)]
    vb = [[int(rng.integers(10, W - 10)), int(y0), int(y0 + rng.integers(20, 90))]
          for y0 in rng.integers(0, H - 40, 14)]
    obs = [polygon([(150, 40), (200, 30), (215, 80), (170, 105), (140, 80)], W, H),
           circle(300.0, 170.0, 22.0, W, H), circle(80.0, 190.0, 14.0, W, H)]
    big = barrier_scene(W, H, hb, vb, obs)
    occ = big.occupancy
    bstart, bgoal = (20, 20), (380, 220)
    for p in (bstart, bgoal):
        occ[p[1], p[0]] = False
    bc = [(90, 60), (180, 140), (260, 120), (330, 210), (350, 60)]
    _, bmarked = render.vlm_images(big, bstart, bgoal, bc)
    save(bmarked, "vlm_waypoints_400x240.png")

    # Result pictures on the small map: A*, LLM-A* (all candidates),
    # MMP-A* (candidate 4 discarded by the "VLM", alpha 0.7).
    occ = small.occupancy
    kept = cands[:3]
    panels = [("A*", search(occ, start, goal)),
              ("LLM-A*", search(occ, start, goal, cands, 1.0)),
              ("MMP-A*", search(occ, start, goal, kept, 0.7), [cands[3]])]
    save(render.result_image(small, start, goal, panels[2][1], title="MMP-A*", discarded=[cands[3]]),
         "result_mmp_51x31.png")
    save(render.comparison_image(small, start, goal, panels, size=420), "comparison_51x31.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "docs", "images"))
