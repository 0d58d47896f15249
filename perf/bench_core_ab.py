"""Search time of two builds of the core, side by side on the same maps.

For a change to the search (cpp/src/search.cpp, search_run.cpp): keep the
old extension, rebuild, and time both on bench_search.py's maps (corner to
corner, both move models, both tie modes; --kinds adds bench_search.py's
rooms and open maps, and --waypoints N gives every search N waypoints on
the diagonal, so the target switch and its re-keying are timed too). Each
build runs in its own child process (two builds of one pybind11 module
cannot share a process), alternating old/new `--rounds` times; a row
reports the fastest core time (`result.wall_time_s`) over all rounds, so
machine noise counts against neither; with --clock cpu, the fastest CPU
time of the searching thread (the Python call included), which waiting for
a core does not count, so a loaded machine disturbs it far less. By default
each search has a new Searcher, as `mmp_astar.search` does (with builds
that have the pool cache, its pools come from the previous Searcher); with
--cold the pool cache is emptied before each one (fresh pools: what a first
call pays); with --reuse one Searcher per configuration, whose pools a
first search has touched. A last row per random map times 3000 short
seeded queries (at most 15 cells apart) on one reused Searcher, wall time
(or CPU time) in Python, the case where clearing the pools between queries
would dominate. The same build run with --cold and with --reuse shows what
the first touch of fresh pools costs.

    cp .venv/lib/python3.11/site-packages/mmp_astar/_core*.so /tmp/old_core.so
    # ... change and rebuild (pip install --no-build-isolation -e .) ...
    .venv/bin/python perf/bench_core_ab.py --old /tmp/old_core.so            # new = installed
    .venv/bin/python perf/bench_core_ab.py --old /tmp/old_core.so --sizes 1024
    .venv/bin/python perf/bench_core_ab.py --old /tmp/old_core.so --sizes 1024 --kinds random maze rooms open
    .venv/bin/python perf/bench_core_ab.py --old /tmp/old_core.so --sizes 512 --clock cpu --waypoints 3

scripts/ab_search.py checks that the two builds give identical results.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIGS = [
    (diag, heur, deep) for diag, heur in (("never", "manhattan"), ("always", "octile")) for deep in (False, True)
]


def diagonal_waypoints(occ: np.ndarray, count: int) -> list:
    """count waypoints evenly spaced on the diagonal (0, 0) .. (n-1, n-1), each
    moved along it to the nearest free cell (a blocked one would be dropped)."""
    n = occ.shape[0]
    free = [i for i in range(n) if not occ[i, i]]
    out = []
    for k in range(1, count + 1):
        i = min(free, key=lambda j: abs(j - k * (n - 1) // (count + 1)))
        out.append((i, i))
    return out


def child(so_path: str, files: list[str], repeats: int, mode: str, waypoints: int = 0, clock: str = "wall") -> None:
    sys.path.insert(0, os.path.join(HERE, "..", "scripts"))
    from ab_search import load_core

    core = load_core(so_path)
    reuse = mode == "reuse"
    # cpu: the thread's CPU time (the Python call included), which waiting
    # for a core does not count: on a loaded machine it varies far less.
    now = time.thread_time if clock == "cpu" else time.perf_counter
    out = {}
    for f in files:
        occ = np.load(f)
        n = occ.shape[0]
        grid = core.Grid(occ)
        wps = diagonal_waypoints(occ, waypoints)
        for diag, heur, deep in CONFIGS:
            best, exp = float("inf"), 0
            kept = core.Searcher(grid)
            if reuse:  # first touch of its pools outside the timing
                kept.search(
                    (0, 0), (n - 1, n - 1), wps, diagonal=diag, heuristic=heur, prefer_larger_g=deep, skip_stale=deep
                )
            for _ in range(repeats):
                if mode == "cold" and hasattr(core, "set_pool_cache_limit"):
                    core.set_pool_cache_limit(core.set_pool_cache_limit(0))
                searcher = kept if reuse else core.Searcher(grid)
                t0 = now()
                r = searcher.search(
                    (0, 0), (n - 1, n - 1), wps, diagonal=diag, heuristic=heur, prefer_larger_g=deep, skip_stale=deep
                )
                t = now() - t0 if clock == "cpu" else r.wall_time_s
                best, exp = min(best, t), r.expansions
            out[f"{f}|{diag}|{heur}|{deep}"] = (best, exp)
        # Many short queries on one Searcher: what reusing its pools costs
        # (the status epochs wrap every 7 queries and clear what was marked).
        if "random" in os.path.basename(f):
            queries = short_queries(occ, 3000)
            searcher = core.Searcher(grid)
            best, exp = float("inf"), 0
            for _ in range(repeats):
                t0 = now()
                exp = sum(
                    searcher.search(s, g, [], diagonal="never", heuristic="manhattan").expansions for s, g in queries
                )
                best = min(best, now() - t0)
            out[f"{f}|short|3000 x 4-conn|reused"] = (best, exp)
    print(json.dumps(out))


def short_queries(occ: np.ndarray, count: int, seed: int = 0) -> list:
    """Seeded queries at most 15 cells apart on each axis, start and goal in
    the component of (0, 0) (a goal walled off would search the whole map)."""
    from scipy import ndimage

    labels, _ = ndimage.label(~occ)
    n_y, n_x = occ.shape
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        x, y = (int(v) for v in rng.integers(0, (n_x, n_y)))
        dx, dy = (int(v) for v in rng.integers(-15, 16, 2))
        gx, gy = min(max(x + dx, 0), n_x - 1), min(max(y + dy, 0), n_y - 1)
        if labels[y, x] == labels[gy, gx] == labels[0, 0]:
            out.append(((x, y), (gx, gy)))
    return out


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[7:], int(sys.argv[3]), sys.argv[4], int(sys.argv[5]), sys.argv[6])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="the old _core extension file")
    ap.add_argument("--new", default="", help='the new one (default "": the installed mmp_astar._core)')
    ap.add_argument("--sizes", type=int, nargs="+", default=[4096])
    ap.add_argument("--rounds", type=int, default=2, help="old/new alternations (default 2)")
    ap.add_argument("--repeats", type=int, default=3, help="searches per configuration per round")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument(
        "--kinds", nargs="+", default=["random", "maze"], choices=["random", "maze", "rooms", "open"], help="map kinds"
    )
    ap.add_argument("--waypoints", type=int, default=0, help="waypoints per search, on the diagonal (default 0)")
    ap.add_argument(
        "--clock",
        choices=["wall", "cpu"],
        default="wall",
        help="wall: the core's wall time (default); cpu: the search thread's CPU time, for a loaded machine",
    )
    how = ap.add_mutually_exclusive_group()
    how.add_argument(
        "--reuse",
        action="store_true",
        help="time a Searcher reused across queries (pools already touched), not a new one",
    )
    how.add_argument("--cold", action="store_true", help="empty the pool cache before each new Searcher (fresh pools)")
    a = ap.parse_args()
    sys.path.insert(0, HERE)
    from bench_search import build_maps, machine

    print(f"# {machine()}; clock {a.clock}, waypoints {a.waypoints}")
    with tempfile.TemporaryDirectory(prefix="mmp_ab_") as tmp:
        maps = build_maps(a.sizes, a.kinds, 0.25, a.seed, tmp)
        files = [m["file"] for m in maps]
        names = {m["file"]: f"{m['n']}^2 {m['kind']}" for m in maps}
        best = {"old": {}, "new": {}}
        for _ in range(a.rounds):
            for which, so in (("old", a.old), ("new", a.new)):
                res = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--child",
                        so,
                        str(a.repeats),
                        "reuse" if a.reuse else "cold" if a.cold else "new",
                        str(a.waypoints),
                        a.clock,
                    ]
                    + files,
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout
                for key, (t, exp) in json.loads(res.strip().splitlines()[-1]).items():
                    prev = best[which].get(key, (float("inf"), exp))
                    best[which][key] = (min(prev[0], t), exp)
        print("| map | model | mode | old ms | new ms | old/new | expansions | new M exp/s |")
        print("|---|---|---|---|---|---|---|---|")
        for key in best["old"]:
            f, diag, heur, deep = key.split("|")
            (to, eo), (tn, en) = best["old"][key], best["new"][key]
            same = "" if eo == en else f" (old {eo:,})"
            mode = {"True": "deep ties", "False": "reference"}.get(deep, deep)
            print(
                f"| {names[f]} | {diag}/{heur} | {mode} | "
                f"{to * 1e3:.1f} | {tn * 1e3:.1f} | {to / tn:.2f} | {en:,}{same} | {en / tn / 1e6:.2f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
