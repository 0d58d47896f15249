"""Native speed at identical counts: our core against a plain-Python
implementation of the same reference rules (tests/support/reference_search.py, written
like the authors' published LLM-A* code: dict of g, heapq of (f, (x, y))).

Every query of the LLM-A* dataset runs in both, with seeded random waypoints
for LLM-A* (alpha 1) and MMP-A* (alpha 0.7); operations, storage and path must
agree exactly before any time is reported.

    .venv/bin/python perf/bench_reference.py [--maps N]
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import time

import numpy as np

import mmp_astar

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "support"))
from reference_search import reference_search  # noqa: E402

DATASET = os.path.join(HERE, "..", "datasets", "llm_astar", "environment_50_30.json")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=100, help="first N maps of the dataset (10 queries each)")
    args = ap.parse_args(argv)
    scenes = mmp_astar.load_maps(DATASET)[: args.maps]
    rng = random.Random(5)
    jobs = []
    for scene in scenes:
        ys, xs = np.nonzero(scene.occupancy)
        blocked = set(zip(xs.tolist(), ys.tolist()))
        for q in scene.queries:
            wps = [(rng.randint(1, scene.width - 2), rng.randint(1, scene.height - 2)) for _ in range(3)]
            for alpha, w in ((1.0, []), (1.0, wps), (0.7, wps)):
                jobs.append((scene, blocked, q.start, q.goal, w, alpha))
    t0 = time.perf_counter()
    ref = [reference_search(b, s, g, w, a) for _, b, s, g, w, a in jobs]
    t_ref = time.perf_counter() - t0
    searchers = {id(sc): mmp_astar.Searcher(sc.grid) for sc in scenes}
    t0 = time.perf_counter()
    ours = [searchers[id(sc)].search(s, g, w, alpha=a, mode="reference") for sc, _, s, g, w, a in jobs]
    t_ours = time.perf_counter() - t0
    for r, o in zip(ref, ours):
        assert (r["operations"], r["storage"], r["path"]) == (o.operations, o.storage, o.path)
    ops = sum(o.operations for o in ours)
    core = sum(o.wall_time_s for o in ours)
    print(f"{len(jobs)} searches (A*, LLM-A*, MMP-A* 0.7 on {len(scenes) * 10} queries), counts identical")
    print(f"python reference {t_ref:8.3f} s   native core {t_ours:8.3f} s   speed-up x{t_ref / t_ours:,.0f}")
    print(
        f"native: {ops / t_ours / 1e6:.2f} M operations/s with the Python call per search, "
        f"{ops / core / 1e6:.2f} M/s in the core alone ({core:.3f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
