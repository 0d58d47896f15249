"""One query, every method: what each row of results.jsonl says (docs/design.md section 10).

``item_rows`` turns one guidance (the model stages' answer) into one row
per method. The guidance is written out here by hand, so the test knows which
waypoints each method must search with; every row is then checked field by
field against the plain re-implementation in ``reference_search.py`` (counts,
path length), the straight-line geometry of the polyline baselines, and the
bookkeeping rules: which fallbacks and which model time a method carries,
which guide work it is charged.
"""

import math

import pytest

from mmp_astar import _core
from mmp_astar.bench.datasets import Item
from mmp_astar.bench.methods import parse_methods
from mmp_astar.bench.query import item_rows
from mmp_astar.guidance import planner
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import PlanResult
from mmp_astar.guidance.vlm import NoVLM

from reference_search import blocked_cells, reference_search, schedule_weight

START, GOAL = (2, 2), (17, 9)
LLM_WPS = [(5, 10), (10, 10), (12, 2)]  # all free; (5, 10) -> (10, 10) runs through the gap
KEPT = [(5, 10), (12, 2)]  # what the VLM kept


@pytest.fixture
def scene(wall_scene):
    return wall_scene


def guidance(vlm_selected=KEPT, fallbacks=("llm: dropped 1 of 4 candidates", "vlm: kept 2 of 3")):
    return PlanResult(
        method="mmp-astar",
        search=None,
        alpha=0.7,
        llm="llm-model",
        vlm="vlm-model",
        llm_waypoints=list(LLM_WPS),
        vlm_selected=vlm_selected,
        search_waypoints=list(KEPT if vlm_selected is not None else LLM_WPS),
        fallbacks=list(fallbacks),
        timings={"llm_s": 0.25, "vlm_s": 0.5},
        guide_operations=17,
        guide_build_operations=1000,
    )


class HandGuide(CoarseGuide):
    """The model stages' answer, given: in the LLM slot, the guidance
    ``guiding.guide_query`` hands plan_query is ``answer`` (the fixture
    below); records what item_rows asked. A coarse guide in name only, so
    that methods with /wpN get ``others[N]``."""

    def __init__(self, answer, others=None):
        super().__init__()
        self.answer, self.calls, self.others = answer, [], dict(others or {})

    def with_max_waypoints(self, max_waypoints):
        return self.others[max_waypoints]


@pytest.fixture(autouse=True)
def hand_guidance(monkeypatch):
    """plan_query's guidance of a HandGuide is its answer; any other stage runs for real."""
    real = planner.guide_query

    def guide_query(scene, start, goal, llm, vlm=None, **options):
        if not isinstance(llm, HandGuide):
            return real(scene, start, goal, llm, vlm, **options)
        llm.calls.append((scene.name, start, goal))
        return llm.answer

    monkeypatch.setattr(planner, "guide_query", guide_query)


def hand(answer, others=None):
    """The stages (llm, vlm) that guide with ``answer``."""
    return HandGuide(answer, others), NoVLM()


def item_of(scene):
    return Item("g", "q", scene, START, GOAL, qid="g/q", map_id="g/map")


def polyline_length(points):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))


def test_every_row_of_one_query(scene):
    methods = parse_methods(
        "astar,llm-astar,mmp-astar@0.5/per-switch,mmp-astar@0.5/normalised,wastar:1.5,llm-only,llm-vlm-only",
        alpha=0.7,
        sweep=False,
    )
    stages = hand(guidance())
    rows = {r["method"]: r for r in item_rows(item_of(scene), methods, stages, {"diagonal": "always"})}
    assert stages[0].calls == [("wall.json", START, GOAL)]  # one guidance serves every method
    assert list(rows) == [
        "astar",
        "llm-astar",
        "mmp-astar@0.5/per-switch",
        "mmp-astar@0.5/normalised",
        "wastar:1.5",
        "llm-only",
        "llm-vlm-only",
    ]
    blocked = blocked_cells(scene)
    common = {"group": "g", "query": "q", "map": "g/map", "compat": "off"}

    searched = {
        "astar": (reference_search(blocked, START, GOAL), 1.0, "", [], 0, 0, 0.0, ""),
        "llm-astar": (
            reference_search(blocked, START, GOAL, LLM_WPS, 1.0),
            1.0,
            "",
            LLM_WPS,
            17,
            1000,
            250.0,
            "llm: dropped 1 of 4 candidates",
        ),
        "mmp-astar@0.5/per-switch": (
            reference_search(blocked, START, GOAL, KEPT, 0.5),
            0.5,
            "per-switch",
            KEPT,
            17,
            1000,
            750.0,
            "llm: dropped 1 of 4 candidates; vlm: kept 2 of 3",
        ),
        "mmp-astar@0.5/normalised": (
            reference_search(blocked, START, GOAL, KEPT, 0.5, weights=schedule_weight("normalised", 0.5)),
            0.5,
            "normalised",
            KEPT,
            17,
            1000,
            750.0,
            "llm: dropped 1 of 4 candidates; vlm: kept 2 of 3",
        ),
    }
    for name, (ref, alpha, decay, wps, gops, build, model_ms, fallbacks) in searched.items():
        row = rows[name]
        assert {k: row[k] for k in common} == common, name
        assert (row["found"], row["valid"], row["operations"], row["storage"], row["waypoints"]) == (
            True,
            True,
            ref["operations"],
            ref["storage"],
            len(wps),
        ), name
        assert row["length"] == pytest.approx(ref["length"]), name
        assert (
            row["alpha"],
            row["decay"],
            row["guide_operations"],
            row["guide_build_operations"],
            row["model_ms"],
            row["fallbacks"],
        ) == (alpha, decay, gops, build, model_ms, fallbacks), name
        assert row["expansions"] <= row["operations"] and row["search_ms"] >= 0.0
    # The methods are not all one search: guidance changes the counts here.
    assert len({rows[m]["operations"] for m in searched}) >= 3

    wastar = rows["wastar:1.5"]
    direct = _core.search_grid(scene.grid, START, GOAL, [], alpha=1.0, diagonal="always", weight=1.5)
    assert (wastar["operations"], wastar["storage"], wastar["length"]) == (
        direct.operations,
        direct.storage,
        direct.length,
    )
    assert wastar["operations"] != rows["astar"]["operations"]
    assert (
        wastar["alpha"],
        wastar["decay"],
        wastar["guide_operations"],
        wastar["guide_build_operations"],
        wastar["model_ms"],
        wastar["fallbacks"],
        wastar["waypoints"],
    ) == (1.0, "", 0, 0, 0.0, "", 0)

    # Polyline baselines: straight segments start -> waypoints -> goal, no search.
    llm_only, both = rows["llm-only"], rows["llm-vlm-only"]
    # Each is charged what its own stages cost and said, as LLM-A* and MMP-A* are:
    # the LLM-only line never saw the VLM.
    charged = {
        "llm-only": (17, 1000, 250.0, "llm: dropped 1 of 4 candidates"),
        "llm-vlm-only": (17, 1000, 750.0, "llm: dropped 1 of 4 candidates; vlm: kept 2 of 3"),
    }
    for row, pts in ((llm_only, LLM_WPS), (both, KEPT)):
        line = [START, *pts, GOAL]
        valid = all(_core.segment_free(scene.grid, a, b) for a, b in zip(line, line[1:]))
        assert (
            row["found"],
            row["valid"],
            row["waypoints"],
            row["operations"],
            row["storage"],
            row["expansions"],
            row["search_ms"],
        ) == (valid, valid, len(pts), "", "", "", 0.0)
        assert row["length"] == pytest.approx(polyline_length(line))
        assert (row["guide_operations"], row["guide_build_operations"], row["model_ms"], row["fallbacks"]) == charged[
            row["method"]
        ]
    assert llm_only["valid"] is True  # through the gap at y = 10
    assert both["valid"] is False  # (5, 10) -> (12, 2) crosses the wall at x = 9


def test_without_a_vlm_the_vlm_polyline_is_the_llms(scene):
    methods = parse_methods("llm-only,llm-vlm-only,mmp-astar@0.5/per-switch", alpha=0.7, sweep=False)
    rows = item_rows(item_of(scene), methods, hand(guidance(vlm_selected=None, fallbacks=())), {"diagonal": "always"})
    assert rows[0]["length"] == rows[1]["length"] == pytest.approx(polyline_length([START, *LLM_WPS, GOAL]))
    ref = reference_search(blocked_cells(scene), START, GOAL, LLM_WPS, 0.5)
    assert (rows[2]["operations"], rows[2]["waypoints"], rows[2]["fallbacks"]) == (ref["operations"], 3, "")


def test_each_guide_setting_gets_its_own_guidance(scene):
    methods = parse_methods("astar,llm-astar,llm-astar/wp2,mmp-astar/per-switch/wp2", alpha=0.5, sweep=False)
    default, two = HandGuide(guidance()), HandGuide(guidance(vlm_selected=[(12, 2)]))
    two.answer.search_waypoints = [(12, 2)]
    default.others[2] = two
    rows = item_rows(item_of(scene), methods, (default, NoVLM()), {"diagonal": "always"})
    assert len(default.calls) == len(two.calls) == 1
    blocked = blocked_cells(scene)
    assert rows[1]["operations"] == reference_search(blocked, START, GOAL, LLM_WPS, 1.0)["operations"]
    assert rows[2]["operations"] == rows[1]["operations"]  # same LLM answer in both settings here
    assert rows[3]["operations"] == reference_search(blocked, START, GOAL, [(12, 2)], 0.5)["operations"]
    assert rows[3]["waypoints"] == 1


def test_a_blocked_waypoint_is_not_searched_for_and_diagonal_rules_reach_the_search(scene):
    # (9, 4) is on the wall: the target list drops it (docs/design.md section 5).
    answer = guidance()
    answer.search_waypoints = [(9, 4), (12, 2)]
    methods = parse_methods("astar,mmp-astar@0.5/per-switch", alpha=0.7, sweep=False)
    rows = item_rows(item_of(scene), methods, hand(answer), {"diagonal": "no-corner-cut"})
    blocked = blocked_cells(scene)
    ref = reference_search(blocked, START, GOAL, [(12, 2)], 0.5, diagonal="no-corner-cut")
    assert (rows[1]["operations"], rows[1]["waypoints"], rows[1]["valid"]) == (ref["operations"], 1, True)
    plain = reference_search(blocked, START, GOAL, diagonal="no-corner-cut")
    assert (rows[0]["operations"], rows[0]["length"]) == (plain["operations"], pytest.approx(plain["length"]))


def test_compat_is_recorded_and_left_out_of_plain_a_star(scene, wall_scene_compat):
    methods = parse_methods("astar,wastar:2", alpha=0.7, sweep=False)
    with_compat = item_rows(
        item_of(wall_scene_compat), methods, hand(guidance()), {"diagonal": "always", "compat": "llm-astar"}
    )
    without = item_rows(item_of(scene), methods, hand(guidance()), {"diagonal": "always"})
    assert [r["compat"] for r in with_compat] == ["llm-astar", "llm-astar"]
    assert [r["operations"] for r in with_compat] == [r["operations"] for r in without]


def test_a_wrong_answer_from_the_search_is_reported_invalid(scene, monkeypatch):
    """path_valid is the benchmark's own check: a search that returned a path
    through a wall, short of the goal, from elsewhere, or one that cuts a
    corner the diagonal rule forbids, is caught. The search is replaced by
    one that returns a given path with its true counts."""
    real = _core.search_grid
    true_path = real(scene.grid, START, GOAL, [], alpha=1.0, diagonal="always").path
    along_y2 = [(x, 2) for x in range(2, 18)] + [(17, y) for y in range(3, 10)]  # through (9, 2): the wall
    corner = [(2 + i, 2 + i) for i in range(7)] + [(9, 9)] + [(x, 9) for x in range(10, 18)]  # (8, 8) -> (9, 9)
    cases = [
        ("the true path", true_path, "always", True),
        ("through the wall", along_y2, "always", False),
        ("short of the goal", true_path[:-1], "always", False),
        ("from elsewhere", true_path[1:], "always", False),
        ("a corner cut, allowed", corner, "always", True),
        ("a corner cut, forbidden", corner, "no-corner-cut", False),
    ]
    for why, path, diagonal, valid in cases:

        def fake(grid, start, goal, waypoints, **options):
            r = real(grid, start, goal, waypoints, **options)
            kept = (
                "found",
                "length",
                "operations",
                "storage",
                "expansions",
                "waypoints",
                "rekeys",
                "corridor_fallback",
            )
            fields = {k: getattr(r, k) for k in kept}
            return type("Result", (), {**fields, "path": path, "wall_time_s": 0.5})()

        monkeypatch.setattr(_core, "search_grid", fake)
        [row] = item_rows(item_of(scene), parse_methods("astar", alpha=0.7, sweep=False), None, {"diagonal": diagonal})
        assert (row["found"], row["valid"], row["search_ms"]) == (True, valid, 500.0), why


def test_an_unreachable_goal(tmp_path):
    import json

    from mmp_astar import load_maps

    path = tmp_path / "boxed.json"
    # The goal (6, 6) is boxed in by four barriers.
    path.write_text(
        json.dumps(
            {
                "range_x": [0, 10],
                "range_y": [0, 10],
                "start": [1, 1],
                "goal": [6, 6],
                "horizontal_barriers": [[5, 5, 7], [7, 5, 7]],
                "vertical_barriers": [[5, 5, 7], [7, 5, 7]],
            }
        )
    )
    boxed = load_maps(str(path))[0]
    item = Item("g", "q", boxed, (1, 1), (6, 6), qid="g/q", map_id="m")
    [row] = item_rows(item, parse_methods("astar", alpha=0.7, sweep=False), None, {"diagonal": "always"})
    assert (row["found"], row["valid"], row["length"], row["waypoints"]) == (False, False, "", 0)
    assert row["operations"] == reference_search(blocked_cells(boxed), (1, 1), (6, 6))["operations"]


@pytest.mark.parametrize(
    "timings,llm_ms,mmp_ms", [({"llm_s": 0.25}, 250.0, 250.0), ({}, 0.0, 0.0), ({"vlm_s": 0.5}, 0.0, 500.0)]
)
def test_model_time_counts_the_stages_that_ran(scene, timings, llm_ms, mmp_ms):
    answer = guidance()
    answer.timings = dict(timings)
    rows = item_rows(
        item_of(scene),
        parse_methods("llm-astar,mmp-astar,llm-only,llm-vlm-only", alpha=0.7, sweep=False),
        hand(answer),
        {"diagonal": "always"},
    )
    # The LLM-only line is charged the LLM's time, as LLM-A* is; the LLM+VLM line both stages'.
    assert [r["model_ms"] for r in rows] == [llm_ms, mmp_ms, llm_ms, mmp_ms]


def test_without_a_diagonal_option_the_search_and_the_check_both_allow_diagonals(scene):
    [row] = item_rows(item_of(scene), parse_methods("astar", alpha=0.7, sweep=False), None, {})
    ref = reference_search(blocked_cells(scene), START, GOAL)
    assert (row["valid"], row["operations"], row["length"]) == (True, ref["operations"], pytest.approx(ref["length"]))
