"""perf/bench_movingai.py's MovingAI writer on small maps: the
files it writes read back through our loader to the same cells, its .scen
lengths (scipy's Dijkstra) agree with a networkx Dijkstra built another way
and with our A* under the default no-corner-cut rule, and an entry made
wrong is reported as the one mismatch by ``mmp bench`` (a child process)."""

import json
import math
import sys

import networkx as nx
import numpy as np
import pytest
from scipy import ndimage

from mmp_astar.bench.run import evaluate
from mmp_astar.maps import REFERENCE_TOLERANCE, load_map

from repo_paths import REPO

BENCH = REPO / "perf"
sys.path.insert(0, str(BENCH))
import bench_movingai  # noqa: E402

N = 48
QUERIES = 12
WRONG = 4


def networkx_lengths(occ: np.ndarray, pairs) -> list[float]:
    """No-corner-cut lengths from a lattice graph: networkx's 4-connected
    grid, blocked nodes removed, plus a diagonal of sqrt 2 across each
    2x2 block whose four cells are free."""
    h, w = occ.shape
    g = nx.grid_2d_graph(w, h)  # nodes (x, y)
    nx.set_edge_attributes(g, 1.0, "weight")
    for y in range(h - 1):
        for x in range(w - 1):
            if not occ[y : y + 2, x : x + 2].any():
                g.add_edge((x, y), (x + 1, y + 1), weight=math.sqrt(2))
                g.add_edge((x + 1, y), (x, y + 1), weight=math.sqrt(2))
    g.remove_nodes_from([(x, y) for y in range(h) for x in range(w) if occ[y, x]])
    return [nx.dijkstra_path_length(g, s, t) for s, t in pairs]


@pytest.fixture(scope="module", params=["maze", "rooms"])
def written(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(request.param)
    if request.param == "maze":
        occ, blocked = bench_movingai.maze_map(N, seed=3), "@"
    else:
        occ, blocked = bench_movingai.rooms_map(N, seed=3, room=8), "T"
    files = bench_movingai.write_movingai(folder, request.param, occ, QUERIES, seed=5, blocked=blocked)
    return dict(files, occ=occ, blocked=blocked, folder=folder, kind=request.param)


def test_the_files_read_back_to_the_same_cells(written):
    text = written["map"].read_text().splitlines()
    assert text[:4] == ["type octile", f"height {N}", f"width {N}", "map"]
    assert set("".join(text[4:])) == {".", written["blocked"]}
    for path in (written["map"], written["scen"]):
        scene = load_map(path)
        assert scene.occupancy.shape == (N, N)
        assert np.array_equal(scene.occupancy, written["occ"])
        assert scene.diagonal_convention == "no-corner-cut"
    assert ndimage.label(~written["occ"])[1] == 1  # rooms joined by doors, a perfect maze: one region
    scene = load_map(written["scen"])
    assert [(tuple(q.start), tuple(q.goal)) for q in scene.queries] == written["pairs"]
    lines = written["scen"].read_text().splitlines()
    assert lines[0] == "version 1" and len(lines) == QUERIES + 1
    for line, d in zip(lines[1:], written["lengths"]):
        f = line.split("\t")
        assert f[1] == written["map"].name and f[2:4] == [str(N), str(N)]
        assert f[0] == str(int(d // 4)) and f[8] == f"{d:.8f}"


def test_the_scen_lengths_agree_with_networkx(written):
    assert written["lengths"] == pytest.approx(networkx_lengths(written["occ"], written["pairs"]), abs=1e-9)
    read = [q.optimal_length for q in load_map(written["scen"]).queries]
    assert read == pytest.approx(written["lengths"], abs=5e-9)  # 8 decimals
    if written["kind"] == "rooms":  # open rooms: diagonal steps, so the corner rule is exercised
        assert any(abs(d - round(d)) > 1e-3 for d in written["lengths"])


def test_our_astar_matches_every_scen_length(written):
    ev = evaluate(str(written["scen"]), "astar")  # the .scen's default rule
    rows = [r for r in ev.rows if r["method"] == "astar"]
    assert len(rows) == QUERIES
    for r, d in zip(rows, written["lengths"]):
        assert r["reference_check"] == "match", r
        assert abs(r["length"] - d) <= REFERENCE_TOLERANCE
    assert ev.reference_mismatches == []


def test_a_wrong_entry_is_the_one_mismatch(written, tmp_path):
    wrong = written["folder"] / "wrong.scen"
    bench_movingai.write_wrong_copy(written["scen"], wrong, entry=WRONG)
    ref = [q.optimal_length for q in load_map(wrong).queries]
    assert ref[WRONG] == pytest.approx(written["lengths"][WRONG] + bench_movingai.WRONG_BY, abs=1e-8)
    result = bench_movingai.run_mmp_bench(wrong, tmp_path / "run")
    assert result["rows"] == QUERIES and result["match"] == QUERIES - 1
    assert result["mismatch"] == [f"q{WRONG}"] and result["diagonal"] == "no-corner-cut"
    assert result["max_diff"] <= REFERENCE_TOLERANCE
    rows = [json.loads(line) for line in (tmp_path / "run" / "results.jsonl").read_text().splitlines()]
    assert [r["reference_check"] for r in rows].count("mismatch") == 1
