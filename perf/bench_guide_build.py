"""The coarse guide's map abstraction: build time of the numpy oracle
(tests/support/reference_coarse.py, the build the product used before) against the
core's (``_core.BlockAbstraction``, cpp/src/block_abstraction.cpp), side by
side, with one A* on the same map for scale (design.md section 8.5).

Maps: seeded random occupancy (``--density`` of the cells blocked), corners
(0, 0) and (side-1, side-1) freed for the A*. Each timing is the best of
``--repeat`` runs; the core builds outside the Grid's cache (a fresh
``BlockAbstraction`` each run), and both builds are checked equal first.

    PYTHONPATH=python .venv/bin/python perf/bench_guide_build.py
    PYTHONPATH=python .venv/bin/python perf/bench_guide_build.py --sides 1024 --block 6 --repeat 5
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import mmp_astar
from mmp_astar import _core

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "support"))
from reference_coarse import build as oracle_build  # noqa: E402


def best_of(repeat: int, fn) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sides", default="256,1024,2048", help="map sides, comma list")
    ap.add_argument("--density", type=float, default=0.2)
    ap.add_argument("--block", type=int, default=16)
    ap.add_argument("--diagonal", default="always")
    ap.add_argument("--rep-clearance", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print(
        f"block {args.block}, {args.diagonal}, rep_clearance {args.rep_clearance}, density {args.density:g}, "
        f"best of {args.repeat}"
    )
    print(
        f"{'side':>6} {'nodes':>8} {'edges':>8} {'oracle s':>9} {'core s':>8} {'ratio':>7} {'A* s':>7} "
        f"{'oracle/A*':>9} {'core/A*':>8}"
    )
    for side in (int(s) for s in args.sides.split(",")):
        rng = np.random.default_rng(args.seed)
        occ = rng.random((side, side)) < args.density
        occ[0, 0] = occ[-1, -1] = False
        grid = _core.Grid(occ)

        def core():
            return _core.BlockAbstraction(grid, args.block, diagonal=args.diagonal, rep_clearance=args.rep_clearance)

        def oracle():
            return oracle_build(occ, args.block, args.diagonal, args.rep_clearance)

        a, ref = core(), oracle()
        same = (
            a.node_count == ref["n"]
            and np.array_equal(a.labels, ref["label"])
            and np.array_equal(a.portals, ref["portal"])
            and np.array_equal(a.reps, ref["rep"])
        )
        if not same:
            print(f"side {side}: the core's build differs from the oracle's", file=sys.stderr)
            return 1
        t_oracle = best_of(args.repeat, oracle)
        t_core = best_of(args.repeat, core)
        t_astar = best_of(
            args.repeat,
            lambda: mmp_astar.search(grid, (0, 0), (side - 1, side - 1), diagonal=args.diagonal, mode="reference"),
        )
        print(
            f"{side:>6} {a.node_count:>8} {a.edge_count:>8} {t_oracle:>9.3f} {t_core:>8.4f} "
            f"{t_oracle / t_core:>6.1f}x {t_astar:>7.4f} {t_oracle / t_astar:>9.1f} {t_core / t_astar:>8.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
