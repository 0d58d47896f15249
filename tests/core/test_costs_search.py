"""Per-cell travel costs in the search (docs/design.md section 5.9): a move
costs its step length times the cost of the cell it enters, inf blocks a
cell, the heuristics are scaled by the least cost.

The optimal costs come from a plain Dijkstra (heapq, the same convention,
tests/support/reference_costs.py), the reference-mode counts from
tests/support/reference_search.py; both share no code with the core.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

import mmp_astar
from mmp_astar import InputError, Searcher, search, search_batch

from reference_costs import dijkstra, path_cost
from reference_search import reference_search

RULES = ("always", "no-corner-cut", "never")


def random_case(rng: random.Random):
    """(occupancy, float32 costs, start, goal): blocked cells, a few free
    cells costing inf, costs of several kinds (continuous, integer ties,
    least above 1); blocked cells carry inf, 0 or NaN (all read as blocked)."""
    w, h = rng.randint(3, 24), rng.randint(3, 24)
    nrng = np.random.default_rng(rng.randrange(2**32))
    occ = nrng.random((h, w)) < rng.choice([0.0, 0.1, 0.25, 0.35])
    kind = rng.choice(["uniform", "integers", "high", "sparse"])
    if kind == "uniform":
        costs = 1 + 9 * nrng.random((h, w))
    elif kind == "integers":
        costs = nrng.integers(1, 4, (h, w)).astype(float)
    elif kind == "high":
        costs = 2.5 + 20 * nrng.random((h, w))
    else:
        costs = np.where(nrng.random((h, w)) < 0.2, 50.0, 1.0)
    costs = costs.astype(np.float32)
    costs[(nrng.random((h, w)) < 0.05) & ~occ] = np.inf
    costs[occ] = nrng.choice(np.array([np.inf, 0.0, np.nan], np.float32), int(occ.sum()))
    free = [(x, y) for y in range(h) for x in range(w) if not occ[y, x] and np.isfinite(costs[y, x])]
    if len(free) < 2:
        occ[:] = False
        costs = np.ones((h, w), np.float32)
        free = [(x, y) for y in range(h) for x in range(w)]
    start, goal = rng.sample(free, 2)
    return occ, costs, start, goal


CASES = 500


def test_astar_cost_is_dijkstra_on_random_cost_grids():
    """On 500 random cost grids, A* in both modes under every move rule and
    an admissible heuristic gives Dijkstra's cost, along a legal path whose
    summed cost is result.cost; weighted A* stays within w times it."""
    rng = random.Random(20261225)
    compared = weighted = unreachable = 0
    for _ in range(CASES):
        occ, costs, start, goal = random_case(rng)
        rule = rng.choice(RULES)
        optimal = dijkstra(occ, costs, start, goal, rule)
        heuristics = ["euclidean", "octile"] + (["manhattan"] if rule == "never" else [])
        for mode in ("reference", "fast"):
            r = search(occ, start, goal, costs=costs, diagonal=rule, mode=mode, heuristic=rng.choice(heuristics))
            assert r.found == math.isfinite(optimal), (start, goal, rule, mode)
            if not r.found:
                unreachable += 1
                continue
            assert r.path[0] == start and r.path[-1] == goal
            assert r.cost == pytest.approx(path_cost(occ, costs, rule, r.path), rel=1e-12)
            assert r.cost == pytest.approx(optimal, rel=1e-9), (start, goal, rule, mode)
            assert r.length == pytest.approx(sum(math.dist(a, b) for a, b in zip(r.path, r.path[1:])), rel=1e-12)
            compared += 1
            w = rng.choice([1.5, 2.0, 4.0])
            rw = search(occ, start, goal, costs=costs, diagonal=rule, mode=mode, weight=w)
            assert rw.found and optimal - 1e-9 <= rw.cost <= w * optimal * (1 + 1e-9)
            weighted += 1
    assert compared > 600 and weighted == compared and unreachable < compared / 4, (compared, unreachable)


def test_reference_counts_with_costs_match_the_independent_search():
    """Reference mode with costs (waypoints, alpha 0.7 and 1, both diagonal
    rules): operations, storage, path and switches as the independent
    reference search given the same costs."""
    rng = random.Random(7)
    compared = 0
    for _ in range(150):
        occ, costs, start, goal = random_case(rng)
        h, w = occ.shape
        occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True  # the reference assumes a closed border
        costs[occ] = np.inf
        free = [(x, y) for y in range(h) for x in range(w) if not occ[y, x] and np.isfinite(costs[y, x])]
        if len(free) < 2:
            continue
        start, goal = rng.sample(free, 2)
        blocked = {(x, y) for y in range(h) for x in range(w) if occ[y, x] or not np.isfinite(costs[y, x])}
        cell_costs = {(x, y): float(costs[y, x]) for y in range(h) for x in range(w) if (x, y) not in blocked}
        rule = rng.choice(["always", "no-corner-cut"])
        wps = [(rng.randrange(w), rng.randrange(h)) for _ in range(rng.randint(0, 3))]
        alpha = rng.choice([1.0, 0.7])
        ref = reference_search(blocked, start, goal, wps, alpha, diagonal=rule, costs=cell_costs)
        got = search(occ, start, goal, waypoints=wps, alpha=alpha, diagonal=rule, mode="reference", costs=costs)
        assert (got.found, got.operations, got.storage, got.path) == (
            ref["found"],
            ref["operations"],
            ref["storage"],
            ref["path"],
        ), (start, goal, wps, rule)
        assert [(s.operation, s.expanded, s.reached) for s in got.switches] == ref["switches"]
        compared += 1
    assert compared > 100


def test_unit_costs_change_no_count():
    """costs all 1 (the costed loop) give every count, path and length of the
    search without costs (the unit loop), in both modes, every rule, with
    and without waypoints; cost == length. Uniform costs of 4 (a power of
    two: the scaled heuristic is exact) give the same counts too, cost 4 x
    length: the heuristic is scaled by the least cost."""
    rng = random.Random(3)
    for _ in range(150):
        occ, _, start, goal = random_case(rng)
        occ[start[1], start[0]] = occ[goal[1], goal[0]] = False
        h, w = occ.shape
        wps = [(rng.randrange(w), rng.randrange(h)) for _ in range(rng.randint(0, 3))] or None
        for rule in RULES:
            for mode in ("reference", "fast"):
                kw = dict(diagonal=rule, mode=mode, waypoints=wps, record_sets=True)
                plain = search(occ, start, goal, **kw)
                assert plain.cost == plain.length
                for c in (1.0, 4.0):
                    r = search(occ, start, goal, costs=np.full(occ.shape, c, np.float32), **kw)
                    for name in ("found", "operations", "storage", "expansions", "peak_open", "target_switches"):
                        assert getattr(r, name) == getattr(plain, name), (name, c, rule, mode)
                    assert (r.path, r.length, r.closed_cells, r.open_cells) == (
                        plain.path,
                        plain.length,
                        plain.closed_cells,
                        plain.open_cells,
                    )
                    assert r.cost == c * plain.length


def test_reference_counts_on_unit_costs_match_the_independent_search():
    """The costed loop with every cost 1 gives the reference search's counts."""
    rng = random.Random(11)
    for _ in range(100):
        occ, _, _, _ = random_case(rng)
        h, w = occ.shape
        occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
        free = [(x, y) for y in range(h) for x in range(w) if not occ[y, x]]
        if len(free) < 2:
            continue
        start, goal = rng.sample(free, 2)
        blocked = {(x, y) for y in range(h) for x in range(w) if occ[y, x]}
        wps = rng.sample(free, min(len(free), rng.randint(0, 3)))
        ref = reference_search(blocked, start, goal, wps, 0.7)
        got = search(occ, start, goal, waypoints=wps, alpha=0.7, mode="reference", costs=np.ones(occ.shape))
        assert (got.operations, got.storage, got.path, got.length) == (
            ref["operations"],
            ref["storage"],
            ref["path"],
            ref["length"],
        )


def test_entry_points_agree_with_costs():
    """search, Searcher (costs given once, or per call), search_batch and a
    Grid carrying its costs give the same result, field by field."""
    rng = random.Random(5)
    for _ in range(40):
        occ, costs, start, goal = random_case(rng)
        queries = [(start, goal), (goal, start)]
        one = [search(occ, s, g, costs=costs) for s, g in queries]
        grid = mmp_astar.Grid(occ, costs=costs)
        others = [
            [Searcher(occ, costs=costs).search(s, g) for s, g in queries],
            [Searcher(occ).search(s, g, costs=costs) for s, g in queries],
            search_batch(occ, queries, costs=costs, threads=2),
            [search(grid, s, g) for s, g in queries],
            search_batch(grid, queries, threads=2),
        ]
        for got in others:
            for a, b in zip(one, got):
                assert (a.found, a.path, a.cost, a.operations, a.storage) == (
                    b.found,
                    b.path,
                    b.cost,
                    b.operations,
                    b.storage,
                )


def test_inflate_output_is_costs_as_it_is():
    """inflate's float32 output (inf inside the robot's radius) goes straight
    into costs: inf cells are blocked, the cost is Dijkstra's, and the path
    keeps its distance from the obstacle."""
    occ = np.zeros((30, 40), bool)
    occ[5:25, 20] = True
    costs = mmp_astar.inflate(occ, robot_radius=2, inflation_radius=6, cost_scaling_factor=0.5)
    assert costs.dtype == np.float32 and np.isinf(costs).sum() > occ.sum()
    r = search(occ, (5, 15), (35, 15), costs=costs)
    assert r.found
    dist = mmp_astar.distance_transform(occ)
    assert min(dist[y, x] for x, y in r.path) > 2
    assert r.cost == pytest.approx(dijkstra(occ, costs, (5, 15), (35, 15), "always"), rel=1e-9)
    assert r.cost > r.length
    with pytest.raises(InputError, match=r"start \(20, 3\) costs inf"):
        search(occ, (20, 3), (35, 15), costs=costs)


@pytest.mark.parametrize(
    ("costs", "match"),
    [
        (lambda s: np.full(s, np.nan), r"costs: cell \(0, 0\) costs NaN"),
        (lambda s: np.full(s, 0.5), r"costs: cell \(0, 0\) costs 0\.5: a free cell costs a number >= 1"),
        (lambda s: np.full(s, -np.inf), r"costs: cell \(0, 0\) costs -inf"),
        (lambda s: np.ones((s[0] + 1, s[1])), r"costs are 6 x 5 \(width x height\), the map is 6 x 4"),
        (lambda s: np.ones(s[0]), r"costs must be a 2-D number array"),
        (lambda s: np.full(s, "a"), r"costs must be a 2-D number array .* got a 2-D <U1 array"),
        (lambda s: np.ones(s, bool), r"costs must be a 2-D number array .* got a 2-D bool array"),
        (lambda s: np.full(s, 1e39), r"costs: cell \(0, 0\) costs .* beyond float32"),
        (lambda s: [[1, 2], [3]], r"costs must be a 2-D number array"),
    ],
)
def test_bad_costs_are_one_line_input_errors(costs, match):
    occ = np.zeros((4, 6), bool)
    value = costs(occ.shape)
    for call in (
        lambda: search(occ, (0, 0), (5, 3), costs=value),
        lambda: Searcher(occ, costs=value),
        lambda: search_batch(occ, [((0, 0), (5, 3))], costs=value),
        lambda: mmp_astar.Grid(occ, costs=value),
    ):
        with pytest.raises(InputError, match=match) as info:
            call()
        assert "\n" not in str(info.value)


def test_bad_values_on_blocked_cells_are_blocked():
    """A blocked cell's cost is ignored when it is not >= 1 (NaN, 0: tcod's
    obstacle mark), and counts toward the least cost when it is."""
    occ = np.zeros((3, 5), bool)
    occ[:2, 2] = True
    costs = np.full(occ.shape, 2.0)
    costs[:2, 2] = [np.nan, 0.0]
    r = search(occ, (0, 0), (4, 0), costs=costs, diagonal="never")
    assert r.found and r.cost == 2.0 * 8  # down 2, across 4, up 2
    assert mmp_astar.CellCosts(mmp_astar.Grid(occ), costs).least == 2.0


def test_compat_refuses_costs():
    occ = np.zeros((8, 8), bool)
    with pytest.raises(InputError, match="compat llm-astar takes no costs"):
        search(occ, (1, 1), (6, 6), waypoints=[], compat="llm-astar", costs=np.ones((8, 8)))
    grid = mmp_astar.Grid(occ, costs=np.ones((8, 8)))
    with pytest.raises(InputError, match="compat llm-astar takes no costs"):
        search(grid, (1, 1), (6, 6), waypoints=[(3, 3)], compat="llm-astar")
    with pytest.raises(InputError, match="compat llm-astar takes no costs"):
        mmp_astar._core.search_grid(grid, (1, 1), (6, 6), [(3, 3)], compat="llm-astar")


def test_costs_with_a_corridor_and_bounds():
    """A corridor of every block is the full search (cost optimal); a
    corridor missing the cheap side costs more, never less; bounds stop a
    costed search as any other."""
    occ = np.zeros((20, 20), bool)
    costs = np.ones((20, 20), np.float32)
    costs[:, 10] = 9.0
    costs[19, 10] = 1.0
    labels = np.zeros((20, 20), np.int64)
    labels[15:, :] = 1
    full = search(occ, (0, 0), (19, 0), costs=costs, corridor=(labels, [0, 1]))
    assert full.cost == pytest.approx(dijkstra(occ, costs, (0, 0), (19, 0), "always"), rel=1e-12)
    narrow = search(occ, (0, 0), (19, 0), costs=costs, corridor=(labels, [0]))
    assert narrow.found and narrow.cost >= full.cost - 1e-9
    stopped = search(occ, (0, 0), (19, 19), costs=costs, max_operations=5)
    assert (stopped.found, stopped.stopped, stopped.operations) == (False, "operations", 5)
