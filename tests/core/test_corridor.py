"""The core part of the block corridor (docs/design.md section 5.8): the search option and the count of
re-keyed OPEN entries, against independent implementations (a plain Dijkstra
on the allowed cells, networkx on the full map, the reference search)."""

from __future__ import annotations

import functools
import math
import random

import numpy as np
import pytest

import mmp_astar
from mmp_astar import InputError
from mmp_astar.search import DIAGONALS

from reference_corridor import STEPS, corridor_dijkstra, full_map_length
from reference_search import blocked_cells, reference_search

# These tests pin the paper's rules and counts: reference mode (the library's
# default is fast, docs/design.md 5.3).
search = functools.partial(mmp_astar.search, mode="reference")
search_batch = functools.partial(mmp_astar.search_batch, mode="reference")
Searcher = functools.partial(mmp_astar.Searcher, mode="reference")


def neighbours(c, h, w, diagonal):
    """The in-map cells the search generates from c (blocked ones too)."""
    for dx, dy in STEPS:
        if diagonal == "never" and dx and dy:
            continue
        if 0 <= c[0] + dx < w and 0 <= c[1] + dy < h:
            yield c[0] + dx, c[1] + dy


def random_labels(rng, h, w, holes=0.1):
    """Rectangular blocks of a random size, numbered row by row, some cells in
    no block (-1)."""
    bw, bh = int(rng.integers(1, 8)), int(rng.integers(1, 8))
    ys, xs = np.mgrid[0:h, 0:w]
    cols = -(-w // bw)
    labels = ((ys // bh) * cols + xs // bw).astype(np.int32)
    labels[rng.random((h, w)) < holes] = -1
    return labels


def random_query(rng, occ):
    free = np.argwhere(~occ)
    if len(free) < 2:
        return None
    (sy, sx), (gy, gx) = free[rng.choice(len(free), 2, replace=False)]
    return (int(sx), int(sy)), (int(gx), int(gy))


# ------------------------------------------------------------------ path cost inside the corridor, and the fallback


@pytest.mark.parametrize("diagonal", DIAGONALS)
@pytest.mark.parametrize("mode", ["reference", "fast"])
def test_corridor_cost_equals_dijkstra_on_allowed_cells(diagonal, mode):
    rng = np.random.default_rng(23)
    inside = cut = unreachable = 0
    for _ in range(80):
        h, w = int(rng.integers(2, 26)), int(rng.integers(2, 26))
        occ = rng.random((h, w)) < rng.uniform(0.0, 0.35)
        q = random_query(rng, occ)
        if q is None:
            continue
        start, goal = q
        labels = random_labels(rng, h, w)
        top = int(labels.max())
        allowed = [int(i) for i in range(top + 1) if rng.random() < rng.uniform(0.3, 0.9)] or [0]
        expected, reach = corridor_dijkstra(occ, labels, set(allowed), start, goal, diagonal)
        ok = lambda c: c in (start, goal) or labels[c[1], c[0]] in allowed  # noqa: E731
        r = search(occ, start, goal, diagonal=diagonal, mode=mode, corridor=(labels, allowed))
        plain = search(occ, start, goal, diagonal=diagonal, mode=mode)
        assert r.corridor
        if math.isfinite(expected):
            inside += 1
            assert r.found and not r.corridor_fallback
            assert r.length == pytest.approx(expected, abs=1e-9)
            assert r.operations == r.corridor_operations
            assert all(c in (start, goal) or labels[c[1], c[0]] in allowed for c in r.path)
            assert all(not occ[y, x] for x, y in r.path)
            continue
        # Cut: the full map is searched as well, and the query pays for both,
        # unless the corridor kept the search from no cell (every neighbour
        # of a cell reachable inside it is allowed): that was the full search.
        full = full_map_length(occ, start, goal, diagonal)
        kept_out = any(not ok(n) for c in reach for n in neighbours(c, h, w, diagonal))
        assert r.corridor_fallback == kept_out == (r.corridor_refused > 0)
        if not kept_out:
            assert not r.found and not plain.found and r.operations == plain.operations
            continue
        assert r.found == math.isfinite(full) == plain.found
        unreachable += not r.found
        cut += 1
        if r.found:
            assert r.length == pytest.approx(full, abs=1e-9)
        assert r.path == plain.path
        assert r.operations == r.corridor_operations + plain.operations
        assert r.storage > plain.storage and r.expansions > plain.expansions
        if mode == "fast":
            # No stale pop is counted: the corridor search closed exactly the
            # cells reachable from the start inside the corridor.
            assert r.corridor_operations == len(reach)
            assert r.expansions == len(reach) + plain.expansions
    assert inside > 20 and cut > 10 and unreachable > 0


@pytest.mark.parametrize("diagonal", DIAGONALS)
def test_all_labels_allowed_is_the_plain_search(diagonal):
    """Every cell in an allowed block: the same search, count for count, with
    waypoints, weights and the other options too; an unreachable goal is not
    searched twice (the corridor refused nothing)."""
    rng = np.random.default_rng(5)
    pyrng = random.Random(5)
    compared = switched = unreachable = 0
    for _ in range(40):
        h, w = int(rng.integers(2, 30)), int(rng.integers(2, 30))
        occ = rng.random((h, w)) < 0.25
        q = random_query(rng, occ)
        if q is None:
            continue
        labels = random_labels(rng, h, w, holes=0.0)
        allowed = list(range(int(labels.max()) + 1))
        wps = [(pyrng.randrange(w), pyrng.randrange(h)) for _ in range(pyrng.randint(0, 3))]
        opts = dict(
            diagonal=diagonal,
            alpha=pyrng.choice([1.0, 0.5]),
            weight=pyrng.choice([1.0, 1.35]),
            mode=pyrng.choice(["reference", "fast"]),
            heuristic=pyrng.choice(["euclidean", "octile"]),
        )
        a = search(occ, *q, waypoints=wps, corridor=(labels, allowed), **opts)
        b = search(occ, *q, waypoints=wps, **opts)
        assert (a.found, a.path, a.length, a.operations, a.storage, a.expansions, a.peak_open) == (
            b.found,
            b.path,
            b.length,
            b.operations,
            b.storage,
            b.expansions,
            b.peak_open,
        )
        assert [(s.operation, s.reached) for s in a.switches] == [(s.operation, s.reached) for s in b.switches]
        assert a.rekeys == b.rekeys and a.corridor and not a.corridor_fallback and not b.corridor
        assert a.corridor_refused == 0 and a.corridor_operations == a.operations
        compared += 1
        switched += b.target_switches > 0
        unreachable += not b.found
    assert compared > 30 and switched > 3 and unreachable > 0


def test_block_labels_built_once_serve_many_queries():
    """A BlockLabels gives what the array gives, on a Grid and a Searcher."""
    rng = np.random.default_rng(9)
    occ = rng.random((30, 40)) < 0.2
    labels = random_labels(rng, 30, 40)
    built = mmp_astar.BlockLabels(labels)
    assert (built.width, built.height, built.label_count) == (40, 30, int(labels.max()) + 1)
    grid = mmp_astar.Grid(occ)
    searcher = Searcher(grid)
    allowed = list(range(0, built.label_count, 2))
    for _ in range(10):
        q = random_query(rng, occ)
        a = search(grid, *q, corridor=(labels, allowed))
        b = search(grid, *q, corridor=(built, allowed))
        c = searcher.search(*q, corridor=(built, allowed))
        for other in (b, c):
            assert (a.path, a.operations, a.storage, a.corridor_fallback, a.corridor_operations) == (
                other.path,
                other.operations,
                other.storage,
                other.corridor_fallback,
                other.corridor_operations,
            )


def test_corridor_fields_in_json():
    occ = np.zeros((5, 7), bool)
    labels = np.zeros((5, 7), np.int32)
    labels[:, 3] = 1
    r = search(occ, (1, 2), (5, 2), corridor=(labels, [0]))
    import json

    j = json.loads(r.to_json())
    assert j["corridor_fallback"] is True and j["corridor_operations"] == r.corridor_operations
    assert j["operations"] == r.operations and "rekeys" in j
    plain = json.loads(search(occ, (1, 2), (5, 2)).to_json())
    assert "corridor_fallback" not in plain and plain["rekeys"] == 0


# ------------------------------------------------------------------ bad input


def _labels(h=5, w=7):
    return np.zeros((h, w), np.int32)


@pytest.mark.parametrize(
    "corridor, words",
    [
        ((_labels(3, 7), [0]), "the block labels are 7 x 3, the map is 7 x 5"),
        ((_labels(), [1]), "allowed label 1 is not a block label"),
        ((_labels(), [-1]), "allowed label -1 is not a block label"),
        ((_labels().astype(float), [0]), "must be an integer array"),
        ((np.zeros((5, 7, 2), np.int32), [0]), "2-D integer array"),
        ((_labels().tolist(), [0]), "must be an integer array [y, x] or a BlockLabels"),
        ((_labels(), ["a"]), "allowed label 'a' is not an integer"),
        ((_labels(), 3), "allowed_labels must be label ids"),
        ((_labels(),), "must be a (labels, allowed_labels) pair"),
        ((np.full((5, 7), 2**27, np.int64), [0]), "is above the limit"),
        ((np.full((5, 7), 2**40, np.int64), [0]), "does not fit int32"),
    ],
)
def test_bad_corridors_are_refused_in_one_line(corridor, words):
    occ = np.zeros((5, 7), bool)
    with pytest.raises(InputError) as err:
        search(occ, (1, 2), (5, 2), corridor=corridor)
    assert words in str(err.value) and "\n" not in str(err.value)
    assert isinstance(err.value, ValueError)


def test_batch_takes_the_corridor_as_search_does():
    occ = np.zeros((5, 7), bool)
    (b,) = search_batch(occ, [((1, 2), (5, 2), [])], corridor=(_labels(), [0]))
    one = search(occ, (1, 2), (5, 2), [], corridor=(_labels(), [0]))
    assert b.corridor and (b.path, b.operations, b.corridor_fallback) == (
        one.path,
        one.operations,
        one.corridor_fallback,
    )


def test_core_keywords_need_both_parts():
    grid = mmp_astar.Grid(np.zeros((5, 7), bool))
    with pytest.raises(InputError, match="give both labels and allowed_labels"):
        mmp_astar._core.Searcher(grid).search((1, 2), (5, 2), labels=_labels())


# ------------------------------------------------------------------ rekeys: counted beside operations


def test_rekeys_equal_the_reference_heap_sizes_at_switches(dataset_path):
    """rekeys = OPEN entries rewritten at target switches, the sum of the
    independent reference search's heap sizes there; operations unchanged."""
    scenes = mmp_astar.load_maps(str(dataset_path))
    rng = random.Random(23)
    compared = with_rekeys = 0
    for scene in scenes[::10]:
        blocked = blocked_cells(scene)
        for q in scene.queries[:5]:
            wps = [
                (rng.randint(1, scene.width - 2), rng.randint(1, scene.height - 2)) for _ in range(rng.randint(1, 5))
            ]
            for alpha in (1.0, 0.5):
                ref = reference_search(blocked, q.start, q.goal, wps, alpha)
                got = search(scene.occupancy, q.start, q.goal, waypoints=wps, alpha=alpha)
                assert got.operations == ref["operations"]
                assert got.rekeys == ref["rekeys"], (scene.name, q, wps, alpha)
                compared += 1
                with_rekeys += got.rekeys > 0
    assert compared >= 80 and with_rekeys > 30
