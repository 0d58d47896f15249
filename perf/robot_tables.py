"""docs/benchmarks.md's robot tables: the four offline sets (the LLM-A*
dataset; the complexity, scale and irregular sets of perf/paper_tables.sh,
20 queries per level, seed 0) benchmarked for a robot, each map inflated as
Nav2 does (docs/design.md section 14.4), with the offline providers.

    .venv/bin/python perf/robot_tables.py                 # both robots, runs/robot
    .venv/bin/python perf/robot_tables.py --out /tmp/r --robots 1:3

Each robot is RADIUS:BAND in cells (``--robot-radius RADIUS
--inflation-radius BAND``, ``--cost-scaling-factor 1``, Nav2's multiplier 2).
Every run is `mmp bench` itself (``bench.evaluate``, its reports in
OUT/<robot>/<set>/); the script prints one markdown table per robot: per set
and method the operation ratio, the path cost and length against A*'s
(geometric means over the queries run), the least clearance of the valid
paths (mean, least), the queries skipped (start or goal in the inflated
zone) and those that fell back; the machine and its load before and after.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from bench_search import machine
from mmp_astar.bench import evaluate
from mmp_astar.bench.generate import generate

REPO = Path(__file__).resolve().parents[1]

METHODS = "astar,wastar:1.5,llm-astar,mmp-astar,corridor,corridor:1/ring1/block3"
SETS = ("llm_astar", "complexity", "scale", "irregular")


def dataset(name: str, data: Path) -> Path:
    if name == "llm_astar":
        return REPO / "datasets" / "llm_astar" / "environment_50_30.json"
    path = data / name
    if not path.is_dir():
        generate(name, 20, 0, str(path))
    return path


def pct(v) -> str:
    return "n/a" if v is None else f"{v:.1f}"


def table(robot: str, results: dict) -> str:
    lines = [
        f"Robot radius {robot.split(':')[0]} cells, inflation radius {robot.split(':')[1]} cells, "
        "cost scaling factor 1, cost travel multiplier 2.",
        "",
        "| set | method | operation ratio (geo) | path cost vs A* (geo) | length vs A* (geo) "
        "| least clearance (mean / least) | valid | skipped | fell back |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, ev in results.items():
        skipped = ev.failed
        for m, by in ev.summary.items():
            s = by["overall"]
            mean, least = s.get("clearance_mean"), s.get("clearance_min")
            clearance = "n/a" if mean is None else f"{mean:.2f} / {least:.2f}"
            lines.append(
                f"| {name} | {m} | {pct(s['ops_geo'])} | {pct(s.get('cost_geo'))} | {pct(s['length_geo'])} "
                f"| {clearance} | {s['valid_ratio']:.1f} | {skipped}/{ev.total} | {s.get('fallbacks', 0)} |"
            )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(REPO / "runs" / "robot"))
    ap.add_argument("--robots", default="0.5:3,1:3", help="RADIUS:BAND pairs in cells, comma list")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    out = Path(args.out)
    data = out / "data"
    print(f"machine: {machine()}")
    t0 = time.perf_counter()
    tables = []
    for robot in args.robots.split(","):
        radius, band = (float(v) for v in robot.split(":"))
        results = {}
        for name in SETS:
            results[name] = evaluate(
                dataset(name, data),
                METHODS,
                out=out / robot.replace(":", "_") / name,
                force=True,
                workers=args.workers,
                robot_radius=radius,
                inflation_radius=band,
                cost_scaling_factor=1.0,
                command=f"perf/robot_tables.py --robots {robot} ({name})",
            )
        tables.append(table(robot, results))
    print(f"load average at the end {', '.join(f'{x:.2f}' for x in os.getloadavg())}; {time.perf_counter() - t0:.0f} s")
    print()
    print("\n\n".join(tables))
    return 0


if __name__ == "__main__":
    sys.exit(main())
