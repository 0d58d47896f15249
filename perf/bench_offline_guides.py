"""Measure the offline guides: MMP-A* with ``coarse`` + ``clearance`` against plain A*.

For every query: A* operations, the coarse guide's operations, the clearance
filter's selection, and MMP-A* operations with the kept waypoints (alpha 0.7
by default). Reports per map set and guide setting:
  share  = queries where MMP-A* uses fewer operations than A*,
  ratio  = median of MMP-A* ops / A* ops,
  ratio+ = median of (MMP-A* ops + guide ops) / A* ops (the guide's work counted),
plus the mean number of waypoints emitted and kept. Every path is checked
collision-free (each step one legal move between free cells).

    .venv/bin/python perf/bench_offline_guides.py                  # defaults only
    .venv/bin/python perf/bench_offline_guides.py --sweep          # the grid of settings
    .venv/bin/python perf/bench_offline_guides.py --sets dataset,100x60 --alpha 0.9

Generated maps (``barrier_maps``) are LLM-A*-style: a one-cell border and
random one-cell-thick horizontal and vertical barriers, seeded, so the
figures are reproducible.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import time

import mmp_astar
from mmp_astar.bench.query import path_valid
from mmp_astar.guidance.offline.clearance import ClearanceFilter
from mmp_astar.guidance.offline.coarse import CoarseGuide

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "support"))
from barrier_maps import random_barrier_maps as barrier_maps  # noqa: E402

DATASET = os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "datasets", "llm_astar", "environment_50_30.json"
)


def dataset_maps(path: str = DATASET):
    return [(sc.occupancy, [(q.start, q.goal) for q in sc.queries]) for sc in mmp_astar.load_maps(path)]


MAP_SETS = {
    "dataset": lambda: dataset_maps(),
    "100x60": lambda: barrier_maps(100, 60, 30, 16, 10, seed=1),
    "200x120": lambda: barrier_maps(200, 120, 6, 40, 10, seed=2),
}


def evaluate(maps, guide, filt, alpha: float, decay: str = "per-switch"):
    rows = []
    for occ, queries in maps:
        grid = mmp_astar.Grid(occ)
        base = mmp_astar.search_batch(grid, [(s, g, ()) for s, g in queries], mode="reference")
        props, kept = [], []
        for s, g in queries:
            pr = guide.propose(occ, s, g)
            sel = filt.select(occ, s, g, pr.waypoints) if filt is not None else None
            wps = pr.waypoints if sel is None else [pr.waypoints[i - 1] for i in sel.ids]
            props.append(pr)
            kept.append(wps)
        mm = mmp_astar.search_batch(
            grid, [(s, g, w) for (s, g), w in zip(queries, kept)], alpha=alpha, decay=decay, mode="reference"
        )
        for a, m, pr, w in zip(base, mm, props, kept):
            rows.append(
                dict(
                    astar=a.operations,
                    mmp=m.operations,
                    guide=pr.guide_operations,
                    emitted=len(pr.waypoints),
                    kept=len(w),
                    found=m.found == a.found,
                    ok=(not m.found) or path_valid(occ, m.path),
                    len_ratio=(m.length / a.length) if a.found and a.length > 0 else 1.0,
                )
            )
    return rows


def summarize(rows):
    n = len(rows)
    share = sum(r["mmp"] < r["astar"] for r in rows) / n
    ratio = statistics.median(r["mmp"] / r["astar"] for r in rows)
    ratio_g = statistics.median((r["mmp"] + r["guide"]) / r["astar"] for r in rows)
    return dict(
        n=n,
        share=share,
        ratio=ratio,
        ratio_g=ratio_g,
        emitted=statistics.mean(r["emitted"] for r in rows),
        kept=statistics.mean(r["kept"] for r in rows),
        len_ratio=statistics.median(r["len_ratio"] for r in rows),
        bad=sum(not (r["ok"] and r["found"]) for r in rows),
    )


def fmt(name, s):
    return (
        f"{name:<44} n={s['n']:4d}  fewer-ops share={s['share']:.3f}  "
        f"median ops ratio={s['ratio']:.3f}  with guide={s['ratio_g']:.3f}  "
        f"wp emitted={s['emitted']:.2f} kept={s['kept']:.2f}  len x{s['len_ratio']:.3f}"
        f"  bad={s['bad']}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sets", default="dataset,100x60,200x120")
    ap.add_argument("--alpha", type=float, default=0.7)
    ap.add_argument("--decay", default="per-switch", help="per-switch | normalised | progress")
    ap.add_argument("--sweep", action="store_true", help="sweep block x max_waypoints x min_clearance x min_separation")
    ap.add_argument("--blocks", default="3,4,6,8")
    ap.add_argument("--max-wp", default="1,2,3,5,99")
    ap.add_argument("--clearances", default="1,2")
    ap.add_argument("--seps", default="4")
    ap.add_argument("--turns", default="20")
    ap.add_argument(
        "--unfiltered", action="store_true", help="also run every turning point with no filter (the decay control)"
    )
    args = ap.parse_args(argv)
    sets = {k: MAP_SETS[k]() for k in args.sets.split(",")}
    if args.sweep:

        def ints(t):
            return [int(v) for v in t.split(",")]

        def floats(t):
            return [float(v) for v in t.split(",")]

        configs = []
        for block, m, r, sep, turn in itertools.product(
            ints(args.blocks), ints(args.max_wp), ints(args.clearances), floats(args.seps), floats(args.turns)
        ):
            configs.append(
                (
                    dict(block=block, max_waypoints=m, min_separation=sep, min_turn_deg=turn, rep_clearance=r),
                    dict(min_clearance=r),
                )
            )
    else:
        configs = [({}, {})]
    if args.unfiltered:
        configs.append((dict(max_waypoints=999, min_turn_deg=0, min_separation=0, rep_clearance=0), None))
    for gkw, fkw in configs:
        guide = CoarseGuide(**gkw)
        filt = None if fkw is None else ClearanceFilter(**fkw)
        label = f"{guide!r}"[12:-1].replace("min_", "").replace("waypoints", "wp")
        label = label.replace(", diagonal='always'", "") + (f" | {filt!r}" if filt else " | no filter")
        for name, maps in sets.items():
            t = time.perf_counter()
            s = summarize(evaluate(maps, guide, filt, args.alpha, args.decay))
            print(f"[{name:>7}] " + fmt("", s) + f"  ({time.perf_counter() - t:.1f}s)  {label}")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
