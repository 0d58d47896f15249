"""Bounded and cancellable searches (docs/design.md 5.3): max_operations,
time_limit and a cancel from another thread stop a search with found False,
``stopped`` saying why, and the counts so far."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import mmp_astar
from mmp_astar import CancelToken

# A big open map searched in reference mode, 4-connected with the Manhattan
# heuristic: f ties everywhere, so the search expands most of the map (the
# reference tie rule's worst case) and runs long enough to be stopped.
SIDE = 2048
LONG = dict(mode="reference", diagonal="never", heuristic="euclidean")


@pytest.fixture(scope="module")
def open_grid():
    return mmp_astar.Grid(np.zeros((SIDE, SIDE), bool))


@pytest.mark.parametrize("limit", [1, 7, 1023, 1024, 1025, 5000, 77777])
@pytest.mark.parametrize("mode", ["reference", "fast"])
def test_max_operations_stops_at_the_bound(open_grid, limit, mode):
    # Euclidean written out: fast mode's own (Manhattan) heuristic reaches the goal in 4095 pops.
    r = mmp_astar.search(
        open_grid,
        (0, 0),
        (SIDE - 1, SIDE - 1),
        mode=mode,
        diagonal="never",
        heuristic="euclidean",
        max_operations=limit,
    )
    assert (r.found, r.stopped, r.path) == (False, "operations", [])
    assert abs(r.operations - limit) <= 0.01 * limit  # exact in fact: the bound is checked every pop
    assert r.expansions <= r.operations and r.storage > 0


def test_a_bound_the_search_does_not_reach_changes_nothing():
    occ = np.zeros((30, 40), bool)
    occ[5:25, 20] = True
    free = mmp_astar.search(occ, (1, 1), (38, 28), [(20, 2)], mode="reference")
    bounded = mmp_astar.search(
        occ, (1, 1), (38, 28), [(20, 2)], mode="reference", max_operations=free.operations, time_limit=60.0
    )
    assert bounded.found and bounded.stopped is None
    assert (bounded.path, bounded.operations, bounded.storage) == (free.path, free.operations, free.storage)
    # One operation fewer: stopped there, with the counts so far.
    short = mmp_astar.search(occ, (1, 1), (38, 28), [(20, 2)], mode="reference", max_operations=free.operations - 1)
    assert (short.found, short.stopped, short.operations) == (False, "operations", free.operations - 1)


def test_the_corridor_fallback_shares_the_bound():
    occ = np.zeros((10, 30), bool)
    labels = np.zeros((10, 30), int)
    labels[:, 10:20] = 1  # the corridor {0} cuts the map: the full map is searched after it
    free = mmp_astar.search(occ, (1, 5), (28, 5), corridor=(labels, [0]), mode="reference")
    assert free.found and free.corridor_fallback
    r = mmp_astar.search(
        occ, (1, 5), (28, 5), corridor=(labels, [0]), mode="reference", max_operations=free.corridor_operations + 10
    )
    assert (r.found, r.stopped, r.operations) == (False, "operations", free.corridor_operations + 10)


def test_time_limit_stops_within_a_few_milliseconds(open_grid):
    full = mmp_astar.search(open_grid, (0, 0), (SIDE - 1, SIDE - 1), **LONG, max_operations=2_000_000)
    assert full.stopped == "operations" and full.wall_time_s > 0.1  # long enough to stop early
    for limit in (0.005, 0.02):
        r = mmp_astar.search(open_grid, (0, 0), (SIDE - 1, SIDE - 1), **LONG, time_limit=limit)
        assert (r.found, r.stopped) == (False, "time")
        # Polled every 1024 pops (microseconds apart): measured overshoot a median
        # of 0.05-3 ms, at most 12 ms on a loaded 2-core VM (the thread
        # descheduled); this bound is generous.
        assert limit <= r.wall_time_s < limit + 0.1, r.wall_time_s
        assert 0 < r.operations < full.operations


@pytest.mark.parametrize("how", ["token", "searcher"])
def test_a_thread_cancels_a_running_search(open_grid, how):
    token = CancelToken()
    searcher = mmp_astar.Searcher(open_grid, **LONG)
    results = []
    worker = threading.Thread(
        target=lambda: results.append(
            searcher.search((0, 0), (SIDE - 1, SIDE - 1), cancel=token if how == "token" else None)
        )
    )
    t0 = time.perf_counter()
    worker.start()
    time.sleep(0.05)  # the search holds no GIL: this thread runs beside it
    (token.cancel if how == "token" else searcher.cancel)()
    worker.join(timeout=30)
    waited = time.perf_counter() - t0
    assert not worker.is_alive()
    (r,) = results
    assert (r.found, r.stopped) == (False, "cancelled")
    assert 0 < r.operations < SIDE * SIDE and waited < 2.0
    # The next search on the Searcher runs to its end (the cancel was for that one).
    again = searcher.search((0, 0), (5, 5))
    assert again.found and again.stopped is None


def test_a_cancelled_token_stops_every_search_given_it():
    token = CancelToken()
    token.cancel()
    occ = np.zeros((8, 8), bool)
    r = mmp_astar.search(occ, (0, 0), (7, 7), cancel=token)
    assert (r.found, r.stopped, r.operations, token.cancelled) == (False, "cancelled", 0, True)
    batch = mmp_astar.search_batch(occ, [((0, 0), (7, 7)), ((1, 1), (2, 2))], cancel=token)
    assert [b.stopped for b in batch] == ["cancelled", "cancelled"]
    assert mmp_astar.search(occ, (0, 0), (7, 7)).stopped is None


def test_bounds_in_json():
    occ = np.zeros((8, 8), bool)
    import json

    doc = json.loads(mmp_astar.search(occ, (0, 0), (7, 7), max_operations=3).to_json())
    assert (doc["found"], doc["stopped"], doc["operations"]) == (False, "operations", 3)
    assert json.loads(mmp_astar.search(occ, (0, 0), (7, 7)).to_json())["stopped"] is None


# ------------------------------------------------------------------ the command lines: --mode and the bounds

DEMO = mmp_astar.demo_scene_path()


def test_mmp_plan_binary_defaults_to_fast_and_takes_the_bounds():
    import json
    import subprocess

    from run_helpers import mmp_plan_binary

    def plan(*flags):
        proc = subprocess.run([mmp_plan_binary(), "--map", DEMO, *flags], capture_output=True, text=True, timeout=60)
        return proc, json.loads(proc.stdout) if proc.stdout else None

    scene = mmp_astar.load_map(str(DEMO))
    q = scene.queries[0]
    _, fast = plan()
    assert fast["mode"] == "fast" and fast["stopped"] is None
    assert fast["operations"] == mmp_astar.search(scene, q.start, q.goal).operations
    _, ref = plan("--mode", "reference")
    assert ref["mode"] == "reference"
    assert ref["operations"] == mmp_astar.search(scene, q.start, q.goal, mode="reference").operations
    _, stopped = plan("--max-operations", "40")
    assert (stopped["found"], stopped["stopped"], stopped["operations"], stopped["max_operations"]) == (
        False,
        "operations",
        40,
        40,
    )
    _, timed = plan("--time-limit", "30")
    assert timed["found"] and timed["time_limit"] == 30
    for bad in (("--max-operations", "0"), ("--time-limit", "-1"), ("--mode", "quick")):
        proc, _ = plan(*bad)
        assert proc.returncode == 2 and bad[0] in proc.stderr and proc.stderr.count("\n") == 1


def test_mmp_plan_keeps_reference_and_takes_mode_and_bounds():
    import json

    from run_helpers import mmp

    scene = mmp_astar.load_map(str(DEMO))
    q = scene.queries[0]
    plain = json.loads(mmp("plan", "--map", DEMO, "--method", "astar", "--json").stdout)
    assert plain["mode"] == "reference"
    assert plain["operations"] == mmp_astar.search(scene, q.start, q.goal, mode="reference").operations
    fast = json.loads(mmp("plan", "--map", DEMO, "--method", "astar", "--mode", "fast", "--json").stdout)
    assert fast["mode"] == "fast" and fast["operations"] == mmp_astar.search(scene, q.start, q.goal).operations
    stopped = json.loads(mmp("plan", "--map", DEMO, "--method", "astar", "--max-operations", "25", "--json").stdout)
    assert (stopped["found"], stopped["stopped"], stopped["operations"]) == (False, "operations", 25)
    bad = mmp("plan", "--map", DEMO, "--time-limit", "nan")
    assert bad.returncode == 2 and "--time-limit" in bad.stderr


def test_mmp_bench_records_the_mode(tmp_path):
    import json

    from run_helpers import mmp, rows_of

    dataset = str(DEMO)
    for mode in ("reference", "fast"):
        out = tmp_path / mode
        flags = ["--mode", mode] if mode == "fast" else []
        proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--out", out, *flags)
        assert proc.returncode == 0, proc.stderr
        run = json.loads((out / "run.json").read_text())
        assert run["settings"]["mode"] == mode
        rows = rows_of(out)
        assert rows and all(r["mode"] == mode for r in rows)
        scene = mmp_astar.load_map(dataset)
        expected = sorted(mmp_astar.search(scene, q.start, q.goal, mode=mode).operations for q in scene.queries)
        assert sorted(r["operations"] for r in rows) == expected
        assert "mode" in (out / "results.csv").read_text().splitlines()[0].split(",")
