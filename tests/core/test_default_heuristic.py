"""The default heuristic "auto" (design.md sections 5.1 and 5.7): in fast mode the
move rule's tightest admissible heuristic (manhattan 4-connected, octile 8-connected),
Euclidean in reference mode and under compat llm-astar (the published code's rule,
so the paper's counts stay as they were). Checked through expansions against
explicit-heuristic calls, paths against an independent Dijkstra written here, and the
records (Python result, ``mmp plan --json``, ``mmp_plan``, run.json).
"""

import heapq
import json
import math
import subprocess

import numpy as np
import pytest

import mmp_astar
from mmp_astar.options import resolve_heuristic

from run_helpers import mmp, mmp_plan_binary

TIGHT = {"never": "manhattan", "always": "octile", "no-corner-cut": "octile"}
RULES = tuple(TIGHT)


def random_map(seed, n=48, density=0.25):
    rng = np.random.default_rng(seed)
    occ = rng.random((n, n)) < density
    occ[0, 0] = occ[n - 1, n - 1] = False
    return occ


def dijkstra(occ, start, goal, rule):
    """Optimal path cost by Dijkstra over the SPEC's moves (section 3): cardinal 1,
    diagonal sqrt 2; no-corner-cut needs both adjacent cardinal cells free; never:
    cardinal only. None when unreachable."""
    h, w = occ.shape
    steps = [(1, 0), (-1, 0), (0, 1), (0, -1)]
    if rule != "never":
        steps += [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) == goal:
            return d
        if d > dist[(x, y)]:
            continue
        for dx, dy in steps:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < w and 0 <= ny < h) or occ[ny, nx]:
                continue
            if dx and dy and rule == "no-corner-cut" and (occ[y, nx] or occ[ny, x]):
                continue
            nd = d + (math.sqrt(2) if dx and dy else 1.0)
            if nd < dist.get((nx, ny), math.inf):
                dist[(nx, ny)] = nd
                heapq.heappush(heap, (nd, (nx, ny)))
    return None


def signature(r):
    return (r.found, r.operations, r.storage, r.expansions, round(r.length, 9), r.path)


# ------------------------------------------------------------------ the rule


def test_resolution_table():
    for rule, tight in TIGHT.items():
        assert resolve_heuristic("auto", rule, "fast", "off") == tight
        assert resolve_heuristic("auto", rule, "reference", "off") == "euclidean"
        assert resolve_heuristic("auto", rule, "fast", "llm-astar") == "euclidean"
        for explicit in ("euclidean", "octile", "manhattan"):
            assert resolve_heuristic(explicit, rule, "fast", "off") == explicit
    assert mmp_astar.SearchOptions().heuristic == "auto"


@pytest.mark.parametrize("rule", RULES)
def test_default_call_searches_with_the_rules_heuristic(rule):
    """Every default call equals the call with the tight heuristic written out, and on an
    open map differs from the Euclidean call (so this fails on a Euclidean default)."""
    open_map = np.zeros((64, 64), bool)
    differs = False
    for occ in [open_map] + [random_map(s) for s in range(6)]:
        n = occ.shape[0]
        default = mmp_astar.search(occ, (0, 0), (n - 1, n - 1), diagonal=rule)
        tight = mmp_astar.search(occ, (0, 0), (n - 1, n - 1), diagonal=rule, heuristic=TIGHT[rule])
        euclid = mmp_astar.search(occ, (0, 0), (n - 1, n - 1), diagonal=rule, heuristic="euclidean")
        assert signature(default) == signature(tight)
        assert default.heuristic == TIGHT[rule] and euclid.heuristic == "euclidean"
        differs |= default.expansions < euclid.expansions
    assert differs
    # On the open 4-connected map the gap is large: the reason for the default.
    if rule == "never":
        d = mmp_astar.search(open_map, (0, 0), (63, 63), diagonal=rule)
        e = mmp_astar.search(open_map, (0, 0), (63, 63), diagonal=rule, heuristic="euclidean")
        assert d.expansions == 127 and e.expansions > 20 * d.expansions


def test_searcher_and_batch_resolve_per_call():
    """The rule is resolved when a query runs: a Searcher made for one rule and asked
    for another, or asked for reference mode, uses that call's rule and mode."""
    occ = random_map(11)
    n = occ.shape[0]
    s = mmp_astar.Searcher(occ)
    assert s.search((0, 0), (n - 1, n - 1)).heuristic == "octile"
    assert s.search((0, 0), (n - 1, n - 1), diagonal="never").heuristic == "manhattan"
    assert s.search((0, 0), (n - 1, n - 1), mode="reference").heuristic == "euclidean"
    batch = mmp_astar.search_batch(occ, [((0, 0), (n - 1, n - 1))], diagonal="never")
    one = mmp_astar.search(occ, (0, 0), (n - 1, n - 1), diagonal="never", heuristic="manhattan")
    assert signature(batch[0]) == signature(one) and batch[0].heuristic == "manhattan"


@pytest.mark.parametrize("rule", RULES)
def test_default_paths_are_optimal(rule):
    """The tight heuristics are admissible for their rule: the default call's path cost
    equals an independent Dijkstra's on every reachable query."""
    rng = np.random.default_rng(5)
    checked = 0
    for seed in range(8):
        occ = random_map(100 + seed, n=32, density=0.3)
        free = np.argwhere(~occ)
        for _ in range(6):
            (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
            s, g = (int(sx), int(sy)), (int(gx), int(gy))
            best = dijkstra(occ, s, g, rule)
            r = mmp_astar.search(occ, s, g, diagonal=rule)
            assert r.found == (best is not None)
            if best is not None:
                assert r.length == pytest.approx(best, rel=1e-9, abs=1e-9)
                checked += 1
    assert checked > 20


# ------------------------------------------------------------------ the paper's counts stay


def test_reference_and_compat_keep_euclidean(wall_scene, wall_scene_compat):
    """Reference mode and compat llm-astar give the Euclidean counts, call by call,
    with and without waypoints (A* under compat too)."""
    for scene, compat in ((wall_scene, "off"), (wall_scene_compat, "llm-astar")):
        q = scene.queries[0]
        for ws in (None, [], [(9, 10)], [(6, 9), (12, 10)]):
            for mode in ("reference", "fast") if compat == "llm-astar" else ("reference",):
                default = mmp_astar.search(scene, q.start, q.goal, ws, mode=mode, compat=compat)
                euclid = mmp_astar.search(scene, q.start, q.goal, ws, mode=mode, compat=compat, heuristic="euclidean")
                assert signature(default) == signature(euclid)
                assert default.heuristic == "euclidean"


def test_llm_astar_dataset_counts_unchanged(dataset_path):
    """Reference-mode A* and MMP-A* on LLM-A* queries: the default call's counts are
    those of heuristic="euclidean" written out (the paper's reproduction)."""
    scenes = mmp_astar.load_maps(str(dataset_path))[:5]
    for scene in scenes:
        for q in scene.queries[:2]:
            mid = ((q.start[0] + q.goal[0]) // 2, (q.start[1] + q.goal[1]) // 2)
            for ws in (None, [mid]):
                a = mmp_astar.search(scene, q.start, q.goal, ws, mode="reference")
                b = mmp_astar.search(scene, q.start, q.goal, ws, mode="reference", heuristic="euclidean")
                assert signature(a) == signature(b)


# ------------------------------------------------------------------ the records


def write_movingai(path, occ):
    h, w = occ.shape
    rows = ["".join("@" if v else "." for v in row) for row in occ]
    path.write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")


def test_mmp_plan_binary_records_the_resolved_heuristic(tmp_path):
    occ = random_map(3, n=40)
    path = tmp_path / "m.map"
    write_movingai(path, occ)
    binary = mmp_plan_binary()

    def run(*flags):
        proc = subprocess.run(
            [binary, "--map", str(path), "--start", "0,0", "--goal", "39,39", *flags],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert proc.returncode in (0, 3), proc.stderr
        return json.loads(proc.stdout)

    for rule, tight in TIGHT.items():
        doc = run("--diagonal", rule)
        assert doc["heuristic"] == tight
        lib = mmp_astar.search(occ, (0, 0), (39, 39), diagonal=rule)
        assert (doc["expansions"], doc["operations"]) == (lib.expansions, lib.operations)
        assert run("--diagonal", rule, "--heuristic", "euclidean")["heuristic"] == "euclidean"
        assert run("--diagonal", rule, "--mode", "reference")["heuristic"] == "euclidean"
        # The mode's name decides, not the tie flags: reference with them keeps Euclidean.
        assert run("--diagonal", rule, "--mode", "reference", "--skip-stale")["heuristic"] == "euclidean"
    assert run("--compat", "llm-astar", "--waypoints", "20,20")["heuristic"] == "euclidean"


def test_mmp_plan_json_names_the_heuristic(tmp_path):
    occ = random_map(4, n=40)
    path = tmp_path / "m.map"
    write_movingai(path, occ)
    base = ["plan", "--map", path, "--start", "0,0", "--goal", "39,39", "--method", "astar", "--json"]
    ref = json.loads(mmp(*base).stdout)
    assert ref["heuristic"] == "euclidean" and ref["mode"] == "reference"
    fast = json.loads(mmp(*base, "--mode", "fast", "--diagonal", "never").stdout)
    assert fast["heuristic"] == "manhattan"
    lib = mmp_astar.search(occ, (0, 0), (39, 39), diagonal="never", heuristic="manhattan")
    assert fast["expansions"] == lib.expansions


def test_run_json_records_the_resolved_heuristic(dataset_path, tmp_path):
    from mmp_astar.bench import evaluate

    for mode, expected in (("reference", "euclidean"), ("fast", "octile")):
        out = tmp_path / mode
        evaluate(dataset_path, "astar", limit=1, out=str(out), mode=mode)
        assert json.loads((out / "run.json").read_text())["settings"]["heuristic"] == expected
