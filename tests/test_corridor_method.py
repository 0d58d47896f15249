"""The bench part of the block corridor: the corridor as a method of ``--methods``
(``corridor[:W][/ringN][/blockB]``), the coarse guide's public ``corridor``, the rows'
counts, and the ``--pareto`` preset. Expected values come from the test's own
implementations: a Dijkstra on the corridor's cells and networkx on the full
map (tests/test_corridor.py), the abstract graph rebuilt here from the cell
labels, and a breadth-first reach written out below."""

from __future__ import annotations

import csv
import json
import math
from collections import deque

import numpy as np
import pytest

import mmp_astar
from mmp_astar import InputError
from mmp_astar.bench.datasets import Item, dataset_diagonal, load_dataset
from mmp_astar.bench.methods import Method, parse_methods
from mmp_astar.bench.metrics import model_calls
from mmp_astar.bench.query import item_rows
from mmp_astar.bench.reports import model_calls_markdown
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import DEFAULT_DECAY
from test_corridor import corridor_dijkstra, full_map_length, moves

from run_helpers import mmp, rows_of


def parse(text, pareto=False, notes=None):
    return parse_methods(text, alpha=0.7, sweep=False, pareto=pareto, notes=notes)


# ------------------------------------------------------------------ the grammar


def corridor(name, weight, ring, block=3):
    return Method(name, "corridor", 1.0, weight, DEFAULT_DECAY, None, ring, block)


ACCEPTED = [  # (spelling, [(canonical name, weight, ring, block)]); defaults ring 0, block 3
    ("corridor", [("corridor:1/ring0/block3", 1.0, 0, 3)]),
    ("corridor:1.35", [("corridor:1.35/ring0/block3", 1.35, 0, 3)]),
    ("corridor/ring1", [("corridor:1/ring1/block3", 1.0, 1, 3)]),
    ("corridor:1.35/ring1", [("corridor:1.35/ring1/block3", 1.35, 1, 3)]),
    (
        "corridor:1:1.35/ring0",
        [("corridor:1/ring0/block3", 1.0, 0, 3), ("corridor:1.35/ring0/block3", 1.35, 0, 3)],
    ),
    ("corridor:2.0/ring03", [("corridor:2/ring3/block3", 2.0, 3, 3)]),
    ("corridor/ring100", [("corridor:1/ring100/block3", 1.0, 100, 3)]),
    ("corridor/block6", [("corridor:1/ring0/block6", 1.0, 0, 6)]),
    ("corridor:1.2/block04/ring1", [("corridor:1.2/ring1/block4", 1.2, 1, 4)]),
    ("corridor/ring2/block1", [("corridor:1/ring2/block1", 1.0, 2, 1)]),
    ("corridor/block256", [("corridor:1/ring0/block256", 1.0, 0, 256)]),
]


@pytest.mark.parametrize("text, expected", ACCEPTED, ids=[a for a, _ in ACCEPTED])
def test_accepted_corridor_spellings_and_their_canonical_names(text, expected):
    assert parse(text) == [corridor(*e) for e in expected]


def test_two_spellings_of_one_corridor_run_once():
    notes: list = []
    got = parse("corridor,corridor:1/ring0,corridor:1.0/block03/ring00", notes=notes)
    assert got == [corridor("corridor:1/ring0/block3", 1.0, 0)] and notes == []


NEITHER = "is neither a ring (ringN, N in 0..100) nor a block side (blockB, B in 1..256)"
REFUSED = [
    ("corridor:0.5", "method 'corridor:0.5': the weight must be >= 1"),
    ("corridor:", "method 'corridor:': the weight must be numbers (a sweep: A:B:C)"),
    ("corridor:x/ring1", "method 'corridor:x/ring1': the weight must be numbers (a sweep: A:B:C)"),
    ("corridor:inf", "method 'corridor:inf': the weight inf is not a finite number"),
    ("corridor/ring", f"method 'corridor/ring': 'ring' {NEITHER}"),
    ("corridor/ring-1", f"method 'corridor/ring-1': 'ring-1' {NEITHER}"),
    ("corridor/wp2", f"method 'corridor/wp2': 'wp2' {NEITHER}"),
    ("corridor/block", f"method 'corridor/block': 'block' {NEITHER}"),
    ("corridor/block2.5", f"method 'corridor/block2.5': 'block2.5' {NEITHER}"),
    ("corridor/ring101", "method 'corridor/ring101': ring 101 is outside 0..100"),
    ("corridor/block0", "method 'corridor/block0': block 0 is outside 1..256"),
    ("corridor/block257", "method 'corridor/block257': block 257 is outside 1..256"),
    (
        "corridor/ring1/ring2",
        "method 'corridor/ring1/ring2': corridor takes one ring (corridor[:W][/ringN][/blockB])",
    ),
    (
        "corridor/block3/ring1/block4",
        "method 'corridor/block3/ring1/block4': corridor takes one block (corridor[:W][/ringN][/blockB])",
    ),
    (
        "corridors",
        "unknown method 'corridors' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
        "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
    ),
]


@pytest.mark.parametrize("text, message", REFUSED, ids=[a for a, _ in REFUSED])
def test_malformed_corridors_are_refused_in_one_line(text, message):
    with pytest.raises(InputError) as err:
        parse(text)
    assert str(err.value) == message


def test_the_pareto_preset_holds_the_corridor_rows():
    got = {m.name: m for m in parse("", pareto=True) if m.kind == "corridor"}
    assert got == {
        "corridor:1/ring0/block3": corridor("corridor:1/ring0/block3", 1.0, 0),
        "corridor:1.2/ring0/block3": corridor("corridor:1.2/ring0/block3", 1.2, 0),
        "corridor:1.35/ring0/block3": corridor("corridor:1.35/ring0/block3", 1.35, 0),
        "corridor:1.1/ring1/block3": corridor("corridor:1.1/ring1/block3", 1.1, 1),
        "corridor:1.2/ring1/block3": corridor("corridor:1.2/ring1/block3", 1.2, 1),
        "corridor:1.35/ring0/block6": corridor("corridor:1.35/ring0/block6", 1.35, 0, 6),
        "corridor:1.1/ring1/block6": corridor("corridor:1.1/ring1/block6", 1.1, 1, 6),
        "corridor:1.35/ring1/block6": corridor("corridor:1.35/ring1/block6", 1.35, 1, 6),
    }
    # The weights the issue names are all in the preset's weighted-A* sweep.
    wastar = {m.weight for m in parse("", pareto=True) if m.kind == "wastar"}
    assert {1.1, 1.2, 1.25, 1.35, 1.5, 2.0, 3.0} <= wastar


# ------------------------------------------------------------------ the guide's corridor


def abstract_graph(occ, label, diagonal):
    """node -> the nodes one legal move away from one of its cells, rebuilt
    from the cell labels (the abstract graph's definition, coarse.py)."""
    h, w = occ.shape
    adj: dict = {}
    for y in range(h):
        for x in range(w):
            if occ[y, x]:
                continue
            a = int(label[y, x])
            for (nx_, ny), _ in moves(occ, x, y, diagonal):
                b = int(label[ny, nx_])
                if b != a:
                    adj.setdefault(a, set()).add(b)
    return adj


def test_rings_are_the_abstract_neighbours_and_their_reads_are_counted():
    rng = np.random.default_rng(7)
    occ = rng.random((40, 50)) < 0.22
    free = [(int(x), int(y)) for y, x in np.argwhere(~occ)]
    guide = CoarseGuide()
    checked = 0
    for i in range(12):
        start, goal = free[int(rng.integers(len(free)))], free[int(rng.integers(len(free)))]
        rings = [guide.corridor(occ, start, goal, ring) for ring in (0, 1, 2)]
        label = rings[0].label_array
        adj = abstract_graph(occ, label, "always")
        route = set(rings[0].allowed)
        assert {int(label[start[1], start[0]]), int(label[goal[1], goal[0]])} <= route
        if rings[0].route_nodes == 0:
            continue
        checked += 1
        assert len(route) == rings[0].route_nodes  # a shortest route visits a node once
        ring1 = route | {b for a in route for b in adj.get(a, ())}
        ring2 = ring1 | {b for a in ring1 for b in adj.get(a, ())}
        assert set(rings[1].allowed) == ring1 and set(rings[2].allowed) == ring2
        # Ring 1 reads each route node's neighbour list; ring 2 those of the nodes ring 1 added.
        read1 = sum(len(adj.get(a, ())) for a in route)
        assert rings[1].guide_operations - rings[0].guide_operations == read1
        read2 = sum(len(adj.get(a, ())) for a in ring1 - route)
        assert rings[2].guide_operations - rings[1].guide_operations == read2
        assert len({c.guide_build_operations for c in rings}) == 1 and rings[0].labels is rings[2].labels
    assert checked >= 8


@pytest.mark.parametrize("ring", [-1, 101, 1.5, True, "1"])
def test_a_bad_ring_is_refused(ring):
    with pytest.raises(InputError, match="corridor ring must be an integer in 0..100"):
        CoarseGuide().corridor(np.zeros((5, 5), bool), (0, 0), (4, 4), ring)


@pytest.mark.parametrize("block", [0, 257, 2.5, True, "3"])
def test_a_bad_block_is_refused(block):
    with pytest.raises(InputError, match="corridor block must be an integer in 1..256"):
        CoarseGuide().corridor(np.zeros((5, 5), bool), (0, 0), (4, 4), 0, block)


def test_a_corridor_of_its_own_block_side_is_that_sides_abstraction(small_set):
    """``corridor(..., block=B)`` of the default guide is the corridor of a
    guide built with block B, and the guide's own abstraction stays its own:
    its waypoints and its map build are unchanged by asking for another side."""
    items = [it for it in load_dataset(str(small_set)) if it.problem is None][:4]
    diagonal = dataset_diagonal(items)
    guide, fine = CoarseGuide(diagonal=diagonal), CoarseGuide(block=3, diagonal=diagonal)
    for it in items:
        before = guide.propose(it.scene, it.start, it.goal)
        for ring in (0, 1):
            got = guide.corridor(it.scene, it.start, it.goal, ring, block=3)
            want = fine.corridor(it.scene, it.start, it.goal, ring)
            assert got.block == 3 and got.allowed == want.allowed
            assert (got.label_array == want.label_array).all()
            assert (got.guide_operations, got.guide_build_operations) == (
                want.guide_operations,
                want.guide_build_operations,
            )
        own = guide.corridor(it.scene, it.start, it.goal, 0)
        assert own.block == 6 and own.nodes < got.nodes  # fewer, bigger blocks
        after = guide.propose(it.scene, it.start, it.goal)
        assert after.waypoints == before.waypoints and after.guide_build_operations == before.guide_build_operations


# ------------------------------------------------------------------ mmp bench rows


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("corridor") / "set"
    proc = mmp("gen", "--kind", "complexity", "--per-level", 2, "--seed", 5, "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out


def test_bench_corridor_rows_against_the_corridor_dijkstra_and_the_optimum(small_set, tmp_path):
    out = tmp_path / "run"
    # Block 6 is the coarse guide's own (llm-astar's abstraction); the default
    # corridor (ring 0 of 3 x 3 blocks) builds an abstraction of its own.
    methods = "astar,corridor:1.35/ring1/block6,corridor/ring1/block6,corridor,llm-astar"
    proc = mmp("bench", "--dataset", small_set, "--methods", methods, "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = {(r["qid"], r["method"]): r for r in rows_of(out)}
    items = [it for it in load_dataset(str(small_set)) if it.problem is None]
    diagonal = dataset_diagonal(items)
    guide = CoarseGuide(diagonal=diagonal)
    fine = CoarseGuide(block=3, diagonal=diagonal)
    assert len(items) == 10
    for it in items:
        occ = it.scene.occupancy
        best = full_map_length(occ, it.start, it.goal, diagonal)
        astar, w1, w135, plain = (
            rows[(it.qid, m)]
            for m in ("astar", "corridor:1/ring1/block6", "corridor:1.35/ring1/block6", "corridor:1/ring0/block3")
        )
        c = guide.corridor(it.scene, it.start, it.goal, 1)
        c3 = fine.corridor(it.scene, it.start, it.goal, 0)
        assert c3.block == 3 and c.block == 6
        assert astar["length"] == pytest.approx(best, abs=1e-9)
        for r, cor in ((w1, c), (plain, c3)):
            inside, _ = corridor_dijkstra(occ, cor.label_array, set(cor.allowed), it.start, it.goal, diagonal)
            assert math.isfinite(inside)  # the coarse route's nodes are joined: the corridor is never cut here
            assert r["length"] == pytest.approx(inside, abs=1e-9) and r["length"] >= best - 1e-9
            assert r["guide_operations"] == cor.guide_operations > 0
            assert r["guide_build_operations"] == cor.guide_build_operations > 0
        assert w135["length"] >= astar["length"] - 1e-9
        for r in (w1, w135, plain):
            assert r["valid"] and r["corridor_fallback"] is False and r["rekeys"] == 0 and r["fallbacks"] == ""
        # The block-6 corridor's map build is the coarse guide's, as llm-astar's row has it.
        assert w1["guide_build_operations"] == w135["guide_build_operations"]
        assert w1["guide_build_operations"] == rows[(it.qid, "llm-astar")]["guide_build_operations"]
        assert w135["guide_operations"] == c.guide_operations
        assert astar["corridor_fallback"] is False and astar["rekeys"] == 0
    run = json.loads((out / "run.json").read_text())
    assert run["method_settings"]["corridor:1.35/ring1/block6"] == {
        "kind": "corridor",
        "alpha": 1.0,
        "decay": "",
        "weight": 1.35,
        "guide_waypoint_count": None,
        "ring": 1,
        "block": 6,
    }
    assert run["method_settings"]["corridor:1/ring0/block3"]["block"] == 3
    assert "ring" not in run["method_settings"]["llm-astar"] and "block" not in run["method_settings"]["llm-astar"]
    # results.csv carries the two new fields as the stream has them (design.md section 10.2).
    with open(out / "results.csv", newline="") as fh:
        table = {(r["qid"], r["method"]): r for r in csv.DictReader(fh)}
    for key, r in rows.items():
        assert table[key]["rekeys"] == str(r["rekeys"])
        assert table[key]["corridor_fallback"] == str(r["corridor_fallback"])


def test_bench_pareto_preset_reports_the_corridor_rows(small_set, tmp_path):
    out = tmp_path / "pareto"
    proc = mmp("bench", "--dataset", small_set, "--pareto", "--limit", 2, "--out", out)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    names = (
        "corridor:1/ring0/block3",
        "corridor:1.35/ring0/block3",
        "corridor:1.2/ring1/block3",
        "corridor:1.35/ring1/block6",
    )
    assert all(summary[n]["overall"]["ops_total_geo"] > 0 for n in names)
    pareto = (out / "report.md").read_text().split("## Pareto front")[1]
    assert all(f"| {n} |" in pareto for n in names)


@pytest.mark.parametrize(
    "flags, message",
    [
        (("--methods", "astar,corridor:0.5"), "method 'corridor:0.5': the weight must be >= 1"),
        (
            ("--methods", "astar,corridor", "--llm", "none"),
            "the corridor methods need the offline coarse guide in the LLM slot (--llm coarse)",
        ),
        (
            ("--methods", "corridor:1.35/ring1/block4", "--llm", "openai:gpt-4o"),
            "the corridor methods need the offline coarse guide in the LLM slot (--llm coarse)",
        ),
    ],
)
def test_mmp_bench_refuses_a_corridor_it_cannot_run_in_one_line(small_set, tmp_path, flags, message):
    out = tmp_path / "refused"
    proc = mmp("bench", "--dataset", small_set, *flags, "--out", out)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"mmp: error: {message}"]
    assert not out.exists()


# ------------------------------------------------------------------ a cut corridor


def reach_never(occ, inside, start):
    """The cells reachable from start by orthogonal moves through free cells of ``inside``."""
    h, w = occ.shape
    seen, todo = {start}, deque([start])
    while todo:
        x, y = todo.popleft()
        for nx_, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= nx_ < w and 0 <= ny < h and not occ[ny, nx_] and inside[ny, nx_] and (nx_, ny) not in seen:
                seen.add((nx_, ny))
                todo.append((nx_, ny))
    return seen


def test_a_cut_corridor_falls_back_to_the_full_map_and_pays_both_searches():
    # A two-row wall across a 60 x 30 map: a gap passable only diagonally at
    # x = 10/11, an open gap at x = 55. The guide joins its blocks with the
    # diagonal move ("always"); the search moves under "never", so the
    # corridor around the diagonal gap is cut and only the far gap leads on.
    occ = np.zeros((30, 60), bool)
    occ[15:17, :] = True
    occ[15, 10] = occ[16, 11] = False
    occ[15:17, 55] = False
    start, goal = (5, 5), (5, 25)
    scene = mmp_astar.Scene.from_array(occ, name="cut")
    guide = CoarseGuide(diagonal="always")
    stages = (guide, None)
    item = Item("g", "cut", scene, start, goal, qid="g/cut", map_id="cut")
    method = corridor("corridor:1/ring1/block6", 1.0, 1, 6)
    (row,) = item_rows(item, [method], stages, {"diagonal": "never"})
    c = guide.corridor(scene, start, goal, 1)
    inside = np.isin(c.label_array, c.allowed)
    assert max(x for y, x in np.argwhere(inside)) < 55  # the far gap is outside the corridor
    reach = reach_never(occ, inside, start)
    assert goal not in reach
    # The corridor search closes every cell it reaches; the same pops as a plain
    # search on the map with the cells outside the corridor blocked.
    masked = occ | ~inside
    alone = mmp_astar.search(masked, start, goal, diagonal="never", mode="reference")  # item_rows's mode
    assert not alone.found and alone.expansions == len(reach)
    full = mmp_astar.search(occ, start, goal, diagonal="never", mode="reference")
    assert row["corridor_fallback"] is True and row["found"] and row["valid"]
    assert row["operations"] == alone.operations + full.operations
    assert row["length"] == pytest.approx(full_map_length(occ, start, goal, "never"), abs=1e-9)
    assert row["guide_operations"] == c.guide_operations
    assert row["fallbacks"] == "corridor cut (goal not reached inside it) -> full map"
    # report.md lists it where fallbacks are counted, with no model stage in the run.
    md = model_calls_markdown(model_calls([row]))
    assert "## Fallbacks" in md and "| corridor:1/ring1/block6 | 1 | corridor cut 1 |" in md
    assert "## Model calls" not in md
