"""Search speed on costed maps: our A* against pyastar2d and tcod.path.AStar.

The cost convention of all three: a move costs its step length (1, or
sqrt 2 diagonally) times the cost of the cell it enters; a blocked cell is
``inf`` (pyastar2d, ours) or 0 (tcod). Two map kinds per size, both with a
least cost of 1 (so every solver's heuristic is admissible as it stands):

  random costs    random obstacles (``--density``), every free cell a cost
                  drawn uniformly from the whole numbers 1 .. ``--max-cost``
                  (whole numbers: float32 sums of them are exact, so the
                  three solvers' optimal costs can be compared to 1e-6)
  inflated rooms  a rooms map (rooms of 64 cells, doors 1-16 cells,
                  bench_movingai.rooms_map) read as a ROS map at 5 cm a
                  cell and inflated as Nav2 does (``mmp_astar.inflate``):
                  robot radius 0.1 m, inflation radius 0.55 m, cost scaling
                  factor 10, travel multiplier 2 (Nav2's defaults but the
                  radius); narrow doors close

  4-connected   ours diagonal="never"  vs pyastar2d.astar_path(weights=costs)
  8-connected   ours diagonal="always" vs tcod.path.AStar(costs, diagonal=sqrt 2)

(tcod's old A* lets a diagonal pass any corner: our "always";
bench_search.probe_tcod_corner_rule checks it.) Start and goal are the free
cells nearest two opposite corners. Ours runs as the README's call writes it:
``mmp_astar.search(occ, start, goal, costs=costs, diagonal=...)``, the
library's defaults (fast mode, heuristic "auto"), and in reference mode;
"Grid call" is a call on a ``Grid(occ, costs=costs)`` built once, as the
peers' own input arrays are built once outside the timing. Every path is
checked (legal steps, no blocked cell, the right ends) and its cost
recomputed in double precision; our rows must agree to 1e-6 relative, and
a time ratio is reported only where the peer's cost agrees too (a peer
whose path costs more is shown with its cost, not compared in time).
Times are medians of N interleaved rounds in this one process; peak memory
per cell comes after all timing, from fresh child processes
(bench_search.measure_memory's method: VmHWM over VmRSS).

    .venv/bin/python perf/bench_costs_peers.py                 # 1024^2 and 4096^2
    .venv/bin/python perf/bench_costs_peers.py --sizes 256 --repeats 3 --no-memory
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import mmp_astar
from bench_search import machine, probe_tcod_corner_rule, random_map, read_status, timed, versions
from bench_search import run_solver as peer_path

SQRT2 = math.sqrt(2.0)
REL_TOL = 1e-6
RESOLUTION = 0.05  # metres a cell, the inflated rooms maps
NAV2 = {"robot_radius": 0.1, "inflation_radius": 0.55, "cost_scaling_factor": 10.0, "cost_travel_multiplier": 2.0}

# (name, ours diagonal, peer)
MODELS = [("4-conn", "never", "pyastar2d"), ("8-conn", "always", "tcod")]
# (row, our options): the library's defaults, then reference mode.
OUR_ROWS = [("default call", {}), ("reference", {"mode": "reference"})]


# --------------------------------------------------------------------------- maps


def random_costs(n: int, density: float, max_cost: int, seed: int) -> np.ndarray:
    occ, used = random_map(n, density, seed)
    costs = np.random.default_rng(used).integers(1, max_cost + 1, size=(n, n)).astype(np.float32)
    costs[occ] = np.inf
    return costs


def inflated_rooms(n: int, seed: int) -> np.ndarray:
    from bench_movingai import rooms_map

    occ = rooms_map(n, seed, room=64)
    return mmp_astar.inflate(occ, resolution=RESOLUTION, **NAV2)


def end_points(costs: np.ndarray):
    """The free cells nearest (0, 0) and (n-1, n-1), if one region holds both."""
    from scipy import ndimage

    free = np.isfinite(costs)
    labels, _ = ndimage.label(free)  # 4-connected: joined under both move models
    ys, xs = np.nonzero(free)
    n = costs.shape[0]
    s = int(np.argmin(xs + ys))
    g = int(np.argmin((n - 1 - xs) + (n - 1 - ys)))
    start, goal = (int(xs[s]), int(ys[s])), (int(xs[g]), int(ys[g]))
    return (start, goal) if labels[start[1], start[0]] == labels[goal[1], goal[0]] else None


def build_maps(sizes, density: float, max_cost: int, seed: int, workdir: str) -> list[dict]:
    maps = []
    for n in sizes:
        for kind, make in (
            (f"random {density:.0%}, costs 1-{max_cost}", lambda s: random_costs(n, density, max_cost, s)),
            ("inflated rooms", lambda s: inflated_rooms(n, s)),
        ):
            for s in range(seed, seed + 50):
                costs = make(s)
                ends = end_points(costs)
                if ends is not None:
                    break
            else:
                raise RuntimeError(f"no {kind} map of {n}^2 joins its corners")
            m = {"n": n, "kind": kind, "seed": s, "costs": costs, "start": ends[0], "goal": ends[1]}
            m["file"] = os.path.join(workdir, f"{len(maps)}.npy")
            np.save(m["file"], costs)
            maps.append(m)
    return maps


# --------------------------------------------------------------------------- solvers


def prepare(solver: str, costs: np.ndarray):
    """Each solver's own input, built once outside the timing."""
    if solver == "pyastar2d":
        return costs  # float32, inf = blocked: its weights as they are
    if solver == "tcod":
        return np.where(np.isfinite(costs), costs, 0).astype(np.float32)  # 0 = blocked
    if solver == "grid":
        return mmp_astar.Grid(~np.isfinite(costs), costs=costs)
    return ~np.isfinite(costs), costs


def run_solver(solver: str, data, start, goal, diagonal: str, options=None):
    """(path as (k, 2) (x, y) from start to goal, our result or None)."""
    if solver in ("ours", "grid"):
        if solver == "grid":
            r = mmp_astar.search(data, start, goal, diagonal=diagonal, **(options or {}))
        else:
            occ, costs = data
            r = mmp_astar.search(occ, start, goal, costs=costs, diagonal=diagonal, **(options or {}))
        return np.asarray(r.path, dtype=np.int64).reshape(-1, 2), r
    return peer_path(solver, data, start, goal, diagonal, None)  # the peers called as bench_search calls them


def path_cost(path: np.ndarray, costs: np.ndarray, start, goal, diagonal_ok: bool) -> float:
    """The path's cost in double precision, after checking it is a legal path."""
    if len(path) == 0:
        return math.inf
    if tuple(path[0]) != tuple(start) or tuple(path[-1]) != tuple(goal):
        raise AssertionError("path does not join start and goal")
    entered = costs[path[1:, 1], path[1:, 0]].astype(np.float64)
    if not np.isfinite(costs[path[:, 1], path[:, 0]]).all():
        raise AssertionError("path enters a blocked cell")
    d = np.abs(np.diff(path, axis=0))
    if (d.max(axis=1) != 1).any():
        raise AssertionError("path has a step that is not to a neighbour")
    diagonal = d.sum(axis=1) == 2
    if diagonal.any() and not diagonal_ok:
        raise AssertionError("4-connected path has a diagonal step")
    return float(np.sum(np.where(diagonal, SQRT2, 1.0) * entered))


# --------------------------------------------------------------------------- memory


def child_memory(solver: str, file: str, diagonal: str, options: str) -> None:
    """In a fresh process: the peak resident bytes one call adds, its input included."""
    costs = np.load(file)
    n = costs.shape[0]
    start, goal = json.loads(os.environ["MMP_BENCH_ENDS"])
    if solver == "pyastar2d":
        import pyastar2d  # noqa: F401
    elif solver == "tcod":
        import tcod.path  # noqa: F401
    before = read_status()["VmRSS"]
    with open("/proc/self/clear_refs", "w") as f:  # reset VmHWM to the current RSS
        f.write("5")
    data = prepare(solver, costs)
    path, _ = run_solver(solver, data, tuple(start), tuple(goal), diagonal, json.loads(options))
    peak = read_status()["VmHWM"]
    print(json.dumps({"peak_bytes": peak - before, "path_len": int(len(path)), "cells": n * n}))


def measure_memory(solver: str, m: dict, diagonal: str, options=None) -> float:
    env = dict(os.environ, OMP_NUM_THREADS="1", MMP_BENCH_ENDS=json.dumps([m["start"], m["goal"]]))
    out = subprocess.run(
        [sys.executable, __file__, "--child", solver, m["file"], diagonal, json.dumps(options or {})],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])["peak_bytes"] / (m["n"] * m["n"])


# --------------------------------------------------------------------------- timing


def bench_one(m: dict, model, repeats: int) -> list[dict]:
    name, diagonal, peer = model
    costs, start, goal = m["costs"], m["start"], m["goal"]
    diagonal_ok = diagonal != "never"
    peer_data, ours_data, grid = prepare(peer, costs), prepare("ours", costs), prepare("grid", costs)

    # Correctness first: our rows agree with each other and with the cost we
    # report; a peer whose path costs more is not optimal on this map, and its
    # row gives no time ratio (only equal costs are compared in time).
    c_peer = path_cost(run_solver(peer, peer_data, start, goal, diagonal)[0], costs, start, goal, diagonal_ok)
    result, ours_costs = {}, []
    for row, options in OUR_ROWS:
        for solver, data in (("ours", ours_data), ("grid", grid)):
            path, r = run_solver(solver, data, start, goal, diagonal, options)
            c = path_cost(path, costs, start, goal, diagonal_ok)
            if not abs(c - r.cost) <= REL_TOL * c:
                raise AssertionError(f"our reported cost {r.cost!r} != the path's cost {c!r}")
            ours_costs.append(c)
        result[row] = r
    if max(ours_costs) - min(ours_costs) > REL_TOL * max(ours_costs):
        raise AssertionError(f"{m['kind']} {m['n']} {name}: our rows' costs differ: {ours_costs}")
    peer_equal = abs(ours_costs[0] - c_peer) <= REL_TOL * max(ours_costs[0], c_peer)

    # Interleaved rounds, so a drift in the machine's speed hits every column alike.
    t_peer, t_ours, t_grid = [], {row: [] for row, _ in OUR_ROWS}, {row: [] for row, _ in OUR_ROWS}
    for _ in range(repeats):
        t_peer.append(timed(lambda: run_solver(peer, peer_data, start, goal, diagonal))[0])
        for row, options in OUR_ROWS:
            t_ours[row].append(timed(lambda: run_solver("ours", ours_data, start, goal, diagonal, options))[0])
            t_grid[row].append(timed(lambda: run_solver("grid", grid, start, goal, diagonal, options))[0])
    med = statistics.median
    return [
        {
            "n": m["n"],
            "map": m["kind"],
            "model": name,
            "diagonal": diagonal,
            "peer": peer,
            "mode": row,
            "options": options,
            "heuristic_used": result[row].heuristic,
            "cost": result[row].cost,
            "cost_peer": c_peer,
            "peer_equal": peer_equal,
            "expansions": result[row].expansions,
            "t_peer": med(t_peer),
            "t_ours": med(t_ours[row]),
            "t_grid": med(t_grid[row]),
            "m": m,
        }
        for row, options in OUR_ROWS
    ]


def fmt_table(rows: list[dict]) -> str:
    head = (
        "| size | map | model vs peer | ours | path cost | peer ms | ours call ms | peer/ours (call) "
        "| ours Grid call ms | peer/ours (Grid call) | expansions | peak B/cell ours | peak B/cell peer |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for w in rows:
        mem_o = f"{w['mem_ours']:.1f}" if "mem_ours" in w else "-"
        mem_p = f"{w['mem_peer']:.1f}" if "mem_peer" in w else "-"
        if w["peer_equal"]:
            cost = f"{w['cost']:.3f}"
            call, grid = f"**{w['t_peer'] / w['t_ours']:.2f}**", f"{w['t_peer'] / w['t_grid']:.2f}"
        else:  # no time ratio against a path of another cost
            cost = f"{w['cost']:.3f} (peer {w['cost_peer']:.3f}, +{w['cost_peer'] / w['cost'] - 1:.3%})"
            call = grid = "- (peer not optimal)"
        lines.append(
            f"| {w['n']}^2 | {w['map']} | {w['model']} vs {w['peer']} | {w['mode']} ({w['heuristic_used']}) "
            f"| {cost} | {w['t_peer'] * 1e3:.1f} | {w['t_ours'] * 1e3:.1f} | {call} | {w['t_grid'] * 1e3:.1f} "
            f"| {grid} | {w['expansions']:,} | {mem_o} | {mem_p} |"
        )
    default = [w for w in rows if w["mode"] == "default call" and w["peer_equal"]]
    ratios = [w["t_peer"] / w["t_ours"] for w in default]
    unequal = sum(not w["peer_equal"] for w in rows if w["mode"] == "default call")
    lines.append("")
    if ratios:
        lines.append(
            f"# default call (from arrays) against the peer at equal cost: {min(ratios):.2f}-{max(ratios):.2f}x, "
            f"at least 2x on {sum(r >= 2 for r in ratios)} of {len(ratios)} configurations"
        )
    lines.append(f"# configurations where the peer's path costs more than the optimum: {unequal}")
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        child_memory(*argv[1:5])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096], help="map sides (default 1024 4096)")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved timing rounds (default 5)")
    ap.add_argument("--density", type=float, default=0.2, help="random obstacle density (default 0.2)")
    ap.add_argument("--max-cost", type=int, default=8, help="largest random cell cost (default 8)")
    ap.add_argument("--seed", type=int, default=2, help="map seed (default 2)")
    ap.add_argument("--no-memory", action="store_true", help="skip the per-configuration memory children")
    args = ap.parse_args(argv)
    if any(s < 64 for s in args.sizes):
        ap.error("sizes must be at least 64 (the rooms are 64 cells)")
    if not 1 <= args.max_cost <= 1000:
        ap.error("--max-cost must be 1 .. 1000")
    corner = probe_tcod_corner_rule()
    if corner != "always":
        raise SystemExit(f"tcod's corner rule is {corner!r}; this benchmark assumes 'always'")
    print(f"# {datetime.date.today().isoformat()}  {machine()}")
    print(f"# {versions()}")
    print(f"# command: {' '.join([os.path.relpath(sys.executable), 'perf/bench_costs_peers.py'] + argv)}")
    t_start = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="mmp_bench_costs_") as workdir:
        for m in build_maps(args.sizes, args.density, args.max_cost, args.seed, workdir):
            blocked = 1 - np.isfinite(m["costs"]).mean()
            print(
                f"# map {m['kind']} {m['n']}^2 seed {m['seed']}, {blocked:.1%} blocked, {m['start']} -> {m['goal']}",
                flush=True,
            )
            for model in MODELS:
                for w in bench_one(m, model, args.repeats):
                    rows.append(w)
                    print(
                        f"# done {w['n']}^2 {w['map']} {w['model']} {w['mode']}: ours {w['t_ours'] * 1e3:.1f} ms, "
                        f"{w['peer']} {w['t_peer'] * 1e3:.1f} ms",
                        flush=True,
                    )
        if not args.no_memory:
            print("# timing done; peak memory in fresh child processes", flush=True)
            for w in rows:
                w["mem_peer"] = measure_memory(w["peer"], w["m"], w["diagonal"])
                w["mem_ours"] = measure_memory("ours", w["m"], w["diagonal"], w["options"])
    print()
    print(fmt_table(rows))
    print(
        f"# medians of {args.repeats} interleaved rounds; costs compared to {REL_TOL:g} relative; "
        f"total {time.perf_counter() - t_start:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
