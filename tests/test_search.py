"""The native search against independent solvers and the rules of docs/design.md section 5."""

import functools
import math
import random

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import mmp_astar
from mmp_astar import InputError

from reference_search import blocked_cells, reference_search, schedule_weight

# These tests pin the paper's rules and counts: reference mode (the library's
# default is fast, docs/design.md 5.3).
search = functools.partial(mmp_astar.search, mode="reference")
search_batch = functools.partial(mmp_astar.search_batch, mode="reference")
Searcher = functools.partial(mmp_astar.Searcher, mode="reference")


def dijkstra_length(occ, start, goal, diagonal):
    """Shortest path length by scipy's Dijkstra over an explicit move graph."""
    h, w = occ.shape

    def idx(x, y):
        return y * w + x

    rows, cols, vals = [], [], []
    for y in range(h):
        for x in range(w):
            if occ[y, x]:
                continue
            for dx, dy in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]:
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or occ[ny, nx]:
                    continue
                diag = dx != 0 and dy != 0
                if diag and diagonal == "never":
                    continue
                if diag and diagonal == "no-corner-cut" and (occ[y, nx] or occ[ny, x]):
                    continue
                rows.append(idx(x, y))
                cols.append(idx(nx, ny))
                vals.append(math.sqrt(2) if diag else 1.0)
    graph = sp.csr_matrix((vals, (rows, cols)), shape=(w * h, w * h))
    dist = dijkstra(graph, indices=idx(*start))
    return dist[idx(*goal)]


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut", "never"])
def test_astar_lengths_equal_dijkstra_on_random_grids(diagonal):
    rng = np.random.default_rng(7)
    heuristic = {"always": "euclidean", "no-corner-cut": "octile", "never": "manhattan"}[diagonal]
    checked = unreachable = 0
    for trial in range(60):
        h, w = rng.integers(1, 25), rng.integers(1, 25)
        occ = rng.random((h, w)) < rng.uniform(0.0, 0.45)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
        expected = dijkstra_length(occ, (sx, sy), (gx, gy), diagonal)
        for heur in ("euclidean", heuristic):
            r = search(occ, (sx, sy), (gx, gy), diagonal=diagonal, heuristic=heur)
            if math.isinf(expected):
                assert not r.found
                unreachable += 1
                continue
            assert r.found
            assert r.length == pytest.approx(expected, abs=1e-9)
            assert all(not occ[y, x] for x, y in r.path)
            checked += 1
    assert checked > 50 and unreachable > 0


def test_forward_and_reverse_paths_have_equal_length():
    rng = np.random.default_rng(3)
    for _ in range(20):
        occ = rng.random((30, 40)) < 0.3
        free = np.argwhere(~occ)
        (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
        a = search(occ, (sx, sy), (gx, gy))
        b = search(occ, (gx, gy), (sx, sy))
        assert a.found == b.found
        if a.found:
            assert a.length == pytest.approx(b.length, abs=1e-9)


def test_one_by_n_grids():
    row = np.zeros((1, 9), bool)
    r = search(row, (0, 0), (8, 0))
    assert r.length == 8 and len(r.path) == 9
    col = np.zeros((9, 1), bool)
    assert search(col, (0, 8), (0, 0)).length == 8
    one = np.zeros((1, 1), bool)
    r = search(one, (0, 0), (0, 0))
    assert r.found and r.path == [(0, 0)] and r.length == 0 and r.operations == 1


def test_reference_counts_match_independent_implementation(dataset_path):
    """Operations, storage, path and switch points equal the independent
    re-implementation of docs/design.md section 5, query by query, for A*, LLM-A*
    (alpha 1) and MMP-A* (alpha 0.7 and 0.3) with random waypoints."""
    scenes = mmp_astar.load_maps(str(dataset_path))
    rng = random.Random(11)
    compared = with_switches = stale_seen = 0
    for scene in scenes[::4]:  # 25 maps x 10 queries
        blocked = blocked_cells(scene)
        for q in scene.queries:
            n = rng.randint(0, 5)
            wps = [(rng.randint(1, scene.width - 2), rng.randint(1, scene.height - 2)) for _ in range(n)]
            for alpha, waypoints in ((1.0, []), (1.0, wps), (0.7, wps), (0.3, wps)):
                ref = reference_search(blocked, q.start, q.goal, waypoints, alpha)
                got = search(scene.occupancy, q.start, q.goal, waypoints=waypoints, alpha=alpha)
                assert got.found == ref["found"]
                assert got.operations == ref["operations"], (scene.name, q, waypoints, alpha)
                assert got.storage == ref["storage"]
                assert got.path == ref["path"]
                assert got.length == ref["length"]
                assert got.target_switches == ref["k"]
                assert [(s.operation, s.expanded, s.reached) for s in got.switches] == ref["switches"]
                assert got.waypoints == ref["targets"]
                compared += 1
                with_switches += got.target_switches > 0
                stale_seen += got.operations > got.expansions
    assert compared == 1000
    assert with_switches > 100 and stale_seen > 50  # the interesting rules were exercised


def test_waypoint_weights_by_hand():
    # Targets (0,0) -> (3,4) -> (3,10) -> (9,10): legs 5, 6, 6 (total 17), n = 2.
    targets = [(0, 0), (3, 4), (3, 10), (9, 10)]
    got = {d: mmp_astar._core.waypoint_weights(d, 0.5, targets) for d in ("per-switch", "normalised", "progress")}
    assert got["per-switch"] == [1.0, 0.5, 0.25]
    assert got["normalised"] == pytest.approx([1.0, 0.5**0.5, 0.5])
    assert got["progress"] == pytest.approx([1.0, 0.5 ** (5 / 17), 0.5 ** (11 / 17)])
    # One waypoint: normalised is per-switch; a zero-length guide falls back to k / n.
    assert mmp_astar._core.waypoint_weights("normalised", 0.7, [(0, 0), (2, 0), (5, 0)]) == [1.0, 0.7]
    assert mmp_astar._core.waypoint_weights("progress", 0.5, [(1, 1), (1, 1), (1, 1)]) == [1.0, 0.5]
    with pytest.raises(InputError, match="decay schedule 'linear'"):
        search(np.zeros((5, 5), bool), (0, 0), (4, 4), waypoints=[(2, 2)], decay="linear")


@pytest.mark.parametrize("decay", ["normalised", "progress"])
def test_decay_schedules_match_independent_implementation(dataset_path, decay):
    """Each schedule's search equals the plain re-implementation fed the
    schedule's weights, query by query; and the schedule changes the search."""
    scenes = mmp_astar.load_maps(str(dataset_path))
    rng = random.Random(12)
    compared = differs = 0
    for scene in scenes[1::5]:  # 20 maps x 10 queries
        blocked = blocked_cells(scene)
        for q in scene.queries:
            wps = [
                (rng.randint(1, scene.width - 2), rng.randint(1, scene.height - 2)) for _ in range(rng.randint(2, 5))
            ]
            ref = reference_search(blocked, q.start, q.goal, wps, 0.7, weights=schedule_weight(decay, 0.7))
            got = search(scene.occupancy, q.start, q.goal, waypoints=wps, alpha=0.7, decay=decay)
            assert (got.found, got.operations, got.storage, got.path) == (
                ref["found"],
                ref["operations"],
                ref["storage"],
                ref["path"],
            ), (scene.name, q, wps)
            assert [(s.operation, s.expanded, s.reached) for s in got.switches] == ref["switches"]
            per_switch = search(scene.occupancy, q.start, q.goal, waypoints=wps, alpha=0.7)
            differs += per_switch.operations != got.operations
            compared += 1
    assert compared == 200
    assert differs > 20


def test_fast_mode_is_the_deep_ties_bundle():
    # 4-connected, Manhattan, empty map: every monotone cell has f = C*; the
    # deep-ties rule expands one cell per step, the reference rule sweeps.
    occ = np.zeros((20, 30), dtype=bool)
    kw = dict(diagonal="never", heuristic="manhattan")
    fast = search(occ, (0, 0), (29, 19), mode="fast", **kw)
    assert fast.found and fast.expansions == 29 + 19 + 1
    assert fast.operations == fast.expansions  # stale pops skipped
    ref = search(occ, (0, 0), (29, 19), mode="reference", **kw)
    assert ref.length == fast.length and ref.expansions > 3 * fast.expansions
    # The library's default is fast (mmp plan and mmp bench keep reference).
    assert mmp_astar.search(occ, (0, 0), (29, 19), **kw).expansions == fast.expansions
    batch = search_batch(occ, [((0, 0), (29, 19), [])], mode="fast", **kw)
    assert batch[0].expansions == fast.expansions
    with pytest.raises(InputError, match="search mode 'quick'"):
        search(occ, (0, 0), (5, 5), mode="quick")


def test_all_dataset_queries_solved_collision_free(dataset_path):
    scenes = mmp_astar.load_maps(str(dataset_path))
    total = 0
    for scene in scenes:
        occ = scene.occupancy
        results = search_batch(scene.grid, [(q.start, q.goal, ()) for q in scene.queries], threads=2)
        for r in results:
            total += 1
            assert r.found
            assert all(not occ[y, x] for x, y in r.path)
            assert all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 for a, b in zip(r.path, r.path[1:]))
    assert total == 1000


def test_alpha_one_is_llm_astar_and_no_waypoints_is_astar(dataset_path):
    """With waypoints (without them alpha cannot matter): alpha 1 is LLM-A*
    (the independent reference at alpha 1, and the llm-astar planner), and a
    decaying alpha gives another search on some queries."""
    from mmp_astar.guidance.llm import GivenWaypoints
    from mmp_astar.guidance.planner import Method, Planner

    scene = mmp_astar.load_map(str(dataset_path), 10)
    blocked = blocked_cells(scene)
    rng = random.Random(3)
    differs = 0
    for q in scene.queries:
        free = [(x, y) for x in range(1, scene.width - 1) for y in range(1, scene.height - 1) if (x, y) not in blocked]
        wps = rng.sample(free, 3)
        one = search(scene.occupancy, q.start, q.goal, waypoints=wps, alpha=1.0)
        ref = reference_search(blocked, q.start, q.goal, wps, 1.0)
        assert (one.operations, one.storage, one.path) == (ref["operations"], ref["storage"], ref["path"])
        llm = Planner(method="llm-astar", llm=GivenWaypoints(wps)).plan(scene, q.start, q.goal)
        at_one = Method("mmp-astar@1", "mmp-astar", alpha=1.0)
        mmp1 = Planner(method=at_one, llm=GivenWaypoints(wps), vlm="none").plan(scene, q.start, q.goal)
        assert (llm.search.operations, llm.search.path) == (one.operations, one.path)
        assert (mmp1.search.operations, mmp1.search.path) == (one.operations, one.path)
        decayed = search(scene.occupancy, q.start, q.goal, waypoints=wps, alpha=0.7)
        differs += decayed.operations != one.operations
        astar = search(scene.occupancy, q.start, q.goal)
        for alpha in (1.0, 0.7, 0.1):  # no waypoints: every alpha is plain A*
            r = search(scene.occupancy, q.start, q.goal, alpha=alpha)
            assert (r.operations, r.storage, r.path) == (astar.operations, astar.storage, astar.path)
    assert differs >= 3, differs


def _bordered_random_map(rng, w=32, h=22, density=0.22):
    occ = rng.random((h, w)) < density
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut"])
@pytest.mark.parametrize("option", ["admissible_finish", "switch_on_free_only"])
def test_search_options_with_waypoints_match_the_reference(diagonal, option):
    """admissible_finish and switch_on_free_only change the search only with
    waypoints (and switch_on_free_only only where a waypoint is reached by a
    corner-cut diagonal): compared with the independent reference, option on
    and off, on random maps and waypoints; the option must make a difference
    on some queries, or the comparison would prove nothing."""
    rng = np.random.default_rng(17)
    prng = random.Random(17)
    compared = changed = 0
    for _ in range(40):
        occ = _bordered_random_map(rng)
        blocked = {(int(x), int(y)) for y, x in zip(*np.nonzero(occ))}
        free = sorted({(x, y) for x in range(occ.shape[1]) for y in range(occ.shape[0])} - blocked)
        for _ in range(6):
            start, goal = prng.sample(free, 2)
            wps = prng.sample(free, prng.randint(1, 4))
            alpha = prng.choice([1.0, 0.7, 0.3])
            outcomes = []
            for on in (False, True):
                ref = reference_search(blocked, start, goal, wps, alpha, diagonal=diagonal, **{option: on})
                got = search(occ, start, goal, waypoints=wps, alpha=alpha, diagonal=diagonal, **{option: on})
                assert got.found == ref["found"]
                assert (got.operations, got.storage) == (ref["operations"], ref["storage"]), (start, goal, wps)
                assert got.path == ref["path"]
                assert got.target_switches == ref["k"]
                outcomes.append((ref["operations"], ref["storage"], tuple(ref["path"]), ref["k"]))
                compared += 1
            changed += outcomes[0] != outcomes[1]
    assert compared == 480
    if option == "switch_on_free_only" and diagonal == "always":
        assert changed == 0  # every step onto a free target is collision-free
    else:
        print(f"{option} ({diagonal}) changed {changed} of 240 queries")
        assert changed >= 10, changed


def test_batch_equals_single_and_releases_gil_safely(dataset_path):
    scene = mmp_astar.load_map(str(dataset_path), 5)
    queries = [(q.start, q.goal, [(25, 15)]) for q in scene.queries]
    batch = search_batch(scene.occupancy, queries, threads=3, alpha=0.7)
    for (s, g, w), r in zip(queries, batch):
        one = search(scene.occupancy, s, g, waypoints=w, alpha=0.7)
        assert (r.operations, r.storage, r.path) == (one.operations, one.storage, one.path)


def test_weighted_astar_bounds_and_options():
    rng = np.random.default_rng(5)
    occ = rng.random((60, 80)) < 0.25
    occ[5, 5] = occ[55, 75] = False
    base = search(occ, (5, 5), (75, 55))
    assert base.found
    for w in (1.5, 2.0, 5.0):
        r = search(occ, (5, 5), (75, 55), weight=w)
        assert r.found
        assert base.length - 1e-9 <= r.length <= w * base.length + 1e-9
    r = search(occ, (5, 5), (75, 55), weight=3.0, skip_stale=True, prefer_larger_g=True)
    assert r.operations == r.expansions  # no stale pops counted
    # An admissible finish with the goal as the only target is plain A*.
    fin = search(occ, (5, 5), (75, 55), admissible_finish=True, alpha=0.5)
    assert fin.length == pytest.approx(base.length)


@pytest.mark.parametrize("start,goal", [((0, 0), (29, 19)), ((25, 3), (2, 17)), ((3, 18), (27, 0)), ((29, 19), (0, 0))])
def test_prefer_larger_g_walks_straight_through_f_ties(start, goal):
    # 4-connected, Manhattan heuristic, empty map: g and h are integers, so
    # every cell of every monotone path has exactly f = C*, and each expanded
    # one has a deeper neighbour with that f. Deeper-first tie-breaking then
    # expands exactly one cell per path step, whatever order it gives among
    # equal depths. (With sqrt(2) steps, rounding in g + h decides most f
    # "ties" before g does, so no such count holds there.)
    occ = np.zeros((20, 30), dtype=bool)
    deep = search(occ, start, goal, diagonal="never", heuristic="manhattan", prefer_larger_g=True, skip_stale=True)
    steps = abs(goal[0] - start[0]) + abs(goal[1] - start[1])
    assert deep.found and len(deep.path) == steps + 1
    assert deep.expansions == steps + 1
    # The reference rule (smaller x first) sweeps f = C* cells unless the
    # goal lies toward smaller x.
    ref = search(occ, start, goal, diagonal="never", heuristic="manhattan")
    assert ref.length == deep.length
    if goal[0] > start[0]:
        assert ref.expansions > 3 * deep.expansions


def test_record_sets_match_counts():
    rng = np.random.default_rng(9)
    occ = rng.random((40, 40)) < 0.2
    occ[1, 1] = occ[38, 38] = False
    r = search(occ, (1, 1), (38, 38), waypoints=[(20, 5)], alpha=0.7, record_sets=True)
    assert len(r.closed_cells) == r.expansions
    assert len(set(r.closed_cells)) == r.expansions
    assert not set(r.closed_cells) & set(r.open_cells)
    assert len(r.closed_cells) + len(r.open_cells) <= r.storage


def test_pool_cache_gives_fresh_results_and_can_be_turned_off():
    # Calls alternate between two maps of one shape, so each call's pools were
    # marked by the other map's searches; more calls than the status byte's 7
    # epochs. Every field must equal a search on fresh pools (cache off).
    rng = np.random.default_rng(4)
    maps = [rng.random((20, 30)) < 0.25 for _ in range(2)]
    queries = []
    for i in range(40):
        occ = maps[i % 2]
        free = np.argwhere(~occ)
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        queries.append(
            (
                occ,
                (int(sx), int(sy)),
                (int(gx), int(gy)),
                dict(
                    diagonal=["always", "never", "no-corner-cut"][i % 3],
                    prefer_larger_g=bool(i % 4 == 1),
                    waypoints=[(15, 10)] if i % 5 == 0 else [],
                    alpha=0.6,
                ),
            )
        )

    def fields(r):
        return (
            r.found,
            r.path,
            r.operations,
            r.storage,
            r.expansions,
            r.peak_open,
            sorted(r.closed_cells),
            sorted(r.open_cells),
        )

    limit = mmp_astar.set_pool_cache_limit(0)  # empty it (earlier tests' shapes) ...
    mmp_astar.set_pool_cache_limit(limit)  # ... and turn it back on
    cached = [fields(search(occ, s, g, record_sets=True, **kw)) for occ, s, g, kw in queries]
    assert mmp_astar.pool_cache_bytes() == 22 * 32 * 9  # one set kept: padded cells x 9 bytes
    mmp_astar.set_pool_cache_limit(0)
    try:
        assert mmp_astar.pool_cache_bytes() == 0
        fresh = [fields(search(occ, s, g, record_sets=True, **kw)) for occ, s, g, kw in queries]
        assert mmp_astar.pool_cache_bytes() == 0
    finally:
        mmp_astar.set_pool_cache_limit(limit)
    assert cached == fresh


@pytest.mark.parametrize("bad", [-1, 1.5, "1024", None, True])
def test_pool_cache_limit_rejects_non_byte_counts(bad):
    limit = mmp_astar.set_pool_cache_limit(12345)
    with pytest.raises(InputError, match="pool cache limit"):
        mmp_astar.set_pool_cache_limit(bad)
    assert mmp_astar.set_pool_cache_limit(limit) == 12345  # unchanged by the refusal


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(start=(-1, 0), goal=(3, 3)), "start"),
        (dict(start=(0, 0), goal=(30, 3)), "goal"),
        (dict(start=(1, 1), goal=(3, 3), alpha=0.0), "alpha"),
        (dict(start=(1, 1), goal=(3, 3), alpha=1.5), "alpha"),
        (dict(start=(1, 1), goal=(3, 3), heuristic="chebyshev"), "heuristic"),
        (dict(start=(1, 1), goal=(3, 3), diagonal="sometimes"), "diagonal"),
        (dict(start=(1, 1), goal=(3, 3), waypoints=[(99, 1)]), "waypoint"),
        (dict(start=(1, 1), goal=(3, 3), weight=0.5), "weight"),
        (dict(start=(2, 0), goal=(3, 3)), "blocked"),
    ],
)
def test_bad_input_is_a_clear_input_error(kwargs, needle):
    occ = np.zeros((10, 10), bool)
    occ[0, 2] = True
    with pytest.raises(InputError, match=needle):
        search(occ, **kwargs)


@pytest.mark.parametrize(
    "start, needle", [((1.5, 2), "integer"), ((1,), "pair"), ("ab", "integer"), ((True, 1), "integer"), (None, "pair")]
)
def test_bad_points_are_input_errors(start, needle):
    occ = np.zeros((5, 5), bool)
    with pytest.raises(InputError, match=needle):
        search(occ, start, (3, 3))
    with pytest.raises(InputError, match="waypoint 1"):
        search(occ, (0, 0), (3, 3), waypoints=[start])
    assert search(occ, (np.int64(1), np.int32(1)), (3, 3)).found


def test_bad_arrays():
    with pytest.raises(InputError, match="2-D"):
        search(np.zeros((3, 3, 3), bool), (0, 0), (1, 1))
    with pytest.raises(InputError, match="positive"):
        search(np.zeros((0, 5), bool), (0, 0), (1, 1))
    with pytest.raises(InputError, match="dtype"):
        search(np.array([["a", "b"]]), (0, 0), (1, 0))
    # Non-contiguous views and other dtypes work, nonzero = blocked.
    big = np.zeros((20, 20), np.float32)
    big[::2, 1] = 0.5
    view = big[::2, ::2]
    r = search(big, (0, 0), (2, 0))
    assert (1, 0) not in r.path
    assert search(view, (0, 0), (9, 9)).found


def test_occupancy_view_is_the_grid_in_place():
    rng = np.random.default_rng(12)
    occ = rng.random((30, 40)) < 0.2
    occ[2, 2] = occ[27, 37] = occ[0, 0] = False
    grid = mmp_astar.Grid(occ)
    view = grid.occupancy_view()
    assert view.shape == occ.shape and view.dtype == bool and view.flags.writeable
    assert np.array_equal(view, occ)
    assert np.shares_memory(view, grid.occupancy_view())  # one buffer: the grid's
    assert not np.shares_memory(view, grid.occupancy)  # the property is a copy

    kept = Searcher(grid)  # made before the write
    before = search(grid, (2, 2), (37, 27), heuristic="octile")
    assert before.found
    x, y = before.path[len(before.path) // 2]
    view[y, x] = True  # block a cell on the path
    occ2 = occ.copy()
    occ2[y, x] = True
    expected = search(occ2, (2, 2), (37, 27), heuristic="octile")
    for r in (
        search(grid, (2, 2), (37, 27), heuristic="octile"),
        kept.search((2, 2), (37, 27), heuristic="octile"),
    ):
        assert (x, y) not in r.path
        assert (r.path, r.operations, r.storage) == (expected.path, expected.operations, expected.storage)
    assert np.array_equal(grid.occupancy, occ2)

    view[0, 0] = 7  # bool dtype: stored as 1 (blocked)
    assert grid.blocked(0, 0) and view.view(np.uint8)[0, 0] == 1
    with pytest.raises(IndexError):
        view[30, 0]  # the frame is not part of the view
    del grid, kept
    assert view.sum() == occ2.sum() + 1  # the view keeps the grid alive


def test_segment_free():
    occ = np.zeros((6, 6), bool)
    occ[1, 2] = occ[2, 1] = True
    grid = mmp_astar.Grid(occ)
    assert mmp_astar.segment_free(grid, (1, 1), (2, 2))
    assert not mmp_astar.segment_free(grid, (0, 1), (3, 1))
