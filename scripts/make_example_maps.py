"""Writes the small example maps under examples/ that the README's commands use,
one per input format a user brings: a MovingAI maze (.map + .scen), a ROS map
(YAML + PGM), a saved costmap of that ROS map (8-bit PGM of Nav2's values) and
a PNG of one room plan. Deterministic; rerun it after changing
it and commit what it writes:

    PYTHONPATH=python .venv/bin/python scripts/make_example_maps.py

The .scen lengths come from the core's A* with the MovingAI rule
(no-corner-cut, octile costs); tests/core/test_movingai.py checks the rule against
an independent Dijkstra.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def maze(cells_x: int, cells_y: int, seed: int) -> np.ndarray:
    """A perfect maze (depth-first carving), corridors one cell wide: [y, x], True = wall."""
    rng = random.Random(seed)
    h, w = 2 * cells_y + 1, 2 * cells_x + 1
    wall = np.ones((h, w), bool)
    stack = [(0, 0)]
    seen = {(0, 0)}
    wall[1, 1] = False
    while stack:
        cx, cy = stack[-1]
        nexts = [
            (cx + dx, cy + dy)
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= cx + dx < cells_x and 0 <= cy + dy < cells_y and (cx + dx, cy + dy) not in seen
        ]
        if not nexts:
            stack.pop()
            continue
        nx, ny = rng.choice(nexts)
        wall[2 * cy + 1 + (ny - cy), 2 * cx + 1 + (nx - cx)] = False
        wall[2 * ny + 1, 2 * nx + 1] = False
        seen.add((nx, ny))
        stack.append((nx, ny))
    # A few extra openings, so that diagonal rules and shortcuts matter.
    for _ in range(cells_x * cells_y // 6):
        y, x = rng.randrange(1, h - 1), rng.randrange(1, w - 1)
        if (y % 2) != (x % 2):
            wall[y, x] = False
    return wall


def room_plan(width: int, height: int) -> np.ndarray:
    """Four rooms around a corridor, with doors: [y, x], True = wall."""
    occ = np.zeros((height, width), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    mid_y, mid_x = height // 2, width // 2
    occ[mid_y - 3, :] = occ[mid_y + 3, :] = True  # the corridor's walls
    occ[:, mid_x] = True
    occ[mid_y - 2 : mid_y + 3, mid_x] = False  # the corridor runs through
    for x in (width // 4, 3 * width // 4):  # a door into each room
        occ[mid_y - 3, x - 1 : x + 2] = False
        occ[mid_y + 3, x - 1 : x + 2] = False
    occ[height // 5 : height // 5 + 4, width // 8 : width // 8 + 6] = True  # furniture
    occ[4 * height // 5 - 3 : 4 * height // 5 + 1, 5 * width // 8 : 5 * width // 8 + 8] = True
    return occ


def write_movingai(wall: np.ndarray, name: str, queries) -> None:
    import mmp_astar
    from mmp_astar.files import atomic_write_text

    h, w = wall.shape
    rows = ["".join("@" if b else "." for b in row) for row in wall]
    atomic_write_text(EXAMPLES / f"{name}.map", f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"]
    for bucket, (s, g) in enumerate(queries):
        r = mmp_astar.search(wall, s, g, heuristic="octile", diagonal="no-corner-cut", mode="reference")
        assert r.found, (s, g)
        lines.append(f"{bucket}\t{name}.map\t{w}\t{h}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t{r.length:.8f}")
    atomic_write_text(EXAMPLES / f"{name}.map.scen", "\n".join(lines) + "\n")


def write_pgm(occ: np.ndarray, path: Path) -> None:
    """Binary PGM (P5), ROS map_server's trinary convention: 0 occupied, 254 free, 205 unknown."""
    from mmp_astar.files import atomic_write_bytes

    pixels = np.where(occ, 0, 254).astype(np.uint8)
    h, w = occ.shape
    atomic_write_bytes(path, f"P5\n{w} {h}\n255\n".encode() + pixels.tobytes())


# The saved costmap's robot: an inscribed radius of 0.08 m (the doors, 0.15 m
# wide, let it through), Nav2's default inflation radius and scaling factor.
COSTMAP_ROBOT = {"robot_radius": 0.08, "inflation_radius": 0.55, "cost_scaling_factor": 10.0}


def nav2_costmap(occ: np.ndarray, resolution: float) -> np.ndarray:
    """Nav2's inflation layer's values as a costmap saves them, uint8 [y, x]:
    254 on an obstacle, 253 within the inscribed radius, 252 exp(-k (d - r))
    truncated out to the inflation radius, 0 beyond (d from cell centres)."""
    import mmp_astar

    r, reach, k = (COSTMAP_ROBOT[n] for n in ("robot_radius", "inflation_radius", "cost_scaling_factor"))
    # Cells first: the float32 distance's square rounds to the exact squared integer.
    cells = mmp_astar.distance_transform(occ).astype(np.float64)
    d = np.sqrt(np.round(cells * cells)) * resolution
    band = np.floor(252.0 * np.exp(-k * (d - r)))
    values = np.where(d <= reach, band, 0.0)
    values = np.where(d <= r, 253.0, values)
    return np.where(occ, 254.0, values).astype(np.uint8)


def main() -> int:
    from mmp_astar.files import atomic_write_bytes, atomic_write_text

    EXAMPLES.mkdir(exist_ok=True)
    wall = maze(31, 31, seed=7)  # 63 x 63
    free = [(x, y) for y in range(wall.shape[0]) for x in range(wall.shape[1]) if not wall[y, x]]
    rng = random.Random(11)
    pairs = [((1, 1), (61, 61))] + [tuple(rng.sample(free, 2)) for _ in range(9)]
    write_movingai(wall, "maze", pairs)

    room = room_plan(80, 60)
    write_pgm(room, EXAMPLES / "rooms.pgm")
    atomic_write_text(
        EXAMPLES / "rooms.yaml",
        "image: rooms.pgm\nresolution: 0.05\norigin: [-2.0, -1.5, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    costmap = nav2_costmap(room, 0.05)
    h, w = costmap.shape
    atomic_write_bytes(EXAMPLES / "rooms_costmap.pgm", f"P5\n{w} {h}\n255\n".encode() + costmap.tobytes())
    import io

    from PIL import Image

    png = io.BytesIO()
    Image.fromarray(np.where(room, 0, 255).astype(np.uint8)).save(png, format="PNG", optimize=True)
    atomic_write_bytes(EXAMPLES / "rooms.png", png.getvalue())
    written = "maze.map (+ .scen, {} queries), rooms.pgm + rooms.yaml, rooms_costmap.pgm, rooms.png".format(len(pairs))
    print(f"wrote {written} to {EXAMPLES}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
