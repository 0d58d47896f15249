"""Benchmark aggregation on hand-computed tables, and `mmp bench` end to end."""

import csv
import json
import math

import pytest

from mmp_astar.bench.methods import ALL_WAYPOINTS, ALPHA_SWEEP, DECAYS, guide_waypoint_counts, parse_methods
from mmp_astar.bench.metrics import summarize
from mmp_astar.bench.query import polyline
from mmp_astar.bench.reports import report_markdown

from run_helpers import bench_row, mmp


def row(group, query, method, ops, storage, length, valid, guide=0):
    return bench_row(group, query, method, ops, storage, length, valid, guide=guide)


ROWS = [
    row("A", "q1", "astar", 100, 200, 10.0, True),
    row("A", "q1", "m", 50, 100, 11.0, True, guide=50),
    row("A", "q2", "astar", 100, 100, 20.0, True),
    row("A", "q2", "m", 200, 100, 20.0, True, guide=0),
    row("B", "q3", "astar", 10, 10, 5.0, True),
    row("B", "q3", "m", 40, 20, "", False, guide=10),
]


def test_geometric_and_arithmetic_means_by_hand():
    s = summarize(ROWS)["m"]
    # Per-query operation ratios 50, 200, 400 (%).
    assert s["overall"]["ops_geo"] == pytest.approx((50 * 200 * 400) ** (1 / 3))
    assert s["A"]["ops_geo"] == pytest.approx(100.0)
    assert s["A"]["ops_mean"] == pytest.approx(125.0)
    assert s["B"]["ops_mean"] == pytest.approx(400.0)
    assert s["overall"]["ops_mean_of_groups"] == pytest.approx((125.0 + 400.0) / 2)
    # With the guide's work: 100, 200, 500.
    assert s["overall"]["ops_total_geo"] == pytest.approx((100 * 200 * 500) ** (1 / 3))
    # Storage ratios 50, 100, 200.
    assert s["overall"]["storage_geo"] == pytest.approx(100.0)
    # Length only where both found a valid path: 110 and 100; q3 failed and is counted.
    assert s["overall"]["length_geo"] == pytest.approx(math.sqrt(110 * 100))
    assert s["overall"]["length_n"] == 2
    assert s["overall"]["failures"] == 1 and s["overall"]["queries"] == 3
    assert s["overall"]["valid_ratio"] == pytest.approx(200 / 3)
    assert s["B"]["length_geo"] is None
    a = summarize(ROWS)["astar"]["overall"]
    assert a["ops_geo"] == pytest.approx(100.0) and a["length_geo"] == pytest.approx(100.0)


def test_report_shows_failures_and_na():
    summary = summarize(ROWS)
    md = report_markdown(summary, title="t", command="c", machine="m")
    assert "| m | 158.7 |" in md
    assert "1/3" in md
    assert "n/a" in md  # group B has no length ratio


def test_method_parsing():
    ms = parse_methods("astar,mmp-astar,wastar:2,llm-only", alpha=0.7, sweep=False)
    assert [m.name for m in ms] == ["astar", "mmp-astar", "wastar:2", "llm-only"]
    assert ms[1].alpha == 0.7 and ms[2].weight == 2.0
    sweep = parse_methods("mmp-astar", alpha=0.7, sweep=True)
    assert [m.alpha for m in sweep] == list(ALPHA_SWEEP)
    for bad in ("dijkstra", "wastar:0.5", "wastar", "mmp-astar@2", ""):
        with pytest.raises(ValueError):
            parse_methods(bad, alpha=0.7, sweep=False)


def test_polyline_baseline(tmp_path):
    import numpy as np

    from mmp_astar.maps import Scene

    occ = np.zeros((10, 10), bool)
    occ[0:8, 5] = True
    scene = Scene.from_array(occ)
    assert polyline(scene, [(1, 1), (8, 1)])[0] is False
    valid, length = polyline(scene, [(1, 1), (5, 9), (8, 1)])
    assert valid and length == pytest.approx(math.hypot(4, 8) + math.hypot(3, 8))


def _write_queries(root):
    for level, wall_top in (("level_1", 10), ("level_2", 16)):
        d = root / level
        d.mkdir(parents=True)
        for i, (s, g) in enumerate((([3, 3], [36, 20]), ([4, 20], [35, 4]))):
            (d / f"query_{i}.json").write_text(
                json.dumps(
                    {
                        "range_x": [0, 40],
                        "range_y": [0, 25],
                        "horizontal_barriers": [[12, 5, 30]],
                        "vertical_barriers": [[20, 0, wall_top]],
                        "start": s,
                        "goal": g,
                    }
                )
            )


def test_mmp_bench_end_to_end(tmp_path):
    data = tmp_path / "data"
    _write_queries(data)
    out = tmp_path / "out"
    cmd = [
        "bench",
        "--dataset",
        str(data),
        "--methods",
        "astar,llm-astar,mmp-astar,wastar:2,llm-only,llm-vlm-only",
        "--llm",
        "none",
        "--vlm",
        "none",
        "--out",
        str(out),
    ]
    proc = mmp(*cmd, timeout=120)
    assert proc.returncode == 0, proc.stderr
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * 6
    for col in (
        "group",
        "query",
        "method",
        "found",
        "valid",
        "length",
        "operations",
        "storage",
        "expansions",
        "guide_operations",
        "search_ms",
        "model_ms",
    ):
        assert col in rows[0]
    assert {r["group"] for r in rows} == {"level_1", "level_2"}
    # With no LLM every guided method falls back to A*, and says so in its row.
    for r in rows:
        if r["method"] in ("llm-astar", "mmp-astar"):
            assert r["fallbacks"] == "no usable LLM waypoints -> A*", r
        elif r["method"] == "astar":
            assert r["fallbacks"] == ""
    md = (out / "report.md").read_text()
    assert "level_1" in md and "Operation ratio" in md
    # A non-empty output folder is refused without --force, and kept intact.
    proc = mmp(*cmd, timeout=120)
    assert proc.returncode == 2 and "not empty" in proc.stderr
    assert len(list(csv.DictReader(open(out / "results.csv")))) == 24


def test_bench_on_a_movingai_scenario(tmp_path):
    (tmp_path / "room.map").write_text(
        "type octile\nheight 5\nwidth 8\nmap\n........\n.@@@@@@.\n........\n..@@@@..\n........\n"
    )
    # Optimal no-corner-cut lengths by hand: (0,0)->(7,4) must go round both
    # walls through a corner-safe diagonal: 9 straight + 1 diagonal; (0,2)->(7,0)
    # has no usable diagonal past the walls' ends: 9 straight.
    (tmp_path / "room.scen").write_text(
        "version 1\n0\troom.map\t8\t5\t0\t0\t7\t4\t10.41421356\n0\troom.map\t8\t5\t0\t2\t7\t0\t9\n"
    )
    out = tmp_path / "out"
    proc = mmp(
        "bench",
        "--dataset",
        str(tmp_path / "room.scen"),
        "--methods",
        "astar,wastar:2",
        "--diagonal",
        "no-corner-cut",
        "--heuristic",
        "octile",
        "--out",
        str(out),
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(open(out / "results.csv")))
    astar = [r for r in rows if r["method"] == "astar"]
    assert len(astar) == 2 and all(r["valid"] == "True" for r in astar)
    # A* reproduces the scenario's optimal lengths.
    assert [round(float(r["length"]), 6) for r in astar] == [10.414214, 9.0]


def test_bench_values_against_an_independent_solver(tmp_path):
    """A* rows carry the optimal length (networkx Dijkstra on the same grid);
    weighted A* stays within its bound; the guided rows use the offline
    guide's waypoints and still find valid paths no shorter than optimal."""
    import networkx as nx
    import numpy as np

    from mmp_astar.maps import load_maps

    data = tmp_path / "data"
    _write_queries(data)
    out = tmp_path / "out"
    proc = mmp(
        "bench",
        "--dataset",
        str(data),
        "--methods",
        "astar,llm-astar,mmp-astar,wastar:2",
        "--out",
        str(out),
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(open(out / "results.csv")))
    by = {(r["qid"], r["method"]): r for r in rows}
    for f in sorted(data.rglob("*.json")):
        qid = f.relative_to(data).with_suffix("").as_posix()
        scene = load_maps(str(f))[0]
        occ = np.asarray(scene.occupancy)
        g = nx.Graph()
        h, w = occ.shape
        for y in range(h):
            for x in range(w):
                if occ[y, x]:
                    continue
                for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
                    u, v = x + dx, y + dy
                    if 0 <= u < w and 0 <= v < h and not occ[v, u]:
                        g.add_edge((x, y), (u, v), weight=math.hypot(dx, dy))
        q = scene.queries[0]
        optimal = nx.dijkstra_path_length(g, q.start, q.goal)
        assert float(by[(qid, "astar")]["length"]) == pytest.approx(optimal, abs=1e-6)
        assert optimal - 1e-6 <= float(by[(qid, "wastar:2")]["length"]) <= 2 * optimal + 1e-6
        for m in ("llm-astar", "mmp-astar"):
            r = by[(qid, m)]
            assert r["valid"] == "True" and float(r["length"]) >= optimal - 1e-6
            assert int(r["guide_operations"]) > 0  # the coarse guide's work is counted


def test_method_sweeps_schedules_and_guide_counts():
    ms = parse_methods("wastar:1.1:1.5,mmp-astar@0.5:0.7/progress/wp4,mmp-astar/normalised", alpha=0.7, sweep=False)
    assert [m.name for m in ms] == [
        "wastar:1.1",
        "wastar:1.5",
        "mmp-astar@0.5/progress/wp4",
        "mmp-astar@0.7/progress/wp4",
        "mmp-astar@0.7/normalised",
    ]
    assert [m.weight for m in ms[:2]] == [1.1, 1.5]
    assert (ms[2].alpha, ms[2].decay, ms[2].guide_waypoint_count) == (0.5, "progress", 4)
    assert (ms[4].decay, ms[4].guide_waypoint_count) == ("normalised", None)
    assert parse_methods("mmp-astar/wpall", alpha=0.7, sweep=False)[0].guide_waypoint_count == ALL_WAYPOINTS
    # --decay names the schedule of rows that name none, and the name says so.
    d = parse_methods("mmp-astar,mmp-astar@0.9/per-switch", alpha=0.7, sweep=False, decay="progress")
    assert [(m.name, m.decay) for m in d] == [
        ("mmp-astar@0.7/progress", "progress"),
        ("mmp-astar@0.9/per-switch", "per-switch"),
    ]
    pareto = parse_methods("", alpha=0.7, sweep=False, pareto=True)
    weights = {m.weight for m in pareto if m.kind == "wastar"}
    assert {1.1, 1.2, 1.5, 2.0, 3.0} <= weights
    assert {m.decay for m in pareto if m.kind == "mmp-astar"} == set(DECAYS)
    assert {"astar", "llm-astar"} <= {m.kind for m in pareto}
    assert guide_waypoint_counts(ms) == [4, None]
    for bad in ("mmp-astar/linear", "mmp-astar/wp0", "wastar:1.1:0.5", "mmp-astar@0.5:x", "mmp-astarx"):
        with pytest.raises(ValueError):
            parse_methods(bad, alpha=0.7, sweep=False)


def test_pareto_front_by_hand():
    from mmp_astar.bench import pareto

    def s(ops, length, storage=50.0):
        return {"overall": {"ops_total_geo": ops, "length_geo": length, "storage_geo": storage}}

    summary = {
        "astar": s(100.0, 100.0, 100.0),
        "wastar:1.5": s(40.0, 101.0),
        "mmp-astar": s(50.0, 101.0, 30.0),
        "wastar:2": s(30.0, 103.0),
        "mmp-astar@0.5": s(45.0, 100.5),
        "llm-only": {"overall": {"ops_total_geo": None, "length_geo": 99.0, "storage_geo": None}},
    }
    dom = pareto.front(summary)
    assert dom["mmp-astar"] == ["wastar:1.5", "mmp-astar@0.5"]  # 40 <= 50 at the same length; 45 and shorter
    assert dom["wastar:1.5"] == [] and dom["wastar:2"] == [] and dom["mmp-astar@0.5"] == []
    assert dom["astar"] == []  # the only 100 % path
    assert "llm-only" not in dom  # no search, no effort
    assert pareto.best_wastar_against(summary, "mmp-astar") == "wastar:1.5"
    assert pareto.best_wastar_against(summary, "mmp-astar@0.5") is None
    # By storage mmp-astar (30) is on the front.
    assert pareto.front(summary, "storage")["mmp-astar"] == []
    md = pareto.markdown(summary)
    assert "| mmp-astar | 50.0 | 101.00 | no | wastar:1.5, mmp-astar@0.5 |" in md
    assert "| mmp-astar@0.5 | 45.0 | 100.50 | yes | - |" in md


def test_guide_build_is_counted_once_per_map(dataset_path, tmp_path):
    """Every query on one map reuses the map's coarse abstraction; its build work
    is reported per map (column guide_build_operations), beside the per-query work."""
    import numpy as np

    import mmp_astar

    out = tmp_path / "out"
    cmd = [
        "bench",
        "--dataset",
        str(dataset_path),
        "--limit",
        "20",
        "--methods",
        # The default (the paper's per-switch) beside a named normalised setting.
        "astar,mmp-astar,mmp-astar@0.9/normalised/wp1",
        "--route-table",  # opt-in: the build below counts the table's Dijkstra pops
        "--out",
        str(out),
    ]
    proc = mmp(*cmd, timeout=120)
    assert proc.returncode == 0, proc.stderr
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    from mmp_astar.guidance.offline.coarse import CoarseGuide

    scenes = mmp_astar.load_maps(str(dataset_path))[:2]  # 10 queries each
    for r in rows:
        scene = scenes[int(r["query"].split("_")[0][3:])]
        free = int(np.count_nonzero(~scene.occupancy))
        build = int(r["guide_build_operations"])
        if r["method"] == "astar":
            assert build == 0 and r["decay"] == ""
            continue
        q = scene.queries[0]
        plain = CoarseGuide(route_table=False).propose(scene, q.start, q.goal)
        assert free < plain.guide_build_operations < free + 4 * free // 36 + 200  # a cell each, an edge each
        # The route table adds a Dijkstra from every node: at least one pop per node.
        assert build >= plain.guide_build_operations + plain.stats["nodes"]
        assert int(r["guide_operations"]) > 0
    assert {r["decay"] for r in rows if r["method"] != "astar"} == {"per-switch", "normalised"}
    md = (out / "report.md").read_text()
    assert "guide build per map" in md and "## Pareto front" in md
    # The guide builds one abstraction per map, however many queries.
    guide = CoarseGuide()
    cached = [guide.propose(scenes[0], q.start, q.goal).stats["abstraction_cached"] for q in scenes[0].queries]
    assert cached == [0] + [1] * 9


def test_robustness_table(tmp_path):
    """--robustness: one row per (error kind, rate, method); with no error
    (rate 0) the three kinds hand over the same oracle waypoints, so their
    rows agree; every path stays valid whatever the error."""
    data = tmp_path / "data"
    _write_queries(data)
    out = tmp_path / "out"
    proc = mmp(
        "bench",
        "--dataset",
        str(data),
        "--robustness",
        "--workers",
        "2",
        "--out",
        str(out),
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    table = json.loads((out / "robustness.json").read_text())
    assert len(table) == 3 * 5 * 3
    assert {(t["kind"], t["rate"]) for t in table} == {
        (k, r) for k in ("displaced", "deadend", "shuffled") for r in (0.0, 0.25, 0.5, 0.75, 1.0)
    }
    at_zero = {
        t["kind"]: (t["ops_geo"], t["storage_geo"], t["length_geo"])
        for t in table
        if t["rate"] == 0.0 and t["method"] == "llm-astar"
    }
    assert len(set(at_zero.values())) == 1, at_zero
    assert all(t["valid_ratio"] == 100.0 for t in table)
    assert "| displaced | 0.25 | llm-astar |" in (out / "robustness.md").read_text()


def test_all_work_shares_the_map_build_among_the_runs_queries_on_it():
    def r(q, method, ops, guide, build, mp):
        d = row("A", q, method, ops, 100, 10.0, True, guide=guide)
        d.update(qid=q, map=mp, guide_build_operations=build)
        return d

    rows = [
        r("q1", "astar", 100, 0, 0, "m1"),
        r("q1", "m", 50, 10, 100, "m1"),
        r("q2", "astar", 100, 0, 0, "m1"),
        r("q2", "m", 50, 10, 100, "m1"),
        r("q3", "astar", 100, 0, 0, "m2"),
        r("q3", "m", 20, 0, 40, "m2"),
    ]
    s = summarize(rows)["m"]["overall"]
    # m1's build of 100 is shared by its two queries: 50 + 10 + 50; m2 has one query: 20 + 40.
    assert s["ops_all_geo"] == pytest.approx((110 * 110 * 60) ** (1 / 3))
    assert s["ops_total_geo"] == pytest.approx((60 * 60 * 20) ** (1 / 3))
    assert summarize(rows)["astar"]["overall"]["ops_all_geo"] == pytest.approx(100.0)


def test_bench_out_that_cannot_be_a_folder_is_one_line(tmp_path):
    data = tmp_path / "data"
    _write_queries(data)
    (tmp_path / "afile").write_text("mine")
    for out in (tmp_path / "afile", tmp_path / "afile" / "x"):
        proc = mmp("bench", "--dataset", str(data), "--out", str(out), timeout=60)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert (tmp_path / "afile").read_text() == "mine"
