"""The benchmark's metrics (docs/design.md section 10) on hand-built rows, entry by entry:
every ratio per_query_ratios gives, the cases where a ratio is undefined,
and the means. Expected values are worked out by hand in the comments."""

import math

import pytest

from mmp_astar.bench.metrics import _is_num, geometric_mean, per_query_ratios, summarize

from run_helpers import bench_row


def row(qid, method, ops, storage, length, valid, *, guide=0, build=0, group="G", query=None, mp=None):
    base = bench_row(group, query or qid, method, ops, storage, length, valid, guide=guide, model_ms=2.0)
    return {**base, "qid": qid, "map": mp or qid, "guide_build_operations": build}


KEYS = ("ops", "ops_total", "ops_all", "build", "storage", "length", "valid", "failed")


def entry(e):
    return {k: e[k] for k in KEYS}


def test_every_entry_by_hand():
    rows = [
        # q1: A* 200 ops, 400 storage, length 10; m: 50 ops + 30 guide, build 100 on its own map.
        row("a/q", "astar", 200, 400, 10.0, True),
        row("a/q", "m", 50, 100, 12.0, True, guide=30, build=100),
        # Same query name in another folder of the group: told apart by qid.
        row("b/q", "astar", 100, 100, 5.0, True, query="q"),
        row("b/q", "m", 100, 50, 5.0, True, query="q"),
        # Start == goal: both lengths 0, the relative length is 100 %.
        row("c", "astar", 1, 1, 0.0, True),
        row("c", "m", 1, 1, 0.0, True),
        # The method fails: no length ratio, but operations and storage still count.
        row("d", "astar", 10, 10, 3.0, True),
        row("d", "m", 20, 5, "", False),
        # A polyline baseline: no search, no operation or storage ratio.
        row("a/q", "poly", "", "", 11.0, True),
    ]
    r = per_query_ratios(rows)
    m = r["m"]
    assert set(m) == {("G", "a/q"), ("G", "b/q"), ("G", "c"), ("G", "d")}
    assert entry(m[("G", "a/q")]) == {
        "ops": 25.0,
        "ops_total": 40.0,
        "ops_all": 90.0,
        "build": 50.0,
        "storage": 25.0,
        "length": 120.0,
        "valid": True,
        "failed": False,
    }
    assert entry(m[("G", "b/q")]) == {
        "ops": 100.0,
        "ops_total": 100.0,
        "ops_all": 100.0,
        "build": 0.0,
        "storage": 50.0,
        "length": 100.0,
        "valid": True,
        "failed": False,
    }
    assert entry(m[("G", "c")])["length"] == 100.0
    assert entry(m[("G", "d")]) == {
        "ops": 200.0,
        "ops_total": 200.0,
        "ops_all": 200.0,
        "build": 0.0,
        "storage": 50.0,
        "length": None,
        "valid": False,
        "failed": True,
    }
    assert entry(r["poly"][("G", "a/q")]) == {
        "ops": None,
        "ops_total": None,
        "ops_all": None,
        "build": None,
        "storage": None,
        "length": 110.0,
        "valid": True,
        "failed": False,
    }


def test_lengths_need_both_paths_valid():
    rows = [
        row("q", "astar", 10, 10, 4.0, False),
        row("q", "m", 10, 10, 4.0, True),
        row("z", "astar", 10, 10, 0.0, True),
        row("z", "m", 10, 10, 0.0, False),
        row("y", "astar", 10, 10, 0.0, False),
        row("y", "m", 10, 10, 0.0, True),
    ]
    m = per_query_ratios(rows)["m"]
    assert [m[("G", q)]["length"] for q in ("q", "z", "y")] == [None, None, None]


def test_a_length_of_zero_against_a_positive_one_is_not_100():
    rows = [
        row("q", "astar", 10, 10, 2.0, True),
        row("q", "m", 10, 10, 0.0, True),
        row("p", "astar", 10, 10, 0.0, True),
        row("p", "m", 10, 10, 1.0, True),
    ]
    m = per_query_ratios(rows)["m"]
    assert m[("G", "q")]["length"] == 0.0  # 0 / 2: a defined ratio
    assert m[("G", "p")]["length"] is None  # 1 / 0: undefined


def test_non_numeric_counts_give_no_ratio_even_when_astar_has_them():
    rows = [row("q", "astar", 10, 10, 1.0, True), row("q", "m", "", "", 1.0, True)]
    e = per_query_ratios(rows)["m"][("G", "q")]
    assert (e["ops"], e["storage"]) == (None, None)
    assert not _is_num("") and not _is_num(True) and _is_num(3) and _is_num(2.5)


def test_geometric_mean():
    assert geometric_mean([1.0, 4.0]) == pytest.approx(2.0)
    assert geometric_mean([1.0]) == pytest.approx(1.0)  # 1 is a positive value
    assert geometric_mean([]) is None
    for bad in ([0.0, 4.0], [-1.0]):
        with pytest.raises(ValueError, match="^geometric mean needs positive values$"):
            geometric_mean(bad)


def test_stats_with_ratios_below_one_percent():
    rows = [
        row("q", "astar", 1000, 1000, 1.0, True),
        row("q", "m", 5, 5, 1.0, True, build=3000),
        row("p", "astar", 10, 10, 1.0, True),
        row("p", "m", 20, 20, 1.0, True, build=0),
    ]
    s = summarize(rows)["m"]["overall"]
    # Ratios 0.5 % and 200 %: geometric mean 10 %.
    assert s["ops_geo"] == pytest.approx(10.0) and s["storage_geo"] == pytest.approx(10.0)
    # Build ratios 300 % and 0 %: the arithmetic mean is defined, the geometric one is not.
    assert s["build_mean"] == pytest.approx(150.0) and s["build_geo"] is None
    assert s["ops_all_geo"] == pytest.approx(math.sqrt(300.5 * 200.0))
    assert (s["search_ms"], s["model_ms"]) == (1.0, 2.0)
