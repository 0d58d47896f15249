"""The corridor on a robot's inflated map (docs/design.md sections 5.8 and
14.4): the block abstraction is built over the map's obstacles plus the cells
the travel costs block (``Grid.block_abstraction(..., costs=)``), checked
against the independent oracle (tests/support/reference_coarse.py) run on those
cells; with it the corridor through a door the robot fits stays whole, so
the corridor method finds the path without falling back, at A*'s cost, where
the occupancy-only abstraction cut it. Real processes for ``mmp plan`` and
``mmp_plan``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mmp_astar
from mmp_astar import _core
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import Method, plan_query
from mmp_astar.robot import costed_scene

from reference_coarse import build
from reference_costs import dijkstra
from repo_paths import REPO
from run_helpers import mmp, mmp_plan_binary

RULES = ("always", "no-corner-cut", "never")


def robot_cells(occ, costs):
    """The cells the robot cannot enter: blocked, or costing inf."""
    return occ | ~np.isfinite(costs)


@pytest.mark.parametrize("seed", range(12))
def test_the_costed_abstraction_is_the_oracles_on_the_robots_cells(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(8, 40, size=2)
    occ = rng.random((h, w)) < rng.choice([0.03, 0.08, 0.15])
    costs = mmp_astar.inflate(occ, robot_radius=float(rng.choice([0.5, 1.0, 1.5])), inflation_radius=4.0)
    grid = _core.Grid(occ)
    cc = _core.CellCosts(grid, costs)
    for rule in RULES:
        block = int(rng.integers(1, 8))
        got = grid.block_abstraction(block, diagonal=rule, costs=cc)
        want = build(robot_cells(occ, costs), block, rule, 0)
        assert got.node_count == want["n"]
        np.testing.assert_array_equal(got.labels, want["label"])
        np.testing.assert_array_equal(got.edge_lo, want["lo"])
        np.testing.assert_array_equal(got.edge_hi, want["hi"])
        np.testing.assert_array_equal(got.portals, want["portal"])
        np.testing.assert_array_equal(got.reps, want["rep"])
        assert got.build_operations == want["build_operations"]
        assert got.matches(grid, cc) and (got.matches(grid) == bool(np.all(np.isfinite(costs[~occ]))))
        # Built outside the cache the same way.
        np.testing.assert_array_equal(_core.BlockAbstraction(grid, block, diagonal=rule, costs=cc).labels, got.labels)


def test_an_abstraction_with_costs_is_kept_apart_from_the_one_without():
    occ = np.zeros((20, 30), bool)
    occ[10, :] = True
    occ[10, 13:18] = False
    grid = _core.Grid(occ)
    cc = _core.CellCosts(grid, mmp_astar.inflate(occ, robot_radius=1.0, inflation_radius=3.0))
    plain = grid.block_abstraction(3)
    costed = grid.block_abstraction(3, costs=cc)
    assert costed is not plain and grid.abstractions_cached == 2
    assert grid.block_abstraction(3, costs=cc) is costed and grid.block_abstraction(3) is plain
    other = _core.CellCosts(grid, mmp_astar.inflate(occ, robot_radius=1.5, inflation_radius=3.0))
    assert grid.block_abstraction(3, costs=other) is not costed and grid.abstractions_cached == 3
    assert grid.release_block_abstraction(costed) and grid.abstractions_cached == 2
    assert grid.block_abstraction(3, costs=cc) is not costed  # built again
    assert plain.cells_labelled - costed.cells_labelled == int(np.count_nonzero(~occ & ~np.isfinite(cc.values)))
    with pytest.raises(mmp_astar.InputError, match="costs are 4 x 4, the map 30 x 20"):
        _core.BlockAbstraction(grid, 3, costs=_core.CellCosts(_core.Grid(np.zeros((4, 4), bool)), np.ones((4, 4))))


def door_map():
    """Two rooms, a wall between them with two doors: a narrow one (2 cells)
    on the straight way, which the map leaves open but a robot of radius 1.5
    cannot pass, and a wide one (7 cells) further round, whose middle it
    fits. The wall's cells and both doors' jambs are its inflated zone."""
    occ = np.zeros((24, 48), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[:, 24] = True
    occ[3:10, 24] = False  # the wide door
    occ[17:19, 24] = False  # the narrow one
    costs = mmp_astar.inflate(occ, robot_radius=1.5, inflation_radius=4.0, cost_scaling_factor=0.5)
    return occ, costs


@pytest.mark.parametrize("rule", RULES)
def test_the_corridor_through_a_door_stays_whole_for_the_robot(rule):
    occ, costs = door_map()
    scene = costed_scene(mmp_astar.Scene.from_array(occ), costs)
    start, goal = (4, 20), (44, 20)
    want = dijkstra(occ, costs, start, goal, rule)
    assert np.isfinite(want)
    guide = CoarseGuide(diagonal=rule)
    corridor = Method("corridor:1/ring1/block3", "corridor", weight=1.0, ring=1, block=3)
    astar = Method("astar", "astar")
    a, c = plan_query(scene, start, goal, [astar, corridor], (guide, None), {"diagonal": rule}, native_corridor=True)
    assert a.search.cost == pytest.approx(want, rel=1e-9)
    assert c.search.found and not c.search.corridor_fallback and c.fallbacks == []
    assert c.search.cost == pytest.approx(want, rel=1e-9)  # weight 1 in a corridor that holds the best path
    assert c.search.operations < a.search.operations
    # The occupancy-only abstraction's route takes the narrow door, which the
    # robot cannot pass: its corridor is cut and the search falls back.
    cut = guide.corridor(scene, start, goal, ring=1, block=3)
    r = mmp_astar.search(scene, start, goal, corridor=cut.search_option, diagonal=rule, mode="reference")
    assert r.found and r.corridor_fallback and r.operations > a.search.operations


def test_a_corridor_start_the_costs_block_is_refused_in_the_searchs_words():
    occ, costs = door_map()
    grid = _core.Grid(occ)
    cc = _core.CellCosts(grid, costs)
    with pytest.raises(mmp_astar.InputError, match=r"^start \(1, 1\) costs inf \(blocked\)$"):
        CoarseGuide().corridor(grid, (1, 1), (44, 4), ring=1, block=6, costs=cc)


ROOMS_QUERY = ["--map", "examples/rooms.yaml", "--start", "5,50", "--goal", "70,15", "--robot-radius", "0.08"]


def test_mmp_plan_and_mmp_plan_binary_keep_the_rooms_corridor_whole():
    """rooms.yaml's doors for a robot of 0.08 m: the corridor of 3 rings of
    6-cell blocks holds A*'s path, searched without falling back, in both programs."""
    args = [a if not a.startswith("examples/") else str(REPO / a) for a in ROOMS_QUERY]
    astar = json.loads(mmp("plan", *args, "--method", "astar", "--json").stdout)
    proc = mmp("plan", *args, "--method", "corridor:1/ring3/block6", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["found"] and doc["corridor_fallback"] is False and doc["fallbacks"] == []
    assert doc["cost"] == pytest.approx(astar["cost"], rel=1e-12) and doc["operations"] < astar["operations"]
    import subprocess

    binary = mmp_plan_binary()
    out = subprocess.run(
        [binary, *args, "--corridor", "--ring", "3", "--block", "6", "--mode", "reference"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    native = json.loads(out.stdout)
    assert native["corridor_fallback"] is False
    assert native["cost"] == pytest.approx(doc["cost"], rel=1e-12) and native["operations"] == doc["operations"]
