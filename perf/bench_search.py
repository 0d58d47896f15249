"""Search speed: our A* against pyastar2d and tcod.path.AStar on the same grids.

The target: at least 2x as fast as pyastar2d at equal path cost, and the
library's default call faster than both peers on every map kind
(docs/benchmarks.md). For every size, map kind (seeded random obstacles, a
seeded maze, seeded rooms joined by doors, an open map) and move model, each
solver plans corner to corner:

  4-connected, unit cost   ours diagonal="never", heuristic="manhattan"
                           vs pyastar2d.astar_path(weights, allow_diagonal=False)
  8-connected, diagonal    ours diagonal="always", heuristic="octile"
  cost sqrt(2)             vs tcod.path.AStar(cost, diagonal=sqrt(2))

Ours runs in three rows: mode="reference" and mode="fast" with the model's
heuristic, and the "default call" `mmp_astar.search(occ, s, g, diagonal=...)`
as a user writes it (no mode, no heuristic: the library's defaults).

tcod's old A* lets a diagonal step pass any corner (even between two blocked
cells: its cost callback only looks at the destination cell), which is our
"always" policy; `probe_tcod_corner_rule` checks this at start-up.

Every path is validated (legal steps, free cells, right end points) and its
cost recomputed in double precision; the costs must agree to 1e-6 relative
before any time is reported. Times are medians of N interleaved rounds in
this process (each round times the peer, then each of our modes):
"call" is a repeated call on the bool array (its search pools come from the
pool cache, as for any user calling again on a map of the same shape),
"cold call" one with the cache emptied first (fresh pools, as for a first
call), "Grid call" a repeated call on a Grid built once outside the timing,
as the peers' own input arrays are;
after all timing, peak memory is measured in a fresh child process per (configuration, solver)
from the rise of VmHWM over VmRSS in /proc/self/status, after resetting the
high-water mark (write "5" to /proc/self/clear_refs) once the map is loaded,
so it counts what the call allocates and touches, C++ heaps included
(tracemalloc would not see them).

    .venv/bin/python perf/bench_search.py            # 512^2 ... 4096^2, all kinds
    .venv/bin/python perf/bench_search.py --quick    # 256^2, a few seconds
    .venv/bin/python perf/bench_search.py --sizes 512 2048 --kinds rooms open --repeats 3
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from typing import Optional

import numpy as np

import mmp_astar

SQRT2 = math.sqrt(2.0)
REL_TOL = 1e-6

# Our option sets: reference mode (docs/design.md section 5: f ties to
# smaller x then smaller y, stale pops counted) and the classical A* tie rule
# (deeper node first on f ties, stale pops skipped), which both peers
# approximate (their heaps break ties arbitrarily).
MODES = [
    ("reference", {"mode": "reference"}),
    ("deep ties", {"prefer_larger_g": True, "skip_stale": True}),
]

# The rows of ours in this script: the explicit modes, each with the move
# model's own heuristic, then the call as a user writes it: only the move rule
# given to match the peer, mode and heuristic left to the library's defaults
# (SearchOptions: mode "fast", heuristic "auto", which fast mode resolves to the
# move rule's own: manhattan 4-connected, octile 8-connected). (name, options, whether
# the model's heuristic is passed.)
DEFAULT_CALL = "default call"
OUR_ROWS = [
    ("reference", {"mode": "reference"}, True),
    ("fast", {"mode": "fast"}, True),
    (DEFAULT_CALL, {}, False),
]

# (name, ours diagonal, ours heuristic, peer)
MODELS = [
    ("4-conn", "never", "manhattan", "pyastar2d"),
    ("8-conn", "always", "octile", "tcod"),
]


# --------------------------------------------------------------------------- maps


def random_map(n: int, density: float, seed: int) -> tuple[np.ndarray, int]:
    """Seeded random obstacles; 3x3 corner blocks cleared; the corners joined
    4-connectedly (so under both move models). Tries seed, seed+1, ... and
    returns the seed that worked."""
    from scipy import ndimage

    for s in range(seed, seed + 100):
        occ = np.random.default_rng(s).random((n, n)) < density
        occ[:3, :3] = False
        occ[-3:, -3:] = False
        labels, _ = ndimage.label(~occ)  # default structure: 4-connected
        if labels[0, 0] == labels[-1, -1]:
            return occ, s
    raise RuntimeError(f"no connected random map found for n={n}, density={density}")


def maze_map(n: int, seed: int) -> np.ndarray:
    """Seeded perfect maze: maze cells on even (x, y), walls between them, the
    passages a random spanning tree (minimum spanning tree of random edge
    weights, i.e. Kruskal's maze). (0, 0) is a maze cell; (n-1, n-1) is joined
    to the nearest one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import minimum_spanning_tree

    m = n // 2  # maze cells per side, at 0, 2, ..., 2m-2
    rng = np.random.default_rng(seed)
    ids = np.arange(m * m).reshape(m, m)
    u = np.concatenate([ids[:, :-1].ravel(), ids[:-1, :].ravel()])
    v = np.concatenate([ids[:, 1:].ravel(), ids[1:, :].ravel()])
    w = rng.random(u.size) + 1.0  # strictly positive: zero would mean "no edge"
    tree = minimum_spanning_tree(coo_matrix((w, (u, v)), shape=(m * m, m * m)).tocsr()).tocoo()
    occ = np.ones((n, n), dtype=bool)
    occ[0 : 2 * m : 2, 0 : 2 * m : 2] = False
    ry, rx = np.divmod(tree.row, m)
    cy, cx = np.divmod(tree.col, m)
    occ[ry + cy, rx + cx] = False  # the wall cell between two joined maze cells
    last = 2 * m - 2
    occ[last:, last:] = True
    occ[last, last:] = False  # (last, last) -> (n-1, last) -> (n-1, n-1)
    occ[last:, n - 1] = False
    return occ


KINDS = ("random", "maze", "rooms", "open")


def build_maps(sizes: list[int], kinds, density: float, seed: int, workdir: str) -> list[dict]:
    """Per size, the maps of ``kinds``: random (seeded obstacles), maze
    (perfect maze), rooms (bench_movingai.rooms_map: rooms of 15 cells joined
    by doors, a spanning tree of doors plus extra ones), open (no obstacle)."""
    from bench_movingai import rooms_map  # imports this module: here, not at the top

    maps = []
    for n in sizes:
        for kind in kinds:
            if kind == "random":
                occ, used = random_map(n, density, seed)
                maps.append({"n": n, "kind": f"random {density:.0%}", "seed": used, "occ": occ})
            elif kind == "maze":
                maps.append({"n": n, "kind": "maze", "seed": seed, "occ": maze_map(n, seed)})
            elif kind == "rooms":
                maps.append({"n": n, "kind": "rooms", "seed": seed, "occ": rooms_map(n, seed)})
            else:
                maps.append({"n": n, "kind": "open", "seed": None, "occ": np.zeros((n, n), dtype=bool)})
    for m in maps:
        m["file"] = os.path.join(workdir, f"{m['kind'].split()[0]}_{m['n']}.npy")
        np.save(m["file"], m["occ"])
    return maps


# --------------------------------------------------------------------------- solvers
# Each returns (path as an (k, 2) int array of (x, y), start to goal; our
# SearchResult or None). Peer inputs (their own array types) are prepared
# once, outside the timed call; ours takes the bool array and converts it
# inside the call, or (the "Grid call" column) a Grid prepared once.


def prepare(solver: str, occ: np.ndarray):
    if solver == "pyastar2d":
        weights = np.ones(occ.shape, dtype=np.float32)
        weights[occ] = np.inf
        return weights
    if solver == "tcod":
        return (~occ).astype(np.int8)  # cost 0 = blocked, 1 = free; indexed [y, x]
    return occ


def run_solver(solver: str, data, start, goal, diagonal: str, heuristic: str, options=None):
    if solver == "ours":
        # heuristic None: not passed (the library's default).
        keywords = dict(options or {}, diagonal=diagonal)
        if heuristic is not None:
            keywords["heuristic"] = heuristic
        r = mmp_astar.search(data, start, goal, **keywords)
        return np.asarray(r.path, dtype=np.int64).reshape(-1, 2), r
    if solver == "pyastar2d":
        import pyastar2d

        p = pyastar2d.astar_path(data, (start[1], start[0]), (goal[1], goal[0]), allow_diagonal=False)
        return (np.empty((0, 2), np.int64) if p is None else p[:, ::-1].astype(np.int64)), None
    if solver == "tcod":
        import tcod.path

        # tcod reads the array as [i, j] and takes/returns points as (i, j),
        # here (y, x); its path leaves out the start.
        steps = tcod.path.AStar(data, diagonal=SQRT2).get_path(start[1], start[0], goal[1], goal[0])
        if not steps:
            return np.empty((0, 2), np.int64), None
        p = np.asarray([(start[1], start[0])] + steps, dtype=np.int64)
        return p[:, ::-1], None
    raise ValueError(solver)


def path_cost(path: np.ndarray, occ: np.ndarray, start, goal, diagonal_ok: bool) -> float:
    """Cost of a path in double precision, after checking it is a legal path."""
    if len(path) == 0:
        return math.inf
    if tuple(path[0]) != tuple(start) or tuple(path[-1]) != tuple(goal):
        raise AssertionError("path does not join start and goal")
    if occ[path[:, 1], path[:, 0]].any():
        raise AssertionError("path enters a blocked cell")
    d = np.abs(np.diff(path, axis=0))
    if (d.max(axis=1) != 1).any():
        raise AssertionError("path has a step that is not to a neighbour")
    diag = int((d.sum(axis=1) == 2).sum())
    if diag and not diagonal_ok:
        raise AssertionError("4-connected path has a diagonal step")
    return (len(d) - diag) + diag * SQRT2


def probe_tcod_corner_rule() -> str:
    """Which of our diagonal policies tcod.path.AStar follows around corners."""
    import tcod.path

    def diagonal_taken(blocked):
        cost = np.ones((3, 3), np.int8)
        for x, y in blocked:
            cost[y, x] = 0
        return tcod.path.AStar(cost, diagonal=SQRT2).get_path(0, 0, 1, 1) == [(1, 1)]

    if diagonal_taken([(1, 0), (0, 1)]):
        return "always"
    if diagonal_taken([(1, 0)]):
        return "no-corner-cut (both sides blocked stops it)"
    return "no-corner-cut"


# --------------------------------------------------------------------------- memory


def read_status() -> dict:
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmHWM", "VmRSS"):
                out[key] = int(value.split()[0]) * 1024
    return out


def child_memory(solver: str, file: str, diagonal: str, heuristic: str, options: str) -> None:
    """Runs in a fresh process: peak resident bytes one call adds."""
    occ = np.load(file)
    n = occ.shape[0]
    start, goal = (0, 0), (n - 1, n - 1)
    if solver == "pyastar2d":
        import pyastar2d  # noqa: F401
    elif solver == "tcod":
        import tcod.path  # noqa: F401
    before = read_status()["VmRSS"]
    with open("/proc/self/clear_refs", "w") as f:  # reset VmHWM to the current RSS
        f.write("5")
    data = prepare(solver, occ)  # the peer's own input array is part of its cost
    path, _ = run_solver(
        solver, data, start, goal, diagonal, None if heuristic == "-" else heuristic, json.loads(options)
    )
    peak = read_status()["VmHWM"]
    print(json.dumps({"peak_bytes": peak - before, "path_len": int(len(path))}))


def measure_memory(solver: str, file: str, diagonal: str, heuristic: Optional[str], options=None) -> float:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, __file__, "--child", solver, file, diagonal, heuristic or "-", json.dumps(options or {})],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])["peak_bytes"]


# --------------------------------------------------------------------------- timing


def timed(fn):
    """(seconds, fn())"""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def bench_one(m: dict, model, repeats: int) -> list[dict]:
    name, diagonal, heuristic, peer = model
    occ, n = m["occ"], m["n"]
    start, goal = (0, 0), (n - 1, n - 1)
    diagonal_ok = diagonal != "never"
    ours = [(row, options, heuristic if given else None) for row, options, given in OUR_ROWS]

    # Correctness first: equal path costs, or no times.
    peer_data = prepare(peer, occ)
    peer_path, _ = run_solver(peer, peer_data, start, goal, diagonal, heuristic)
    c_peer = path_cost(peer_path, occ, start, goal, diagonal_ok)
    costs = {}
    for row, options, h in ours:
        ours_path, r = run_solver("ours", occ, start, goal, diagonal, h, options)
        c_ours = path_cost(ours_path, occ, start, goal, diagonal_ok)
        if not abs(c_ours - r.length) <= REL_TOL * c_ours:
            raise AssertionError(f"our reported length {r.length} != path cost {c_ours}")
        if not abs(c_ours - c_peer) <= REL_TOL * max(c_ours, c_peer):
            raise AssertionError(f"{m['kind']} {n} {name} {row}: path costs differ: ours {c_ours!r}, {peer} {c_peer!r}")
        costs[row] = c_ours

    # Interleaved rounds: each times the peer, the grid conversion, and per
    # row one repeated call (pools from the cache) and one cold call (cache
    # emptied first), so a drift in this machine's speed hits every column
    # alike. Medians over the rounds.
    def empty_pool_cache():
        mmp_astar.set_pool_cache_limit(mmp_astar.set_pool_cache_limit(0))

    def call(data, options, h):
        return run_solver("ours", data, start, goal, diagonal, h, options)

    grid = mmp_astar.Grid(occ)  # our own input type, prepared once like the peers' inputs
    t_peer, t_grid = [], []
    t_ours, t_prepared, t_cold, t_core = ({row: [] for row, _, _ in ours} for _ in range(4))
    last = {}
    for _ in range(repeats):
        t_peer.append(timed(lambda: run_solver(peer, peer_data, start, goal, diagonal, heuristic))[0])
        t_grid.append(timed(lambda: mmp_astar.Grid(occ))[0])
        for row, options, h in ours:
            t, (_, last[row]) = timed(lambda: call(occ, options, h))
            t_ours[row].append(t)
            t_core[row].append(last[row].wall_time_s)
            t_prepared[row].append(timed(lambda: call(grid, options, h))[0])
            empty_pool_cache()
            t_cold[row].append(timed(lambda: call(occ, options, h))[0])
    med = statistics.median
    rows = []
    for row, options, h in ours:
        r = last[row]
        rows.append(
            {
                "n": n,
                "map": m["kind"],
                "model": name,
                "mode": row,
                "peer": peer,
                "diagonal": diagonal,
                "heuristic": h,
                "heuristic_used": r.heuristic,  # the one searched with ("auto" resolved)
                "cost": costs[row],
                "cost_peer": c_peer,
                "t_ours": med(t_ours[row]),
                "t_cold": med(t_cold[row]),
                "t_core": med(t_core[row]),
                "t_prepared": med(t_prepared[row]),
                "t_grid": med(t_grid),
                "t_peer": med(t_peer),
                "expansions": r.expansions,
                "operations": r.operations,
                "peak_open": r.peak_open,
                "file": m["file"],
                "options": options,
            }
        )
    return rows


def add_memory(rows: list[dict]) -> None:
    """Peak memory per row, in child processes, after every timing: timings
    taken between these children ran up to 1.4x slower on the 2-core machine
    (docs/benchmarks.md), so no timed call runs after one."""
    peer_cache = {}
    for w in rows:
        cells = w["n"] * w["n"]
        key = (w["file"], w["peer"], w["diagonal"])  # the peer has no heuristic option
        if key not in peer_cache:
            peer_cache[key] = measure_memory(w["peer"], w["file"], w["diagonal"], w["heuristic"]) / cells
        w["mem_peer"] = peer_cache[key]
        w["mem_ours"] = measure_memory("ours", w["file"], w["diagonal"], w["heuristic"], w["options"]) / cells


def fmt_table(rows: list[dict]) -> str:
    head = (
        "| size | map | model (ours vs peer) | ours mode | path cost | ours call ms | ours cold call ms "
        "| ours Grid call ms | ours core ms | grid conv ms | peer ms | peer/ours (call) "
        "| peer/ours (cold call) | peer/ours (Grid call) | peer/ours (core) | expansions "
        "| M exp/s core | M exp/s call | peak B/cell ours | peak B/cell peer |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for w in rows:
        mem_o = f"{w['mem_ours']:.1f}" if "mem_ours" in w else "-"
        mem_p = f"{w['mem_peer']:.1f}" if "mem_peer" in w else "-"
        lines.append(
            f"| {w['n']}^2 | {w['map']} | {w['model']} {w['diagonal']}/{w['heuristic_used']} vs {w['peer']} "
            f"| {w['mode']} "
            f"| {w['cost']:.4f} | {w['t_ours'] * 1e3:.1f} | {w['t_cold'] * 1e3:.1f} | {w['t_prepared'] * 1e3:.1f} "
            f"| {w['t_core'] * 1e3:.1f} | {w['t_grid'] * 1e3:.1f} | {w['t_peer'] * 1e3:.1f} "
            f"| {w['t_peer'] / w['t_ours']:.2f} | {w['t_peer'] / w['t_cold']:.2f} "
            f"| {w['t_peer'] / w['t_prepared']:.2f} | {w['t_peer'] / w['t_core']:.2f} | {w['expansions']:,} "
            f"| {w['expansions'] / w['t_core'] / 1e6:.2f} | {w['expansions'] / w['t_ours'] / 1e6:.2f} "
            f"| {mem_o} | {mem_p} |"
        )
    return "\n".join(lines)


def fmt_default(rows: list[dict]) -> str:
    """The default call beside the peer and our explicit fast mode: a ratio
    peer/ours above 1 means ours is faster."""
    head = (
        "| size | map | model vs peer | peer ms | default call ms | peer/ours (call) | peer/ours (cold call) "
        "| peer/ours (Grid call) | fast ms | peer/ours (fast) | expansions default / fast |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    by_key = {(w["n"], w["map"], w["model"], w["mode"]): w for w in rows}
    wins = total = 0
    for w in rows:
        if w["mode"] != DEFAULT_CALL:
            continue
        f = by_key.get((w["n"], w["map"], w["model"], "fast"))
        ratio = w["t_peer"] / w["t_ours"]
        wins, total = wins + (ratio > 1), total + 1
        lines.append(
            f"| {w['n']}^2 | {w['map']} | {w['model']} {w['diagonal']} vs {w['peer']} | {w['t_peer'] * 1e3:.1f} "
            f"| {w['t_ours'] * 1e3:.1f} | **{ratio:.2f}** | {w['t_peer'] / w['t_cold']:.2f} "
            f"| {w['t_peer'] / w['t_prepared']:.2f} | {f['t_ours'] * 1e3:.1f} | {w['t_peer'] / f['t_ours']:.2f} "
            f"| {w['expansions']:,} / {f['expansions']:,} |"
        )
    lines.append("")
    lines.append(f"# default call faster than the peer (call, from a bool array) on {wins} of {total} configurations")
    return "\n".join(lines)


def machine() -> str:
    cpu = "?"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    with open("/proc/meminfo") as f:
        mem_kb = int(f.readline().split()[1])
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"nproc {os.cpu_count()}, {cpu}, {mem_kb / 2**20:.1f} GiB RAM, {platform.platform()}, "
        f"load average at start {load}"
    )


def versions() -> str:
    parts = [f"Python {platform.python_version()}", f"numpy {np.__version__}"]
    for pkg in ("mmp-astar", "pyastar2d", "tcod"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} (not installed)")
    return ", ".join(parts)


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "--child":
        child_memory(*argv[1:6])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sizes", type=int, nargs="+", default=[512, 1024, 2048, 4096], help="map sides (default 512 ... 4096)"
    )
    ap.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS), help="map kinds (default all)")
    ap.add_argument("--quick", action="store_true", help="one small size (256^2)")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved timing rounds (default 5)")
    ap.add_argument("--density", type=float, default=0.25, help="random obstacle density (default 0.25)")
    ap.add_argument("--seed", type=int, default=2, help="map seed (default 2)")
    ap.add_argument("--no-memory", action="store_true", help="skip the per-configuration memory children")
    args = ap.parse_args(argv)
    sizes = [256] if args.quick else args.sizes
    if any(s < 8 for s in sizes):
        ap.error("sizes must be at least 8")

    corner = probe_tcod_corner_rule()
    print(f"# {datetime.date.today().isoformat()}  {machine()}")
    print(f"# {versions()}")
    print(f"# tcod.path.AStar corner rule: {corner}; ours run with diagonal='always' against it")
    print(f"# command: {' '.join([os.path.relpath(sys.executable), 'perf/bench_search.py'] + argv)}")
    t_start = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="mmp_bench_") as workdir:
        maps = build_maps(sizes, args.kinds, args.density, args.seed, workdir)
        for m in maps:
            print(f"# map {m['kind']} {m['n']}^2 seed {m['seed']}, {m['occ'].mean():.1%} blocked", flush=True)
        for m in maps:
            for model in MODELS:
                if model[3] == "tcod" and corner != "always":
                    raise SystemExit(f"tcod corner rule is {corner!r}; the benchmark assumes 'always'")
                repeats = args.repeats
                for w in bench_one(m, model, repeats):
                    rows.append(w)
                    print(
                        f"# done {w['n']}^2 {w['map']} {w['model']} {w['mode']}: ours {w['t_ours'] * 1e3:.1f} ms, "
                        f"{w['peer']} {w['t_peer'] * 1e3:.1f} ms",
                        flush=True,
                    )
        if not args.no_memory:
            print("# timing done; peak memory in fresh child processes", flush=True)
            add_memory(rows)
    print()
    print(fmt_table(rows))
    print()
    print(fmt_default(rows))
    print()
    print(
        f"# medians of {args.repeats} interleaved rounds; path costs agree to "
        f"{REL_TOL:g} relative in every row; total {time.perf_counter() - t_start:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
