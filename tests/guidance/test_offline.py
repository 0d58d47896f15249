"""The offline stand-ins: ``coarse`` (LLM) and ``clearance`` (VLM)."""

import math
import statistics

import numpy as np
import pytest

import mmp_astar
from mmp_astar.bench.query import path_valid
from mmp_astar.errors import InputError
from mmp_astar.guidance.offline.clearance import ClearanceFilter
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.offline.grid import clearance_at
from mmp_astar.guidance.stages import Proposal, Selection

from barrier_maps import random_barrier_maps as barrier_maps


def bordered(w, h):
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def run_pipeline(maps, guide, filt, alpha=0.7):
    rows = []
    for occ, queries in maps:
        for s, g in queries:
            pr = guide.propose(occ, s, g)
            for x, y in pr.waypoints:
                assert 0 <= x < occ.shape[1] and 0 <= y < occ.shape[0] and not occ[y, x]
            sel = filt.select(occ, s, g, pr.waypoints)
            assert sel.ids == sorted(sel.ids)
            kept = [pr.waypoints[i - 1] for i in sel.ids]
            a = mmp_astar.search(occ, s, g)
            m = mmp_astar.search(occ, s, g, waypoints=kept, alpha=alpha)
            assert m.found == a.found
            if m.found:
                assert path_valid(occ, m.path)
                assert tuple(m.path[0]) == s and tuple(m.path[-1]) == g
            rows.append((a.operations, m.operations, pr.guide_operations))
    share = sum(mo < ao for ao, mo, _ in rows) / len(rows)
    ratio = statistics.median(mo / ao for ao, mo, _ in rows)
    ratio_g = statistics.median((mo + go) / ao for ao, mo, go in rows)
    return share, ratio, ratio_g


# ------------------------------------------------------------ coarse guide ---


def test_waypoints_are_free_cells_and_work_is_reported(dataset_path):
    scenes = mmp_astar.load_maps(str(dataset_path))
    guide = CoarseGuide()
    n_with = 0
    for sc in scenes[:20]:
        for q in sc.queries[:3]:
            r = guide.propose(sc, q.start, q.goal)
            assert isinstance(r, Proposal)
            assert r.guide_operations > 0
            if "in sight" in r.note:  # one line check, no coarse search
                assert (
                    r.guide_operations == 1 and r.waypoints == [] and mmp_astar.segment_free(sc.grid, q.start, q.goal)
                )
                continue
            assert r.guide_storage > 0
            assert r.stats["coarse_pops"] > 0 and r.guide_operations >= r.stats["coarse_pops"]
            assert guide.max_waypoints is None  # the default: every turning point
            assert len(r.waypoints) <= r.stats["turning_points"]
            assert r.note
            for x, y in r.waypoints:
                assert isinstance(x, int) and isinstance(y, int)
                assert 0 <= x < sc.width and 0 <= y < sc.height
                assert not sc.occupancy[y, x]
                assert (x, y) not in (q.start, q.goal)
            n_with += bool(r.waypoints)
    assert n_with >= 30  # most dataset queries need to turn around a barrier


def test_single_gap_inside_a_block_is_kept():
    # A wall at x = 10 with one free cell at y = 13: inside block (8..11, 12..15).
    occ = bordered(24, 24)
    occ[:, 10] = True
    occ[13, 10] = False
    guide = CoarseGuide(block=4)
    r = guide.propose(occ, (3, 3), (20, 3))
    assert r.route, r.note
    assert r.waypoints
    # The route has to go down to the gap and back up.
    assert max(y for _, y in r.route) >= 12
    chain = [(3, 3)] + r.waypoints + [(20, 3)]
    # Guided search reaches the goal through the gap.
    m = mmp_astar.search(occ, (3, 3), (20, 3), waypoints=r.waypoints, alpha=0.7)
    assert m.found and (10, 13) in [tuple(p) for p in m.path]
    assert len(chain) >= 3
    # Closing the gap makes the goal unreachable, and the guide says so.
    occ[13, 10] = True
    r2 = guide.propose(occ, (3, 3), (20, 3))
    assert r2.waypoints == [] and "unreachable" in r2.note
    assert r2.guide_operations > 0


def test_block_split_by_a_wall_is_two_nodes_and_no_shortcut():
    # A wall at x = 10 open only at y = 1; block (8..11, 12..15) holds two
    # free components (x 8-9 and x 11) that touch nothing across the wall.
    occ = bordered(24, 24)
    occ[2:, 10] = True
    guide = CoarseGuide(block=4)
    ab, _ = guide._abstraction(occ)
    left, right = ab.label[13, 9], ab.label[13, 11]
    assert left >= 0 and right >= 0 and left != right
    assert right not in ab.adj[left]
    r = guide.propose(occ, (8, 13), (12, 13))
    assert r.route
    # No fake shortcut through the block: the route climbs to the top row of
    # blocks (y 0..3), where the opening is.
    assert min(y for _, y in r.route) <= 3
    assert r.waypoints and min(y for _, y in r.waypoints) <= 6
    # The route is a chain of abstract nodes: consecutive points are in one
    # (block, component) node or are one legal move across a node boundary.
    for a, b in zip(r.route, r.route[1:]):
        la, lb = ab.label[a[1], a[0]], ab.label[b[1], b[0]]
        if la != lb:
            assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1 and lb in ab.adj[la]
    crossings = [(a, b) for a, b in zip(r.route, r.route[1:]) if (a[0] < 10) != (b[0] < 10)]
    assert crossings and all(max(a[1], b[1]) <= 3 for a, b in crossings)


def test_deterministic(dataset_path):
    sc = mmp_astar.load_map(str(dataset_path), 7)
    outs = []
    for _ in range(2):
        g, f = CoarseGuide(), ClearanceFilter()
        res = []
        for q in sc.queries:
            r = g.propose(sc, q.start, q.goal)
            s = f.select(sc, q.start, q.goal, r.waypoints)
            res.append((r.waypoints, r.guide_operations, r.guide_storage, r.route, s.ids, s.reasons))
        outs.append(res)
    assert outs[0] == outs[1]
    # The bare array gives the same answer as the Scene.
    q = sc.queries[0]
    assert (
        CoarseGuide().propose(sc.occupancy, q.start, q.goal).waypoints
        == CoarseGuide().propose(sc, q.start, q.goal).waypoints
    )


def test_diagonal_policies_are_respected():
    # Two 3x3 rooms joined only where two cells touch at a corner:
    # 'always' squeezes through, 'never' and 'no-corner-cut' cannot.
    occ = np.ones((6, 6), dtype=bool)
    occ[0:3, 0:3] = False
    occ[3:6, 3:6] = False
    always = CoarseGuide(block=2, diagonal="always").propose(occ, (0, 0), (5, 5))
    assert always.route
    assert mmp_astar.search(occ, (0, 0), (5, 5), diagonal="always").found
    for rule in ("never", "no-corner-cut"):
        r = CoarseGuide(block=2, diagonal=rule).propose(occ, (0, 0), (5, 5))
        assert not r.route and "unreachable" in r.note
        assert not mmp_astar.search(occ, (0, 0), (5, 5), diagonal=rule).found


def test_random_maps_never_crash_and_match_reachability():
    rng = np.random.default_rng(5)
    guide, filt = CoarseGuide(block=3, max_waypoints=3), ClearanceFilter()
    for _ in range(60):
        h, w = int(rng.integers(1, 25)), int(rng.integers(1, 25))
        occ = rng.random((h, w)) < rng.uniform(0.0, 0.6)
        free = np.argwhere(~occ)
        if len(free) == 0:
            continue
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        s, g = (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
        r = guide.propose(occ, s, g)
        reachable = mmp_astar.search(occ, s, g).found
        # The abstraction is exact about connectivity.
        assert bool(r.route) == reachable or s == g
        for x, y in r.waypoints:
            assert not occ[y, x]
        sel = filt.select(occ, s, g, r.waypoints + [(0, 0)])
        assert all(1 <= i <= len(r.waypoints) + 1 for i in sel.ids)


@pytest.mark.parametrize(
    "occ,start,goal",
    [
        (np.zeros((1, 12), dtype=bool), (0, 0), (11, 0)),
        (np.zeros((12, 1), dtype=bool), (0, 11), (0, 0)),
        (np.zeros((1, 1), dtype=bool), (0, 0), (0, 0)),
    ],
)
def test_tiny_maps(occ, start, goal):
    r = CoarseGuide().propose(occ, start, goal)
    assert r.waypoints == []
    s = ClearanceFilter(min_clearance=1).select(
        occ, start, goal, [(5 if occ.shape[1] > 1 else 0, 5 if occ.shape[0] > 1 else 0)]
    )
    assert s.ids == [] and 1 in s.reasons


def test_start_equals_goal_and_fully_blocked():
    occ = np.ones((9, 9), dtype=bool)
    occ[1, 1] = occ[7, 7] = False
    g = CoarseGuide()
    same = g.propose(occ, (1, 1), (1, 1))
    assert same.waypoints == [] and "start equals goal" in same.note
    un = g.propose(occ, (1, 1), (7, 7))
    assert un.waypoints == [] and "unreachable" in un.note
    sel = ClearanceFilter().select(occ, (1, 1), (7, 7), [(4, 4), (7, 7)])
    assert sel.ids == []
    assert sel.reasons[1] == "on a blocked cell" and sel.reasons[2] == "is the goal"


def test_input_validation():
    occ = bordered(10, 10)
    for bad in [((0, 0), (5, 5)), ((5, 5), (10, 5)), ((-1, 3), (5, 5)), ((5, 5), (2.5, 3))]:
        with pytest.raises(InputError):
            CoarseGuide().propose(occ, *bad)
        with pytest.raises(InputError):
            ClearanceFilter().select(occ, *bad, [])
    with pytest.raises(InputError):
        CoarseGuide().propose(np.zeros((0, 3), dtype=bool), (0, 0), (1, 0))
    with pytest.raises(InputError):
        CoarseGuide().propose(np.zeros((2, 2, 2), dtype=bool), (0, 0), (1, 0))
    with pytest.raises(InputError):
        CoarseGuide(block=0)
    with pytest.raises(InputError):
        CoarseGuide(diagonal="sometimes")
    with pytest.raises(InputError):
        ClearanceFilter(min_clearance=-1)


# -------------------------------------------------------- clearance filter ---


def test_clearance_measure():
    occ = bordered(11, 11)
    assert clearance_at(occ, (1, 5)) == 0.0  # next to the border wall
    assert clearance_at(occ, (5, 5)) == pytest.approx(4.0)
    assert clearance_at(occ, (0, 0)) == -1.0
    bare = np.zeros((5, 5), dtype=bool)  # map edge counts as a wall
    assert clearance_at(bare, (2, 2)) == pytest.approx(2.0)


def test_filter_rejects_near_wall_keeps_open_space():
    occ = bordered(30, 30)
    occ[10:20, 15] = True
    f = ClearanceFilter(min_clearance=2)
    r = f.select(occ, (3, 3), (26, 26), [(14, 12), (8, 24)])
    assert isinstance(r, Selection)
    assert r.ids == [2]
    assert r.reasons[1] == "clearance 0.0 < 2"
    assert r.clearances[2] >= 2


def test_filter_rejects_dead_end_pocket():
    occ = bordered(30, 30)
    # A U-shaped pocket opening to the north: walls x = 12 and x = 16 (y 12..20), floor y = 20.
    occ[12:21, 12] = True
    occ[12:21, 16] = True
    occ[20, 12:17] = True
    f = ClearanceFilter(min_clearance=1, dead_end_radius=6)
    pocket, open_pt = (14, 18), (6, 25)
    assert clearance_at(occ, pocket) >= 1
    r = f.select(occ, (3, 3), (26, 26), [pocket, open_pt])
    assert r.reasons[1].startswith("dead end"), r.reasons
    assert r.ids == [2]
    # With the goal inside the pocket, the pocket is where the query must go.
    f2 = ClearanceFilter(min_clearance=1, dead_end_radius=6, check_segments=False)
    assert f2.select(occ, (3, 3), (14, 15), [pocket]).ids == [1]
    assert f2.select(occ, (3, 3), (26, 26), [pocket]).ids == []
    # A corridor open at both ends is not a dead end.
    occ2 = bordered(30, 30)
    occ2[12, 5:25] = True
    occ2[16, 5:25] = True
    r3 = f.select(occ2, (2, 14), (27, 14), [(14, 14)])
    assert r3.ids == [1], r3.reasons


def test_filter_rejects_blocked_segment_to_previous_kept():
    occ = bordered(30, 30)
    occ[1:20, 15] = True  # wall from the top, open below y = 20
    f = ClearanceFilter(min_clearance=1, check_segments=True)
    # 1: fine; 2: behind the wall as seen from 1; 3: below the wall end, seen from 1.
    r = f.select(occ, (3, 3), (26, 3), [(7, 10), (22, 8), (15, 24)])
    assert r.ids == [1, 3]
    assert r.reasons[2] == "segment to previous blocked"
    # Without the segment rule, 2 is kept.
    r2 = ClearanceFilter(min_clearance=1, check_segments=False).select(occ, (3, 3), (26, 3), [(7, 10), (22, 8)])
    assert r2.ids == [1, 2]


def test_filter_odd_candidates():
    occ = bordered(20, 20)
    f = ClearanceFilter(min_clearance=1)
    r = f.select(occ, (3, 3), (16, 16), [(50, 3), "x", (3, 3), (8, 8), (8, 8), (0, 5)])
    assert r.ids == [4]
    assert "outside" in r.reasons[1] and "not an (x, y)" in r.reasons[2]
    assert r.reasons[3] == "is the start" and r.reasons[5] == "repeats the previous kept point"
    assert r.reasons[6] == "on a blocked cell"


# ------------------------------------------------------------ end to end ---


# Thresholds: the measured shares (perf/bench_offline_guides.py, see the
# module docstring of mmp_astar.guidance.offline.coarse) less a margin of about 0.1.
def test_mmp_with_offline_guides_beats_astar_on_dataset(dataset_path):
    scenes = mmp_astar.load_maps(str(dataset_path))
    maps = [(sc.occupancy, [(q.start, q.goal) for q in sc.queries]) for sc in scenes[::10]]
    share, ratio, ratio_g = run_pipeline(maps, CoarseGuide(), ClearanceFilter())
    print(
        f"dataset (10 maps x 10 queries): fewer-ops share {share:.3f}, median ops ratio "
        f"{ratio:.3f}, with guide work {ratio_g:.3f}"
    )
    assert share >= 0.75
    assert ratio < 0.8


def test_mmp_with_offline_guides_beats_astar_on_100x60_barrier_maps():
    maps = barrier_maps(100, 60, 10, 16, 10, seed=11)
    share, ratio, ratio_g = run_pipeline(maps, CoarseGuide(), ClearanceFilter())
    print(
        f"100x60 barrier maps (10 maps x 10 queries): fewer-ops share {share:.3f}, median "
        f"ops ratio {ratio:.3f}, with guide work {ratio_g:.3f}"
    )
    assert share >= 0.6
    assert ratio < 1.0


def test_route_table_gives_shortest_coarse_routes(dataset_path):
    """The per-map route table against networkx's Dijkstra on the same abstract graph."""
    import networkx as nx

    from mmp_astar.guidance.offline.coarse import _Abstraction

    sc = mmp_astar.load_maps(str(dataset_path))[3]
    ab = _Abstraction(sc.occupancy, 6, "always", 0, route_table=True)
    graph = nx.Graph()
    for u, vs in enumerate(ab.adj):
        for v in vs:
            graph.add_edge(u, v, weight=math.hypot(ab.rep[u][0] - ab.rep[v][0], ab.rep[u][1] - ab.rep[v][1]))
    lengths = dict(nx.all_pairs_dijkstra_path_length(graph))
    checked = 0
    for s in range(ab.n):
        for g in range(0, ab.n, 3):
            route, ops, _ = CoarseGuide._table_route(ab, s, g)
            if g not in lengths.get(s, {}):
                assert route is None
                continue
            assert route[0] == s and route[-1] == g and ops == len(route)
            assert all(b in ab.adj[a] for a, b in zip(route, route[1:]))
            got = sum(
                math.hypot(ab.rep[a][0] - ab.rep[b][0], ab.rep[a][1] - ab.rep[b][1]) for a, b in zip(route, route[1:])
            )
            assert got == pytest.approx(lengths[s][g])
            checked += 1
    assert checked > 500
    assert ab.build_operations > _Abstraction(sc.occupancy, 6, "always", 0, route_table=False).build_operations


def test_a_map_too_big_for_the_memory_is_refused_up_front():
    occ = np.zeros((300, 400), dtype=bool)
    # 120,000 cells x (18 + 200 / 6^2) bytes = 2.7 MiB needed; 1 MiB allowed.
    with pytest.raises(
        InputError,
        match=r"coarse guide: the block abstraction needs about 2\.7 MiB for this 400 x 300 map in blocks of 6 "
        r"\(24 bytes a cell\), more than the 1\.0 MiB available: use --llm none",
    ):
        CoarseGuide(memory_limit=1 << 20).propose(occ, (1, 1), (390, 290))
    assert CoarseGuide(memory_limit=8 << 20).propose(occ, (1, 1), (390, 290)).note


def test_route_table_is_built_once_per_map(dataset_path):
    sc = mmp_astar.load_maps(str(dataset_path))[5]
    q0, q1 = sc.queries[:2]
    guide = CoarseGuide(route_table=True)  # opt-in (the default builds none)
    first = guide.propose(sc, q0.start, q0.goal)
    second = guide.propose(sc, q1.start, q1.goal)
    plain = CoarseGuide().propose(sc, q1.start, q1.goal)
    assert first.guide_build_operations == second.guide_build_operations  # built once, with the abstraction
    assert second.guide_build_operations > plain.guide_build_operations + plain.stats["nodes"]
    assert (first.stats["abstraction_cached"], second.stats["abstraction_cached"]) == (0, 1)
    # Table routes are read, not searched: one operation per node of the route.
    assert second.stats["coarse_pops"] <= plain.stats["coarse_pops"]
