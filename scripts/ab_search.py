"""A/B check of two builds of the search core: every result field, query by query.

Before changing the search (cpp/src/search.cpp, search_run.cpp and the
internal headers they use), snapshot the installed package, then
compare the two builds on the same seeded random queries:

    cp .venv/lib/python3.11/site-packages/mmp_astar/_core*.so /tmp/old_core.so
    .venv/bin/python scripts/ab_search.py --emit /tmp/old_core.so a.txt   # old build
    .venv/bin/python scripts/ab_search.py --emit "" b.txt                 # the installed build
    .venv/bin/python scripts/ab_search.py --compare a.txt b.txt

Queries: random maps up to 40 x 40 with 0-3 random waypoints, every heuristic,
diagonal policy, alpha, weight and beyond-reference switch, record_sets, and
several queries per Searcher (so reused node pools are covered); with
--all-options also every decay schedule and compat mode (a query set of its
own: the default one stays as it was, comparable with older outputs). With
--unit-costs every query without compat also gets costs of 1 on every cell
(the costed loop, which must give the unit loop's counts: compare its output
with a build's plain one). One line per
query: a digest of every field except wall time. Any difference is a
regression unless the change meant it; the tests compare against an
independent implementation, this compares against the previous build.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import random
import sys


def load_core(so_path: str):
    """The installed mmp_astar._core, or the extension file at so_path."""
    if not so_path:
        from mmp_astar import _core

        return _core
    import importlib.util

    # The module's init function is named after "_core", so load it as that.
    spec = importlib.util.spec_from_file_location("_core", so_path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def emit(
    so_path: str, out_file: str, count: int, seed: int, all_options: bool = False, unit_costs: bool = False
) -> None:
    import numpy as np

    _core = load_core(so_path)
    print(f"core: {_core.__file__}", file=sys.stderr)

    rng = random.Random(seed)
    heuristics = ["euclidean", "octile", "manhattan"]
    diagonals = ["always", "no-corner-cut", "never"]
    flags = ["prefer_larger_g", "skip_stale", "switch_on_free_only", "admissible_finish", "record_sets"]
    written = 0
    with open(out_file, "w") as out:
        while written < count:
            w, h = rng.randint(1, 40), rng.randint(1, 40)
            density = rng.choice([0.0, 0.1, 0.25, 0.4])
            nprng = np.random.default_rng(rng.randrange(1 << 30))
            occ = nprng.random((h, w)) < density
            grid = _core.Grid(occ)
            ones = _core.CellCosts(grid, np.ones(occ.shape, np.float32)) if unit_costs else None
            searcher = _core.Searcher(grid)
            free = [(x, y) for y in range(h) for x in range(w) if not occ[y, x]]
            if not free:
                continue
            for _ in range(rng.randint(1, 20)):  # > 7: the status epoch wraps
                start, goal = rng.choice(free), rng.choice(free)
                wps = [(rng.randrange(w), rng.randrange(h)) for _ in range(rng.randint(0, 3))]
                opts = {
                    "alpha": rng.choice([1.0, 0.7, 0.3, 0.05]),
                    "heuristic": rng.choice(heuristics),
                    "diagonal": rng.choice(diagonals),
                    "weight": rng.choice([1.0, 1.0, 1.5, 3.0]),
                }
                for f in flags:
                    opts[f] = rng.random() < 0.3
                if all_options:  # drawn last, so the default query set is unchanged
                    opts["decay"] = rng.choice(["per-switch", "normalised", "progress"])
                    opts["compat"] = rng.choice(["off", "llm-astar"])
                extra = {"costs": ones} if ones is not None and opts.get("compat", "off") == "off" else {}
                r = searcher.search(start, goal, wps, **opts, **extra)
                fields = (
                    r.found,
                    r.path,
                    repr(r.length),
                    r.operations,
                    r.storage,
                    r.expansions,
                    r.peak_open,
                    r.target_switches,
                    r.waypoints,
                    r.dropped_waypoints,
                    [(s.operation, s.expanded, s.reached, s.k) for s in r.switches],
                    sorted(r.closed_cells),
                    sorted(r.open_cells),
                )
                digest = hashlib.sha1(repr(fields).encode()).hexdigest()[:16]
                out.write(f"{written} {w}x{h} {start} {goal} {wps} {sorted(opts.items())} {digest}\n")
                written += 1
                if written >= count:
                    break


def compare(a: str, b: str) -> int:
    with open(a) as fa, open(b) as fb:
        la, lb = fa.readlines(), fb.readlines()
    if len(la) != len(lb):
        print(f"different query counts: {len(la)} vs {len(lb)}")
        return 1
    bad = [(x, y) for x, y in zip(la, lb) if x != y]
    for x, y in itertools.islice(bad, 5):
        print("A:", x.rstrip(), "\nB:", y.rstrip())
    print(f"{len(la)} queries, {len(bad)} differ")
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--emit", nargs=2, metavar=("CORE_SO", "OUT"), help='CORE_SO "" = the installed one')
    p.add_argument("--compare", nargs=2, metavar=("A", "B"))
    p.add_argument("--count", type=int, default=100_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--all-options", action="store_true", help="also draw decay and compat per query")
    p.add_argument("--unit-costs", action="store_true", help="costs of 1 on every cell (queries without compat)")
    a = p.parse_args()
    if a.emit:
        emit(a.emit[0], a.emit[1], a.count, a.seed, a.all_options, a.unit_costs)
        return 0
    if a.compare:
        return compare(*a.compare)
    p.error("give --emit or --compare")
    return 2


if __name__ == "__main__":
    sys.exit(main())
