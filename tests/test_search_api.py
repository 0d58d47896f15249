"""One search API: ``search``, ``Searcher.search`` and ``search_batch`` take
the same options with the same meaning and give identical results; option
keywords and values are checked before the binding (docs/design.md 5.3)."""

from __future__ import annotations

import random

import numpy as np
import pytest

import mmp_astar
from mmp_astar import InputError, SearchOptions, _core

# Every result field but the wall time, read from the result type itself, so a
# field added later is compared too.
FIELDS = sorted(
    name for name in dir(_core.SearchResult) if not name.startswith("_") and name not in ("wall_time_s", "to_json")
)


def as_data(result) -> dict:
    out = {}
    for name in FIELDS:
        v = getattr(result, name)
        if name == "switches":
            v = [(s.operation, s.expanded, s.reached, s.k) for s in v]
        out[name] = v
    return out


def random_free(rng: random.Random, occ: np.ndarray):
    ys, xs = np.nonzero(~occ)
    i = rng.randrange(len(xs))
    return int(xs[i]), int(ys[i])


def random_options(rng: random.Random, occ: np.ndarray) -> dict:
    h, w = occ.shape
    o: dict = {}
    if rng.random() < 0.5:
        o["alpha"] = rng.choice([1.0, 0.9, 0.5, 0.2])
    if rng.random() < 0.3:
        o["decay"] = rng.choice(["per-switch", "normalised", "progress"])
    if rng.random() < 0.5:
        o["heuristic"] = rng.choice(["euclidean", "octile", "manhattan"])
    if rng.random() < 0.7:
        o["diagonal"] = rng.choice(["always", "no-corner-cut", "never"])
    if rng.random() < 0.3:
        o["weight"] = rng.choice([1.0, 1.5, 3.0])
    if rng.random() < 0.7:
        o["mode"] = rng.choice(["reference", "fast"])
    for flag in ("prefer_larger_g", "skip_stale", "switch_on_free_only", "admissible_finish", "record_sets"):
        if rng.random() < 0.15:
            o[flag] = rng.random() < 0.5
    if rng.random() < 0.3:
        o["compat"] = "llm-astar"
    if rng.random() < 0.3:
        labels = np.random.default_rng(rng.randrange(1 << 30)).integers(-1, 6, size=(h, w))
        labels = labels if rng.random() < 0.5 else mmp_astar.BlockLabels(labels)
        o["corridor"] = (labels, rng.sample(range(6), rng.randint(1, 5)))
    if rng.random() < 0.2:
        o["max_operations"] = rng.randint(1, 60)
    return o


def test_the_three_entry_points_agree_on_random_cases():
    """>= 1000 random queries (maps, options, compat, corridor, bounds): every
    result field of search, Searcher.search and search_batch is the same."""
    rng = random.Random(2024)
    cases = compat_cases = corridor_cases = stopped = 0
    while cases < 1000:
        w, h = rng.randint(2, 24), rng.randint(2, 24)
        occ = np.random.default_rng(rng.randrange(1 << 30)).random((h, w)) < rng.choice([0.0, 0.15, 0.3])
        if occ.all():
            continue
        options = random_options(rng, occ)
        queries = []
        for _ in range(rng.randint(1, 6)):
            ws = (
                None if rng.random() < 0.3 else [(rng.randrange(w), rng.randrange(h)) for _ in range(rng.randint(0, 3))]
            )
            queries.append((random_free(rng, occ), random_free(rng, occ), ws))
        grid = mmp_astar.Grid(occ) if rng.random() < 0.5 else occ
        searcher = mmp_astar.Searcher(grid)
        batch = mmp_astar.search_batch(grid, queries, threads=rng.choice([0, 1, 2]), **options)
        for (s, g, ws), b in zip(queries, batch):
            one = mmp_astar.search(grid, s, g, waypoints=ws, **options)
            reused = searcher.search(s, g, ws, **options)
            assert as_data(one) == as_data(reused) == as_data(b), (options, s, g, ws)
            cases += 1
            compat_cases += "compat" in options and ws is not None
            corridor_cases += "corridor" in options
            stopped += one.stopped is not None
    assert compat_cases > 100 and corridor_cases > 100 and stopped > 20


def test_options_object_and_keywords_mean_the_same():
    occ = np.zeros((20, 30), bool)
    occ[5:15, 12] = True
    opts = SearchOptions(alpha=0.5, heuristic="octile", mode="reference")
    a = mmp_astar.search(occ, (1, 1), (28, 18), [(14, 3)], options=opts)
    b = mmp_astar.search(occ, (1, 1), (28, 18), [(14, 3)], alpha=0.5, heuristic="octile", mode="reference")
    c = mmp_astar.Searcher(occ, options=opts).search((1, 1), (28, 18), [(14, 3)])
    assert as_data(a) == as_data(b) == as_data(c)
    # A keyword beside the object wins over its field.
    d = mmp_astar.search(occ, (1, 1), (28, 18), [(14, 3)], options=opts, alpha=1.0)
    assert as_data(d) == as_data(
        mmp_astar.search(occ, (1, 1), (28, 18), [(14, 3)], alpha=1.0, heuristic="octile", mode="reference")
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda occ, **k: mmp_astar.search(occ, (0, 0), (3, 3), **k),
        lambda occ, **k: mmp_astar.Searcher(occ).search((0, 0), (3, 3), **k),
        lambda occ, **k: mmp_astar.Searcher(occ, **k),
        lambda occ, **k: mmp_astar.search_batch(occ, [((0, 0), (3, 3))], **k),
    ],
    ids=["search", "Searcher.search", "Searcher", "search_batch"],
)
def test_an_unknown_keyword_is_one_line_naming_the_nearest(call):
    occ = np.zeros((5, 5), bool)
    with pytest.raises(TypeError) as err:
        call(occ, alpah=0.5)
    msg = str(err.value)
    assert "\n" not in msg and "'alpah'" in msg and "'alpha'" in msg
    with pytest.raises(TypeError, match="'labels'") as err:  # the corridor is spelt one way: corridor=
        call(occ, labels=np.zeros((5, 5), int))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "keywords, words",
    [
        (dict(alpha=1.5), "alpha"),
        (dict(alpha=True), "alpha"),
        (dict(mode="quick"), "mode 'quick' is not one of reference, fast"),
        (dict(heuristic=3), "heuristic"),
        (dict(diagonal="sometimes"), "diagonal"),
        (dict(weight=float("nan")), "weight"),
        (dict(decay="linear"), "decay"),
        (dict(compat="llm"), "compat"),
        (dict(skip_stale="yes"), "skip_stale"),
        (dict(max_operations=0), "max_operations"),
        (dict(max_operations=2.5), "max_operations"),
        (dict(time_limit=-1), "time_limit"),
        (dict(time_limit=float("inf")), "time_limit"),
        (dict(cancel="now"), "cancel must be a CancelToken"),
        (dict(corridor=[1, 2]), "corridor must be a (labels, allowed_labels) pair"),
    ],
)
def test_a_bad_value_is_one_line_input_error(keywords, words):
    occ = np.zeros((5, 5), bool)
    for call in (
        lambda: mmp_astar.search(occ, (0, 0), (3, 3), **keywords),
        lambda: mmp_astar.Searcher(occ).search((0, 0), (3, 3), **keywords),
        lambda: mmp_astar.search_batch(occ, [((0, 0), (3, 3))], **keywords),
    ):
        with pytest.raises(InputError) as err:
            call()
        assert words in str(err.value) and "\n" not in str(err.value)


def test_the_core_defaults_are_spelled_once():
    """A waypoint list without alpha is the paper's MMP-A* in every entry
    point: the options type, the Planner and the method grammar read the
    core's constants (method_defaults.hpp)."""
    from mmp_astar.guidance.planner import DEFAULT_ALPHA, DEFAULT_DECAY, Method, Planner

    assert (_core.MMP_ASTAR_ALPHA, _core.MMP_ASTAR_DECAY) == (0.7, "per-switch")
    assert (SearchOptions().alpha, SearchOptions().decay) == (_core.MMP_ASTAR_ALPHA, _core.MMP_ASTAR_DECAY)
    assert (DEFAULT_ALPHA, DEFAULT_DECAY) == (_core.MMP_ASTAR_ALPHA, _core.MMP_ASTAR_DECAY)
    assert Planner(method="mmp-astar").method.alpha == _core.MMP_ASTAR_ALPHA
    m = Method("mmp-astar", "mmp-astar")
    assert (m.alpha, m.decay) == (_core.MMP_ASTAR_ALPHA, _core.MMP_ASTAR_DECAY)
    # The search itself: a waypoint list without alpha searches as alpha 0.7 per-switch.
    occ = np.zeros((20, 30), bool)
    occ[3:17, 14] = True
    query = ((1, 10), (28, 10), [(14, 1), (20, 18)])
    paper = as_data(mmp_astar.search(occ, *query, alpha=0.7, decay="per-switch"))
    assert paper != as_data(mmp_astar.search(occ, *query, alpha=1.0))  # the default is seen
    assert as_data(mmp_astar.search(occ, *query)) == paper
    assert as_data(mmp_astar.Searcher(occ).search(*query)) == paper
    assert as_data(mmp_astar.search_batch(occ, [query])[0]) == paper
    assert SearchOptions().mode == _core.DEFAULT_MODE == "fast"


# ------------------------------------------------------------------ defaults that are right for the map


def octile_lengths(occ: np.ndarray, pairs, corner_cut: bool):
    """networkx's shortest lengths, steps 1 and sqrt 2; without ``corner_cut``
    a diagonal needs both cells beside it free (the MovingAI rule)."""
    import math

    import networkx as nx

    h, w = occ.shape
    g = nx.Graph()
    for y in range(h):
        for x in range(w):
            if occ[y, x]:
                continue
            g.add_node((x, y))
            for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
                nx_, ny = x + dx, y + dy
                if not (0 <= nx_ < w and 0 <= ny < h) or occ[ny, nx_]:
                    continue
                if dx and dy and not corner_cut and (occ[y, nx_] or occ[ny, x]):
                    continue
                g.add_edge((x, y), (nx_, ny), weight=math.sqrt(2) if dx and dy else 1.0)
    return [nx.dijkstra_path_length(g, s, t) if nx.has_path(g, s, t) else None for s, t in pairs]


def scen_cases(tmp_path):
    """examples/maze.map.scen, and a random room map's .scen whose optimal
    lengths networkx gives (MovingAI's rule), some shorter with corner cuts."""
    from pathlib import Path

    yield Path(__file__).resolve().parent.parent / "examples" / "maze.map.scen"
    rng = np.random.default_rng(5)
    occ = rng.random((20, 24)) < 0.3
    pairs = []
    pyrng = random.Random(5)
    while len(pairs) < 40:
        s, t = random_free(pyrng, occ), random_free(pyrng, occ)
        if s != t:
            pairs.append((s, t))
    lengths = octile_lengths(occ, pairs, corner_cut=False)
    rows = ["".join("@" if b else "." for b in row) for row in occ]
    (tmp_path / "room.map").write_text("type octile\nheight 20\nwidth 24\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"] + [
        f"0\troom.map\t24\t20\t{sx}\t{sy}\t{gx}\t{gy}\t{d:.8f}"
        for ((sx, sy), (gx, gy)), d in zip(pairs, lengths)
        if d is not None
    ]
    (tmp_path / "room.scen").write_text("\n".join(lines) + "\n")
    yield tmp_path / "room.scen"


def test_search_on_a_movingai_scene_reaches_every_reference_length(tmp_path):
    """search(scene), Searcher(scene) and search_batch(scene) search with the
    scene's own move rule (no-corner-cut for MovingAI): every query reaches
    the .scen's optimal length, which networkx confirms; corner cutting
    (diagonal="always") would be shorter on some."""
    shorter = 0
    for path in scen_cases(tmp_path):
        scene = mmp_astar.load_map(str(path))
        assert scene.diagonal_convention == "no-corner-cut"
        pairs = [(q.start, q.goal) for q in scene.queries]
        occ = np.asarray(scene.occupancy)
        truth = octile_lengths(occ, pairs, corner_cut=False)
        assert truth == pytest.approx([q.optimal_length for q in scene.queries], abs=1e-4)
        searcher = mmp_astar.Searcher(scene)
        batch = mmp_astar.search_batch(scene, pairs)
        for (s, g), d, b in zip(pairs, truth, batch):
            for r in (mmp_astar.search(scene, s, g), searcher.search(s, g), b):
                assert r.found and r.length == pytest.approx(d, abs=1e-4)
            shorter += mmp_astar.search(scene, s, g, diagonal="always").length < d - 1e-6
    assert shorter > 0
