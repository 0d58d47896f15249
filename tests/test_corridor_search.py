"""The block corridor in one native call (``corridor=CorridorSpec(...)``,
docs/design.md section 5.8) against the two calls it replaces: the coarse
guide's ``corridor`` and a ``corridor=(labels, allowed)`` search. Every count
must be the same, query by query, on the published LLM-A* set and on random
maps under every move rule (unreachable goals included)."""

from pathlib import Path

import numpy as np
import pytest

import mmp_astar
from mmp_astar import CorridorSearchResult, CorridorSpec, InputError, Searcher, search, search_batch
from mmp_astar.bench.datasets import dataset_diagonal, load_dataset
from mmp_astar.bench.methods import parse_methods
from mmp_astar.bench.query import item_rows
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import plan_query

REPO = Path(__file__).resolve().parents[1]
LLM_ASTAR = REPO / "datasets" / "llm_astar" / "environment_50_30.json"
SETTINGS = ((0, 3, 1.2), (1, 6, 1.35))


def counts(r):
    return (r.found, r.operations, r.storage, r.expansions, r.length, r.path, r.corridor, r.corridor_fallback)


def two_calls(guide, grid, s, g, ring, block, weight, diagonal):
    """The corridor as the bench ran it before: the guide's call, then the
    search with its labels (no search when the route is missing)."""
    c = guide.corridor(grid, s, g, ring, block=block)
    if c.route_nodes == 0:
        r = mmp_astar._core.unreachable_result(grid, s, g)
    else:
        r = search(grid, s, g, diagonal=diagonal, mode="reference", weight=weight, corridor=c.search_option)
    return (*counts(r), c.guide_operations, c.route_nodes, c.guide_build_operations)


def one_call(r):
    assert isinstance(r, CorridorSearchResult)
    return (*counts(r), r.guide_operations, r.route_nodes, r.guide_build_operations)


def test_one_call_equals_the_two_calls_on_every_llm_astar_query():
    items = [it for it in load_dataset(str(LLM_ASTAR)) if it.problem is None]
    assert len(items) == 1000
    diagonal = dataset_diagonal(items)
    guide = CoarseGuide(diagonal=diagonal)
    for ring, block, w in SETTINGS:
        searchers = {}
        for it in items:
            grid = it.scene.grid
            if it.map_id not in searchers:
                searchers[it.map_id] = Searcher(
                    grid, diagonal=diagonal, mode="reference", weight=w, corridor=CorridorSpec(ring, block)
                )
            want = two_calls(guide, grid, it.start, it.goal, ring, block, w, diagonal)
            assert one_call(searchers[it.map_id].search(it.start, it.goal)) == want, (it.name, ring, block)


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut", "never"])
def test_one_call_equals_the_two_calls_on_random_maps(diagonal):
    rng = np.random.default_rng(5)
    guide = CoarseGuide(diagonal=diagonal)
    unreachable = 0
    for _ in range(12):
        occ = rng.random((23, 37)) < 0.33
        grid = mmp_astar.Grid(occ)
        free = np.argwhere(~occ)
        for _ in range(15):
            (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
            s, g = (int(sx), int(sy)), (int(gx), int(gy))
            for ring, block, w in SETTINGS:
                want = two_calls(guide, grid, s, g, ring, block, w, diagonal)
                got = search(
                    grid, s, g, diagonal=diagonal, mode="reference", weight=w, corridor=CorridorSpec(ring, block)
                )
                assert one_call(got) == want
                unreachable += got.route_nodes == 0
                # The abstraction's rule is the search's: a route's corridor holds a path.
                assert not got.corridor_fallback
    assert unreachable > 0  # the no-route answer was exercised


def test_a_write_between_queries_is_seen():
    occ = np.zeros((12, 30), bool)
    grid = mmp_astar.Grid(occ)
    s = Searcher(grid, mode="reference", corridor=CorridorSpec(0, 3))
    assert s.search((0, 5), (29, 5)).found
    view = grid.occupancy_view()
    view[:, 15] = True  # a wall across the map: no path any more
    del view
    r = s.search((0, 5), (29, 5))
    assert (r.found, r.route_nodes, r.operations) == (False, 0, 0)


def test_the_searchers_own_options_and_a_call_override_agree_with_search():
    occ = np.zeros((20, 30), bool)
    occ[3:17, 12] = True
    spec = CorridorSpec(1, 3)
    s = Searcher(occ, weight=1.3, corridor=spec)
    assert one_call(s.search((0, 10), (29, 10))) == one_call(search(occ, (0, 10), (29, 10), weight=1.3, corridor=spec))
    assert one_call(s.search((0, 10), (29, 10), weight=1.0)) == one_call(search(occ, (0, 10), (29, 10), corridor=spec))
    r = s.search((0, 10), (29, 10))
    assert r.guide_seconds > 0 and r.search_seconds > 0 and r.corridor_nodes <= r.node_count


def test_bad_input_is_one_line():
    occ = np.zeros((10, 10), bool)
    occ[0, 0] = True
    for bad, word in (
        (dict(ring=-1), "ring"),
        (dict(ring=101), "ring"),
        (dict(block=0), "block"),
        (dict(block=True), "block"),
    ):
        with pytest.raises(InputError, match=f"corridor {word} must be an integer"):
            CorridorSpec(**bad)
    with pytest.raises(InputError, match="without waypoints"):
        search(occ, (1, 1), (8, 8), [(4, 4)], corridor=CorridorSpec())
    with pytest.raises(InputError, match="search_batch takes no CorridorSpec"):
        search_batch(occ, [((1, 1), (8, 8))], corridor=CorridorSpec())
    with pytest.raises(InputError, match=r"start \(0, 0\) is on a blocked cell"):
        search(occ, (0, 0), (8, 8), corridor=CorridorSpec())
    with pytest.raises(InputError, match="goal"):
        Searcher(occ, corridor=CorridorSpec()).search((1, 1), (10, 3))


def test_bench_rows_keep_their_counts_and_gain_the_guides_time():
    items = [it for it in load_dataset(str(LLM_ASTAR)) if it.problem is None][:40]
    diagonal = dataset_diagonal(items)
    methods = parse_methods("astar,corridor:1.2/ring0/block3,corridor:1.35/ring1/block6", alpha=0.7, sweep=False)
    stages = (CoarseGuide(diagonal=diagonal), None)
    options = {"diagonal": diagonal, "mode": "reference"}
    keys = ("found", "operations", "storage", "expansions", "length", "guide_operations", "guide_build_operations")
    for it in items:
        old = plan_query(it.scene, it.start, it.goal, methods, stages, options)
        rows = item_rows(it, methods, stages, options)
        for m, o, row in zip(methods, old, rows):
            assert row["guide_ms"] >= 0.0
            if m.kind != "corridor":
                continue
            r = o.search
            assert tuple(row[k] for k in keys) == (
                r.found,
                r.operations,
                r.storage,
                r.expansions,
                r.length if r.found else "",
                o.guide_operations,
                o.guide_build_operations,
            )
            assert row["guide_ms"] > 0.0 and row["guide_ms"] == row["model_ms"]


def test_corridor_spec_refuses_travel_costs():
    """The coarse route counts steps: with costs it could cut the cheap way
    round out of the corridor, so a CorridorSpec with costs (given or the
    Grid's own) is a one-line InputError, in search and in a Searcher."""
    occ = np.zeros((30, 30), bool)
    costs = np.ones((30, 30))
    for call in (
        lambda: mmp_astar.search(occ, (0, 0), (29, 29), corridor=mmp_astar.CorridorSpec(), costs=costs),
        lambda: mmp_astar.Searcher(occ, corridor=mmp_astar.CorridorSpec(), costs=costs),
        lambda: mmp_astar.search(mmp_astar.Grid(occ, costs=costs), (0, 0), (29, 29), corridor=mmp_astar.CorridorSpec()),
    ):
        with pytest.raises(mmp_astar.InputError, match="CorridorSpec corridor takes no travel costs"):
            call()
