"""The core's own clocks per query (no Python call overhead): weighted A*'s
``wall_time_s`` against the one-call corridor's ``guide_seconds +
search_seconds``, best of --repeat per query, interleaved, geometric mean of
the per-query ratios to A* (docs/benchmarks.md, "Corridor in one native call").

    .venv/bin/python perf/corridor_core_clocks.py datasets/llm_astar/environment_50_30.json --limit 200
"""

from __future__ import annotations

import argparse
import math
import sys

from mmp_astar import CorridorSpec, Searcher
from mmp_astar.bench.datasets import dataset_diagonal, load_dataset


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dataset")
    p.add_argument("--limit", type=int, default=200)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--weights", default="1.35,1.5")
    p.add_argument("--corridors", default="1.2/ring0/block3,1.35/ring0/block6")
    a = p.parse_args()
    items = [it for it in load_dataset(a.dataset) if it.problem is None][: a.limit]
    diagonal = dataset_diagonal(items)
    rows = ["astar"] + [f"wastar:{w}" for w in a.weights.split(",")] + [f"native:{c}" for c in a.corridors.split(",")]
    times = {r: [] for r in rows}
    made = {}
    for it in items:
        if it.map_id not in made:
            made.clear()
            made[it.map_id] = {}
            for r in rows:
                if r.startswith("native:"):
                    w, ring, block = r[7:].split("/")
                    spec = CorridorSpec(int(ring[4:]), int(block[5:]))
                    s = Searcher(it.scene.grid, diagonal=diagonal, mode="reference", weight=float(w), corridor=spec)
                else:
                    w = float(r.split(":")[1]) if ":" in r else 1.0
                    s = Searcher(it.scene.grid, diagonal=diagonal, mode="reference", weight=w)
                made[it.map_id][r] = s
                s.search(it.start, it.goal)  # the map's build, before the timing
        best = {r: math.inf for r in rows}
        for _ in range(a.repeat):
            for r in rows:
                res = made[it.map_id][r].search(it.start, it.goal)
                t = res.guide_seconds + res.search_seconds if r.startswith("native:") else res.wall_time_s
                best[r] = min(best[r], t)
        for r in rows:
            times[r].append(max(best[r], 1e-9))
    print(f"{a.dataset}: {len(items)} queries, core clocks, best of {a.repeat}\n")
    print("| row | core time % of A* (geo) | us per query (mean) |")
    print("|---|---|---|")
    for r in rows:
        ratio = math.exp(sum(math.log(x / b) for x, b in zip(times[r], times["astar"])) / len(items))
        print(f"| {r} | {100 * ratio:.1f} | {1e6 * sum(times[r]) / len(items):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
