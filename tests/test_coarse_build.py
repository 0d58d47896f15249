"""The coarse guide's build, function by function, on hand-built grids:
components, abstract edges and portals, representatives, the route table."""

import numpy as np

from mmp_astar.guidance.offline.coarse import (
    _Adjacency,
    _Points,
    abstract_edges,
    all_pairs_routes,
    label_components,
    representatives,
)
from mmp_astar.guidance.offline.grid import _chebyshev_gap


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
    rep = _Points(np.array([[0, 0], [3, 0], [6, 0], [9, 9]], dtype=np.int32))
    adj = _Adjacency(4, np.array([0, 1]), np.array([1, 2]))
    toward, pops = all_pairs_routes(4, rep, adj)
    assert toward[2].tolist() == [1, 2, 2, -1]
    assert toward[0].tolist() == [0, 0, 1, -1]
    assert toward[3].tolist() == [-1, -1, -1, 3]
    assert pops > 0
