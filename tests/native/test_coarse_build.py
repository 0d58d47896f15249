"""The coarse guide's build: the oracle (tests/support/reference_coarse.py) function
by function on hand-built grids (components, abstract edges and portals,
representatives), the route table, and the core's build
(``_core.BlockAbstraction``, cpp/src/block_abstraction.cpp) equal to the
oracle on a few hundred generated maps, and the Grid's cache of it."""

import threading

import numpy as np
import pytest

import mmp_astar
from mmp_astar import _core
from mmp_astar.errors import InputError
from mmp_astar.guidance.offline.coarse import CoarseGuide, all_pairs_routes
from mmp_astar.search import DIAGONALS

from reference_coarse import abstract_edges, build, label_components, representatives
from reference_coarse import chebyshev_gap as _chebyshev_gap


def grid(rows):
    """'#' blocked, '.' free; rows top (y 0) to bottom."""
    return np.array([[c == "#" for c in r] for r in rows], dtype=bool)


def test_components_split_by_a_wall_inside_a_block():
    # Two 3 x 3 blocks; the left one is cut by the wall at x 1, the right one is whole.
    occ = grid([".#....", ".#....", ".#...."])
    label, n, rounds = label_components(occ, 3, "always")
    assert n == 3  # numbered in the order of each component's first cell
    assert (label[:, 0] == 0).all() and (label[:, 1] == -1).all()
    assert (label[:, 2] == 1).all() and (label[:, 3:] == 2).all()
    assert rounds >= 1


def test_diagonal_rule_decides_whether_corner_touching_cells_join():
    occ = grid([".#", "#."])
    for diagonal, expected in (("always", 1), ("no-corner-cut", 2), ("never", 2)):
        label, n, _ = label_components(occ, 2, diagonal)
        assert n == expected, diagonal
        assert (label[occ] == -1).all()


def test_edges_and_portals_follow_legal_moves_only():
    # Two 3 x 3 blocks side by side; the wall at x 2 is open only at y 1, so
    # the one crossing is (2, 1) -> (3, 1); the most open one wins.
    occ = grid(["..#...", "......", "..#..."])
    label, n, _ = label_components(occ, 3, "always")
    assert n == 2
    gap = _chebyshev_gap(occ, 1)
    lo, hi, portal = abstract_edges(occ, label, n, 3, "always", gap)
    assert lo.tolist() == [0] and hi.tolist() == [1]
    assert portal.tolist() == [[2, 1, 3, 1]]
    # Closed wall: no edge.
    occ[1, 2] = True
    label, n, _ = label_components(occ, 3, "always")
    lo, hi, portal = abstract_edges(occ, label, n, 3, "always", _chebyshev_gap(occ, 1))
    assert lo.size == hi.size == 0 and portal.shape == (0, 4)


def test_diagonal_crossing_is_an_edge_unless_corners_are_cut():
    occ = grid([".#", "#."])
    for diagonal, edges in (("no-corner-cut", 0), ("never", 0)):
        label, n, _ = label_components(occ, 1, diagonal)
        lo, _, _ = abstract_edges(occ, label, n, 1, diagonal, _chebyshev_gap(occ, 1))
        assert lo.size == edges, diagonal
    label, n, _ = label_components(occ, 1, "always")
    lo, hi, portal = abstract_edges(occ, label, n, 1, "always", _chebyshev_gap(occ, 1))
    assert (lo.tolist(), hi.tolist(), portal.tolist()) == ([0], [1], [[0, 0, 1, 1]])


def test_representative_is_the_free_cell_nearest_the_centroid():
    occ = grid([".....", ".....", "....."])
    label, n, _ = label_components(occ, 5, "always")
    assert n == 1
    rep = representatives(occ, label, n, 5, _chebyshev_gap(occ, 1), 0)
    assert rep.tolist() == [[2, 1]]
    # Centroid on a blocked cell: the nearest free cell, ties by smaller y then x.
    occ = grid(["...", ".#.", "..."])
    label, n, _ = label_components(occ, 3, "always")
    rep = representatives(occ, label, n, 3, _chebyshev_gap(occ, 1), 0)
    assert rep.tolist() == [[1, 0]]


def test_route_table_steps_toward_each_goal():
    # A path graph 0 - 1 - 2 and an isolated node 3.
    rep = [(0, 0), (3, 0), (6, 0), (9, 9)]
    adj = [[1], [0, 2], [1], []]
    toward, pops = all_pairs_routes(4, rep, adj)
    assert toward[2].tolist() == [1, 2, 2, -1]
    assert toward[0].tolist() == [0, 0, 1, -1]
    assert toward[3].tolist() == [-1, -1, -1, 3]
    assert pops > 0


# ------------------------------------------------- core == oracle ---


def _maze(rng, h, w):
    """Walls on even rows and columns, cells opened by a random walk (corridors one cell wide)."""
    occ = np.ones((h, w), dtype=bool)
    occ[1::2, 1::2] = False
    for y in range(1, h, 2):
        for x in range(1, w, 2):
            if rng.random() < 0.5 and x + 2 < w:
                occ[y, x + 1] = False
            elif y + 2 < h:
                occ[y + 1, x] = False
    return occ


def _walls_with_gaps(rng, h, w):
    """Straight walls with one-cell gaps, some at block borders."""
    occ = np.zeros((h, w), dtype=bool)
    for _ in range(int(rng.integers(1, 6))):
        if rng.random() < 0.5:
            x = int(rng.integers(0, w))
            occ[:, x] = True
            occ[int(rng.integers(0, h)), x] = False
        else:
            y = int(rng.integers(0, h))
            occ[y, :] = True
            occ[y, int(rng.integers(0, w))] = False
    return occ


def _corners(rng, h, w):
    """A checkerboard-ish field: many cells touching only at corners."""
    yy, xx = np.mgrid[0:h, 0:w]
    occ = (yy + xx) % 2 == 0
    return occ ^ (rng.random((h, w)) < 0.15)


def _maps(count):
    rng = np.random.default_rng(20261216)
    kinds = ("random", "maze", "walls", "corners")
    for i in range(count):
        h, w = (int(v) for v in rng.integers(1, 70, size=2))
        kind = kinds[i % len(kinds)]
        if kind == "random":
            occ = rng.random((h, w)) < rng.choice([0.0, 0.1, 0.3, 0.5, 0.8, 1.0])
        elif kind == "maze":
            occ = _maze(rng, h, w)
        elif kind == "walls":
            occ = _walls_with_gaps(rng, h, w)
        else:
            occ = _corners(rng, h, w)
        block = int(rng.choice([1, 2, 3, 5, 6, 7, 8, 16, 32, 100]))
        rep_clearance = int(rng.choice([0, 0, 1, 2, 3]))
        yield i, kind, occ, block, DIAGONALS[i % len(DIAGONALS)], rep_clearance


def _assert_same(core, ref, what):
    assert core.node_count == ref["n"], what
    assert np.array_equal(core.labels, ref["label"]), what
    assert np.array_equal(core.gap, ref["gap"]), what
    assert np.array_equal(core.edge_lo, ref["lo"]) and np.array_equal(core.edge_hi, ref["hi"]), what
    assert np.array_equal(core.portals, ref["portal"].reshape(-1, 4)), what
    assert np.array_equal(core.reps, ref["rep"].reshape(-1, 2)), what
    assert core.cells_labelled == ref["cells_labelled"], what
    assert core.edge_count == ref["lo"].size, what
    assert core.build_operations == ref["build_operations"], what
    # CSR: each node's neighbours, ascending, from the oracle's edge list.
    nbrs = [[] for _ in range(ref["n"])]
    for u, v in zip(ref["lo"].tolist(), ref["hi"].tolist()):
        nbrs[u].append(v)
        nbrs[v].append(u)
    assert [core.neighbours(u) for u in range(ref["n"])] == [sorted(x) for x in nbrs], what


def test_core_build_equals_the_oracle_on_generated_maps():
    kinds = set()
    for i, kind, occ, block, diagonal, rc in _maps(320):
        core = _core.BlockAbstraction(_core.Grid(occ), block, diagonal=diagonal, rep_clearance=rc)
        ref = build(occ, block, diagonal, rc)
        _assert_same(core, ref, (i, kind, occ.shape, block, diagonal, rc))
        kinds.add((kind, diagonal))
    assert len(kinds) == 4 * len(DIAGONALS)


def test_core_build_equals_the_oracle_on_a_map_of_several_strips():
    # 300 x 260 at block 4: the oracle labels it in strips of 252 rows (~64k
    # cells), so a strip border and the block rows around it are covered.
    rng = np.random.default_rng(7)
    occ = rng.random((300, 260)) < 0.3
    for diagonal in DIAGONALS:
        core = _core.BlockAbstraction(_core.Grid(occ), 4, diagonal=diagonal, rep_clearance=1)
        _assert_same(core, build(occ, 4, diagonal, 1), diagonal)


def test_portal_and_representative_tie_breaks_by_hand():
    # One open 4 x 2 map, blocks of 2: nodes 0 (x 0..1) and 1 (x 2..3).
    # Crossings (1, y) -> (2, y) for y 0, 1 (and the diagonals under 'always'):
    # gaps all 0 with rep_clearance 0, midpoint offsets equal for the two
    # straight ones; the smaller y_hi wins.
    occ = np.zeros((2, 4), dtype=bool)
    a = _core.BlockAbstraction(_core.Grid(occ), 2, diagonal="never")
    assert a.portal(0, 1) == ((1, 0), (2, 0))
    # Representatives: the centroid (0.5, 0.5) is equidistant from all four
    # cells of a block: smaller y, then smaller x.
    assert a.reps.tolist() == [[0, 0], [2, 0]]
    with pytest.raises(KeyError):
        a.portal(1, 0)


def test_bad_parameters_are_input_errors():
    g = _core.Grid(np.zeros((3, 3), dtype=bool))
    for kwargs in ({"block": 0}, {"block": -5}, {"block": 2, "rep_clearance": -1}, {"block": 2, "rep_clearance": 101}):
        with pytest.raises(InputError):
            g.block_abstraction(**kwargs)
    with pytest.raises(InputError):
        g.block_abstraction(2, diagonal="sideways")
    with pytest.raises(InputError):
        g.block_abstraction(2).neighbours(5)
    assert g.abstractions_cached == 1  # only the good one


# --------------------------------------------------------- the cache ---


def test_grid_builds_each_abstraction_once_and_rebuilds_after_a_write():
    occ = np.zeros((20, 20), dtype=bool)
    occ[:, 12] = True
    g = _core.Grid(occ)
    a = g.block_abstraction(5)
    assert g.block_abstraction(5) is a  # shared, not built again
    b = g.block_abstraction(5, diagonal="never")
    assert b is not a and g.abstractions_cached == 2
    assert a.node_count == 20  # 16 blocks; the wall at x 12 splits the 4 of x 10..14 in two
    view = g.occupancy_view()
    view[:, 12] = False  # the wall gone, written in place
    c = g.block_abstraction(5)
    assert c is not a and c.node_count == 16 and c.matches(g) and not a.matches(g)
    # The old one is still whole for whoever holds it.
    assert a.node_count == 20 and a.labels[0, 12] == -1


def test_threads_sharing_a_grid_get_one_build():
    rng = np.random.default_rng(5)
    g = _core.Grid(rng.random((400, 400)) < 0.2)
    got = []
    barrier = threading.Barrier(6)

    def work():
        barrier.wait()
        got.append(g.block_abstraction(6, rep_clearance=1))

    threads = [threading.Thread(target=work) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 6 and all(x is got[0] for x in got)
    assert g.abstractions_cached == 1


def test_guides_on_one_grid_share_its_abstraction():
    rng = np.random.default_rng(11)
    occ = rng.random((60, 60)) < 0.2
    occ[0, 0] = occ[59, 59] = False
    g = _core.Grid(occ)
    one, two = CoarseGuide(block=6), CoarseGuide(block=6, max_waypoints=2)
    p1 = one.propose(g, (0, 0), (59, 59))
    p2 = two.propose(g, (0, 0), (59, 59))
    assert g.abstractions_cached == 1
    assert one._cache and two._cache
    (a1,), (a2,) = one._cache.values(), two._cache.values()
    assert a1.core is a2.core
    assert p1.guide_build_operations == p2.guide_build_operations == build(occ, 6, "always", 0)["build_operations"]
    # The corridor's labels are the abstraction's own, not a copy.
    c = one.corridor(g, (0, 0), (59, 59))
    assert c.labels is a1.core.block_labels
    assert np.array_equal(c.label_array, build(occ, 6, "always", 0)["label"])


def test_a_guide_lets_the_grid_go_of_what_it_evicts():
    # Two maps in a guide of cache_size 1: the first map's abstraction leaves
    # its Grid when the second one evicts it (the bench keeps every map's Grid).
    occ = np.zeros((30, 30), dtype=bool)
    g1, g2 = _core.Grid(occ), _core.Grid(occ)
    g2.occupancy_view()[5, 5] = True
    guide = CoarseGuide(block=6, cache_size=1)
    guide.propose(g1, (0, 0), (29, 29))
    assert g1.abstractions_cached == 1
    guide.propose(g2, (0, 0), (29, 29))
    assert g1.abstractions_cached == 0 and g2.abstractions_cached == 1
    # cache_size 0: nothing kept by the guide, nor by the grid.
    g3 = _core.Grid(occ)
    CoarseGuide(block=6, cache_size=0).propose(g3, (0, 0), (29, 29))
    assert g3.abstractions_cached == 0
    # Another holder keeps its own: releasing is not freeing.
    a = g3.block_abstraction(6)
    assert g3.release_block_abstraction(a) and not g3.release_block_abstraction(a)
    assert a.node_count == 25 and g3.abstractions_cached == 0


def test_the_grid_counts_its_writes_and_knows_its_open_views():
    g = _core.Grid(np.zeros((6, 6), dtype=bool))
    v0 = g.cells_version
    assert v0 is not None and g.cells_version == v0  # reading is no write
    other = _core.Grid(np.zeros((6, 6), dtype=bool))
    assert other.cells_version[0] != v0[0]  # another grid of the same cells: another map
    ro = g.occupancy_view(writeable=False)
    assert g.cells_version == v0 and not ro.flags.writeable
    with pytest.raises(ValueError):
        ro.flags.writeable = True  # read-only for good: no write can go unseen through it
    view = g.occupancy_view()
    assert g.cells_version is None  # a writer is open: only the cells can say what changed
    part = view[2:4]
    del view
    assert g.cells_version is None  # a slice keeps the view open
    part[0, 0] = True
    del part
    v1 = g.cells_version
    assert v1 is not None and v1[0] == v0[0] and v1 != v0
    assert g.blocked(0, 2)


def test_a_guide_on_a_grid_follows_writes_made_in_place():
    # The guide knows a Grid by its identity and write count (no digest of the
    # cells per query): a write through a view, closed or still open, is seen.
    occ = np.zeros((12, 12), dtype=bool)
    g = _core.Grid(occ)
    guide = CoarseGuide(block=3)
    before = guide.corridor(g, (0, 0), (11, 0), 0)
    assert guide.corridor(g, (0, 0), (11, 0), 0).allowed == before.allowed
    assert len(guide._cache) == 1  # the second query reused the map's abstraction
    view = g.occupancy_view()
    view[0:11, 6] = True  # a wall with its gap at the bottom row
    after = guide.corridor(g, (0, 0), (11, 0), 0)  # the view still open
    assert after.route_nodes > before.route_nodes
    assert after.label_array[0, 6] == -1 and before.label_array[0, 6] >= 0
    del view
    closed = guide.corridor(g, (0, 0), (11, 0), 0)
    assert closed.allowed == after.allowed and closed.label_array[0, 6] == -1
    p = guide.propose(g, (0, 0), (11, 0))
    assert p.waypoints and max(y for _, y in p.waypoints) >= 9  # around the wall, through its gap


def test_a_map_given_as_a_grid_or_scene_is_known_by_its_grid_not_a_digest():
    occ = np.zeros((12, 12), dtype=bool)
    occ[3:9, 5] = True
    guide = CoarseGuide(block=3)
    g = _core.Grid(occ)
    scene = mmp_astar.Scene.from_array(occ)
    guide.corridor(g, (0, 0), (11, 11), 0)
    guide.corridor(scene, (0, 0), (11, 11), 0)
    guide.corridor(occ, (0, 0), (11, 11), 0)  # a bare array: the caller may write it unseen
    kinds = [key[0] for key in guide._cache.entries]
    assert kinds == ["grid", "grid", "cells"]
    assert [key[1] for key in guide._cache.entries][:2] == [g.cells_version, scene.grid.cells_version]
    # A query on an unchanged map adds nothing; a checked bad start still says what is wrong.
    guide.corridor(scene, (0, 0), (11, 11), 0)
    assert len(guide._cache) == 3
    with pytest.raises(InputError, match=r"start \(5, 4\) is on a blocked cell"):
        guide.corridor(scene, (5, 4), (11, 11), 0)
    with pytest.raises(InputError, match=r"goal \(12, 0\) is outside the 12 x 12 map"):
        guide.corridor(g, (0, 0), (12, 0), 0)
