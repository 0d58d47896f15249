"""Wall time of the block corridor against A*, per query (docs/benchmarks.md,
"Corridor in wall time").

For each query of a dataset (the first --limit), each row is timed as a user
runs it through the README's Python API, interleaved (row after row, query
after query) and the best of --repeat kept per query and row:
  astar             mmp_astar.search(grid, s, g, mode="reference")
  wastar:W          the same with weight W
  corridor:W/ringR/blockB
                    c = guide.corridor(scene, s, g, R, block=B), then
                    mmp_astar.search(grid, s, g, weight=W, corridor=c.search_option)
  native:W/ringR/blockB
                    the same query in one native call: a Searcher made once
                    per map with corridor=CorridorSpec(R, B), weight W, then
                    searcher.search(s, g) (route, corridor and search in C++)
  S:astar, S:wastar:W
                    A* / weighted A* through a Searcher made once per map
                    (searcher.search(s, g)): the baseline's own best call
  ...>L             the corridor row searching without a corridor (same
                    weight) when the coarse route has at most L nodes
                    (no corridor; the route is still found)
  ...~D             the corridor row searching without a corridor (same
                    weight), and without a guide call, when start and goal
                    are at most D blocks apart (Chebyshev)
The map's abstraction is built once per map before its queries are timed
(the build is the map's, not the query's). Printed per row: the geometric
mean over the queries of time / A* time and of (operations + guide
operations) / A* operations, in %, and the mean time per query in us.
--build also times each map's abstraction build per block side (a fresh
Grid of the same cells, best of --repeat) and prints per corridor row the
mean build, all work in time with the build shared by --per-map queries,
and the payback: the queries per map after which the build is paid for by
the mean time saved per query against A* and each S:/wastar row.

    .venv/bin/python perf/bench_corridor_time.py \\
        datasets/llm_astar/environment_50_30.json --limit 200
    .venv/bin/python perf/bench_corridor_time.py /tmp/scale --limit 100

The script uses only the public API, so it runs on older builds too: a
build and its predecessor can be timed back to back (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Callable, Dict, List

import mmp_astar
from mmp_astar import CorridorSpec, Grid, Searcher
from mmp_astar.bench.datasets import dataset_diagonal, load_dataset
from mmp_astar.guidance.offline.coarse import CoarseGuide

DEFAULT_ROWS = (
    "astar,wastar:1.35,wastar:1.5,corridor:1.35/ring0/block6,corridor:1.2/ring0/block3,corridor:1.1/ring1/block3"
)


def geomean(xs: List[float]) -> float:
    return math.exp(sum(math.log(x) for x in xs) / len(xs))


def corridor_parts(head: str):
    """(weight, ring, block) of ``corridor:W/ringR/blockB`` (or ``native:``)."""
    w_s, ring_s, block_s = head.split(":")[1].split("/")
    return float(w_s), int(ring_s[4:]), int(block_s[5:])


def searcher_of(spec: str, scene, diagonal: str, cache: dict):
    """The row's Searcher on this map (made once per map: its setup is the map's)."""
    if spec not in cache:
        if spec.startswith("native:"):
            w, ring, block = corridor_parts(spec)
            cache[spec] = Searcher(
                scene.grid, diagonal=diagonal, mode="reference", weight=w, corridor=CorridorSpec(ring, block)
            )
        else:
            w = float(spec.split(":")[2]) if spec.startswith("S:wastar:") else 1.0
            cache[spec] = Searcher(scene.grid, diagonal=diagonal, mode="reference", weight=w)
    return cache[spec]


def make_row(spec: str, guide: CoarseGuide, scene, grid, s, g, diagonal: str, cache: dict) -> Callable[[], int]:
    """A callable running one row's work for one query; returns its operations + guide operations."""
    search = mmp_astar.search
    if spec.startswith("native:"):
        native = searcher_of(spec, scene, diagonal, cache).search
        return lambda: (lambda r: r.operations + r.guide_operations)(native(s, g))
    if spec.startswith("S:"):
        plain = searcher_of(spec, scene, diagonal, cache).search
        return lambda: plain(s, g).operations
    if spec == "astar":
        return lambda: search(grid, s, g, diagonal=diagonal, mode="reference").operations
    if spec.startswith("wastar:"):
        w = float(spec.split(":")[1])
        return lambda: search(grid, s, g, diagonal=diagonal, mode="reference", weight=w).operations
    head, _, near = spec.partition("~")
    if near:  # no guide call at all when start and goal are at most D blocks apart
        run_far = make_row(head, guide, scene, grid, s, g, diagonal, cache)
        w = float(head.split(":")[1].split("/")[0])
        side = int(head.split("block")[1].split(">")[0])
        if max(abs(s[0] - g[0]), abs(s[1] - g[1])) // side <= int(near):
            return lambda: search(grid, s, g, diagonal=diagonal, mode="reference", weight=w).operations
        return run_far
    head, _, limit = spec.partition(">")
    w, ring, block = corridor_parts(head)

    def run() -> int:
        c = guide.corridor(scene, s, g, ring, block=block)
        option = c.search_option
        if limit and c.route_nodes <= int(limit):
            option = None
        r = search(grid, s, g, diagonal=diagonal, mode="reference", weight=w, corridor=option)
        return r.operations + c.guide_operations

    return run


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dataset")
    p.add_argument("--limit", type=int, default=200)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--rows", default=DEFAULT_ROWS)
    p.add_argument("--build", action="store_true", help="time each map's abstraction build and print the payback")
    p.add_argument("--per-map", type=int, default=1, help="queries per map sharing the build in 'all work'")
    a = p.parse_args()
    items = [it for it in load_dataset(a.dataset) if it.problem is None][: a.limit]
    diagonal = dataset_diagonal(items)
    rows = a.rows.split(",")
    guide = CoarseGuide(diagonal=diagonal)
    times: Dict[str, List[float]] = {r: [] for r in rows}
    work: Dict[str, List[float]] = {r: [] for r in rows}
    seen: Dict[str, dict] = {}
    blocks = sorted({corridor_parts(r.split(">")[0].split("~")[0])[2] for r in rows if ":" in r and "/" in r})
    builds: Dict[int, List[float]] = {b: [] for b in blocks}
    for it in items:
        scene, grid = it.scene, it.scene.grid
        first = it.map_id not in seen
        cache = seen.setdefault(it.map_id, {})
        calls = {r: make_row(r, guide, scene, grid, it.start, it.goal, diagonal, cache) for r in rows}
        if first:  # the map's builds, before its queries are timed
            for f in calls.values():
                f()
            if a.build:
                cells = grid.occupancy
                for b in blocks:
                    best_build = math.inf
                    for _ in range(a.repeat):
                        fresh = Grid(cells)
                        t0 = time.perf_counter_ns()
                        fresh.block_abstraction(b, diagonal=diagonal)
                        best_build = min(best_build, time.perf_counter_ns() - t0)
                    builds[b].append(best_build)
        best = {r: math.inf for r in rows}
        ops = {r: calls[r]() for r in rows}
        for _ in range(a.repeat):
            for r in rows:
                t0 = time.perf_counter_ns()
                calls[r]()
                best[r] = min(best[r], time.perf_counter_ns() - t0)
        for r in rows:
            times[r].append(best[r])
            work[r].append(max(ops[r], 1))
    base_t, base_w = times[rows[0]], work[rows[0]]
    print(f"{a.dataset}: {len(items)} queries, diagonal {diagonal}, best of {a.repeat}, % of {rows[0]}\n")
    print("| row | wall time % | ops + guide % | us per query |")
    print("|---|---|---|---|")
    for r in rows:
        tr = geomean([x / b for x, b in zip(times[r], base_t)]) * 100
        wr = geomean([x / b for x, b in zip(work[r], base_w)]) * 100
        print(f"| {r} | {tr:.1f} | {wr:.1f} | {sum(times[r]) / len(times[r]) / 1000:.1f} |")
    if a.build:
        report_builds(rows, times, builds, a.per_map)
    return 0


def report_builds(rows: List[str], times: Dict[str, List[float]], builds: Dict[int, List[float]], per_map: int):
    """Per corridor row: the mean map build (us), all work in time (the mean
    query time plus the build shared by ``per_map`` queries, % of the first
    row's mean), and the payback in queries per map against each baseline
    row (never: the row is no faster per query)."""
    mean = {r: sum(times[r]) / len(times[r]) for r in rows}
    bases = [r for r in rows if r in ("astar", "S:astar") or r.startswith(("wastar:", "S:wastar:"))]
    print(
        f"\n| row | build us (mean per map) | all work % of {rows[0]}, {per_map} per map | payback vs "
        + ", ".join(bases)
        + " |"
    )
    print("|---|---|---|---|")
    for r in rows:
        if r not in mean or ("/" not in r):
            continue
        build = sum(builds[corridor_parts(r.split(">")[0].split("~")[0])[2]]) / max(
            len(builds[corridor_parts(r.split(">")[0].split("~")[0])[2]]), 1
        )
        all_work = 100.0 * (mean[r] + build / per_map) / mean[rows[0]]
        pay = []
        for b in bases:
            saved = mean[b] - mean[r]
            pay.append(f"{build / saved:.1f}" if saved > 0 else "never")
        print(f"| {r} | {build / 1000:.1f} | {all_work:.1f} | {' / '.join(pay)} |")


if __name__ == "__main__":
    sys.exit(main())
