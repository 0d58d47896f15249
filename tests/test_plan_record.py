"""The record of one planned query (``PlanResult`` and ``mmp plan --json``).

docs/design.md section 9 names the fields; the record is what a user reads to learn what
each stage did, so each field is checked against what the stages were made to
answer, written out by hand, and the search fields against the plain
re-implementation in ``reference_search.py``. Also here: ``seen_by`` (one
guidance, ``guiding.guide_query``'s, seen by another method, as
``plan_query`` gives it to each method of ``mmp plan --compare`` and bench),
the compat wiring and the offline stages' bookkeeping.
"""

import json

import pytest

from mmp_astar.errors import InputError, ModelOutputError
from mmp_astar.guidance.guiding import guide_query
from mmp_astar.guidance.llm import GivenWaypoints, NoLLM
from mmp_astar.guidance.offline.clearance import ClearanceFilter
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import DEFAULT_ALPHA, Method, Planner, PlanResult, plan_query, run_search, seen_by
from mmp_astar.guidance.stages import Proposal, Selection
from mmp_astar.guidance.vlm import NoVLM

from reference_search import blocked_cells, reference_search, schedule_weight

START, GOAL = (2, 2), (17, 9)


@pytest.fixture
def scene(wall_scene):
    return wall_scene


class HandLLM:
    name = "hand-llm"

    def __init__(self, proposal=None, error=None):
        self.proposal, self.error = proposal, error

    def propose(self, scene, start, goal):
        if self.error is not None:
            raise self.error
        return self.proposal


class HandVLM:
    name = "hand-vlm"

    def __init__(self, selection=None, error=None):
        self.selection, self.error, self.seen = selection, error, []

    def select(self, scene, start, goal, candidates):
        self.seen.append(list(candidates))
        if self.error is not None:
            raise self.error
        return self.selection


PROPOSAL = Proposal(
    [(5, 10), (9, 4), (10, 10), (30, 3), (12, 2)],
    reply="raw llm text",
    usage={"prompt_tokens": 10, "completion_tokens": 4},
    guide_operations=5,
    guide_build_operations=50,
    note="hand-made",
    rejected=[((1, 1), "reply list refused: echo")],
)


def test_the_record_of_a_guided_plan_field_by_field(scene):
    vlm = HandVLM(Selection([3, 1, 7], reply="raw vlm text", usage={"prompt_tokens": 99}, note="ignored ids [7]"))
    at_half = Method("mmp-astar", "mmp-astar", alpha=0.5, decay="per-switch")  # as mmp plan --alpha 0.5 names it
    planner = Planner(method=at_half, llm=HandLLM(PROPOSAL), vlm=vlm)
    r = planner.plan(scene, START, GOAL)
    # Validation dropped the blocked (9, 4) and the outside (30, 3); the VLM saw
    # the three left and kept its ids 3 and 1 in its order (7 is no candidate).
    assert vlm.seen == [[(5, 10), (10, 10), (12, 2)]]
    kept = [(12, 2), (5, 10)]
    ref = reference_search(blocked_cells(scene), START, GOAL, kept, 0.5)
    doc = r.to_dict()
    s = r.search
    assert doc == {
        "method": "mmp-astar",
        "found": True,
        "stopped": None,
        "path": [list(p) for p in ref["path"]],
        "length": pytest.approx(ref["length"]),
        "cost": pytest.approx(ref["length"]),  # no costs: every move costs its length
        "operations": ref["operations"],
        "storage": ref["storage"],
        "expansions": s.expansions,
        "peak_open": s.peak_open,
        "target_switches": 2,
        "waypoints": [list(START), [12, 2], [5, 10], list(GOAL)],
        "llm_waypoints": [[5, 10], [10, 10], [12, 2]],
        "vlm_selected": [[12, 2], [5, 10]],
        "dropped_waypoints": [[[1, 1], "reply list refused: echo"], [[9, 4], "blocked"], [[30, 3], "outside"]],
        "fallbacks": [],
        "guide_operations": 5,
        "guide_build_operations": 50,
        "alpha": 0.5,
        "decay": "per-switch",  # the record names the schedule beside alpha
        "compat": "off",
        "heuristic": "euclidean",  # "auto" in reference mode: the paper's
        "llm": "hand-llm",
        "vlm": "hand-vlm",
        "timings": doc["timings"],
        "usage": {"llm": {"prompt_tokens": 10, "completion_tokens": 4}, "vlm": {"prompt_tokens": 99}},
        "replies": {"llm": "raw llm text", "vlm": "raw vlm text"},
        "notes": ["llm: hand-made", "vlm: ignored ids [7]"],
        "calls": {},  # hand-made stages call no endpoint
    }
    assert s.expansions <= s.operations and s.peak_open >= 1
    t = doc["timings"]
    assert set(t) == {"llm_s", "vlm_s", "search_s", "total_s"} and min(t.values()) >= 0
    assert t["total_s"] == pytest.approx(t["llm_s"] + t["vlm_s"] + t["search_s"])
    json.dumps(doc)  # the record is plain JSON
    # The record is a copy: changing it does not change the result.
    doc["fallbacks"].append("x")
    doc["timings"]["llm_s"] = -1
    assert r.fallbacks == [] and r.timings["llm_s"] >= 0


def test_a_search_dropped_waypoint_is_in_the_record_with_its_reason(scene):
    # compat llm-astar takes the LLM's points as they are; none here is blocked,
    # so the record lists the reply's refusals only. A plain plan with a
    # waypoint the search drops (blocked) lists it as "blocked".
    r = Planner(method="llm-astar", llm=HandLLM(Proposal([(5, 10)])), snap_radius=0).plan(scene, START, GOAL)
    r.search_waypoints = [(9, 4), (5, 10)]
    run_search(scene, r, guided=True, options={"mode": "reference"})
    assert r.to_dict()["dropped_waypoints"] == [[[9, 4], "blocked"]]
    assert r.to_dict()["vlm_selected"] is None and r.to_dict()["vlm"] == "none"


def test_snapping_is_noted(scene):
    r = Planner(method="llm-astar", llm=HandLLM(Proposal([(9, 4), (12, 2)])), snap_radius=1).plan(scene, START, GOAL)
    assert r.llm_waypoints[1:] == [(12, 2)] and r.llm_waypoints[0] in ((8, 4), (10, 4))  # the wall's sides
    assert r.notes == ["snapped 1 waypoint(s) to free cells"] and r.dropped == []


def test_failed_stages_keep_their_reply_and_usage(scene):
    llm_error = ModelOutputError("no usable waypoint list in the LLM reply")
    llm_error.reply, llm_error.usage = "garbage", {"prompt_tokens": 7}
    r = Planner(method="mmp-astar", llm=HandLLM(error=llm_error), vlm=HandVLM()).plan(scene, START, GOAL)
    assert (r.replies, r.usage, r.vlm_selected, r.search_waypoints) == (
        {"llm": "garbage"},
        {"llm": {"prompt_tokens": 7}},
        None,
        [],
    )
    # One fallback: "no usable LLM waypoints" is for a reply that parsed but held none.
    assert r.fallbacks == ["llm failed (ModelOutputError: no usable waypoint list in the LLM reply) -> A*"]
    assert "vlm_s" not in r.timings
    vlm_error = ModelOutputError("no id list in the VLM reply")
    vlm_error.reply, vlm_error.usage = "blurry", {"prompt_tokens": 3}
    r = Planner(method="mmp-astar", llm=HandLLM(Proposal([(5, 10)])), vlm=HandVLM(error=vlm_error)).plan(
        scene, START, GOAL
    )
    assert r.replies == {"vlm": "blurry"} and r.usage == {"llm": {}, "vlm": {"prompt_tokens": 3}}
    assert r.vlm_selected == [(5, 10)] and r.search_waypoints == [(5, 10)]
    assert r.fallbacks == ["vlm failed (ModelOutputError: no id list in the VLM reply) -> all LLM waypoints kept"]


@pytest.mark.parametrize(
    "point,message",
    [
        ((-1, 5), "waypoint 2 (-1, 5) is outside the 20 x 12 map"),
        ((20, 5), "waypoint 2 (20, 5) is outside the 20 x 12 map"),
        ((5, -1), "waypoint 2 (5, -1) is outside the 20 x 12 map"),
        ((5, 12), "waypoint 2 (5, 12) is outside the 20 x 12 map"),
    ],
)
def test_given_waypoints_off_the_map_are_a_user_error(scene, point, message):
    with pytest.raises(InputError) as err:
        GivenWaypoints([(5, 10), point]).propose(scene, START, GOAL)
    assert str(err.value) == message


def test_given_waypoints_on_every_edge_and_blocked_are_passed_on(scene):
    points = [(0, 0), (19, 11), (0, 11), (19, 0), (9, 4)]  # the border and the wall: blocked, not outside
    p = GivenWaypoints(points).propose(scene, START, GOAL)
    assert (p.waypoints, p.note) == (points, "waypoints given by the user")


def test_offline_stages_report_their_guides_work(scene):
    direct = CoarseGuide(block=4).propose(scene, START, GOAL, max_waypoints=1)
    guide = CoarseGuide(block=4)
    p = guide.with_max_waypoints(1).propose(scene, START, GOAL)
    assert (p.waypoints, p.guide_operations, p.guide_build_operations, p.note) == (
        direct.waypoints,
        direct.guide_operations,
        direct.guide_build_operations,
        direct.note,
    )
    assert len(p.waypoints) == 1 and all(type(w) is tuple for w in p.waypoints)
    assert len(guide.propose(scene, START, GOAL).waypoints) > 1  # the capped copy left the guide as it was
    # Every query reports its map's one-off build (the metrics count it once per map), built or reused.
    again = guide.with_max_waypoints(1).propose(scene, START, GOAL)
    assert again.guide_build_operations == p.guide_build_operations > 0
    assert again.stats["abstraction_cached"] == 1  # the copies share the guide's per-map builds
    sel = ClearanceFilter().select(scene, START, GOAL, [(5, 10), (9, 4), (12, 2)])
    assert isinstance(sel, Selection) and sel.ids == sorted(sel.ids) and sel.note.startswith("kept ")
    assert NoVLM().select(scene, START, GOAL, [(1, 1), (2, 2)]) == Selection([1, 2], note="no VLM: all kept")
    assert NoLLM().propose(scene, START, GOAL) == Proposal([], note="no LLM")


def test_compat_reaches_the_search_of_guided_methods_only(scene, wall_scene_compat):
    from conftest import WALL_ENV
    from reference_search import llm_astar_blocked

    compat_scene = wall_scene_compat
    blocked = llm_astar_blocked(WALL_ENV)
    wps = [(5, 10), (12, 2)]
    plain = Planner(method="astar", llm=HandLLM(Proposal(wps))).plan(scene, START, GOAL)
    compat = Planner(method="astar", compat="llm-astar").plan(compat_scene, START, GOAL)
    assert compat.search.operations == plain.search.operations == reference_search(blocked, START, GOAL)["operations"]
    # Published LLM-A*: the target list as its code builds it, the goal term doubled.
    for llm_wps in (wps, []):
        r = Planner(method="llm-astar", llm=HandLLM(Proposal(llm_wps)), compat="llm-astar").plan(
            compat_scene, START, GOAL
        )
        ref = reference_search(blocked, START, GOAL, [START, *r.llm_waypoints, GOAL], 1.0, compat=True)
        assert (r.compat, r.search.operations, r.search.storage) == ("llm-astar", ref["operations"], ref["storage"])
    off = Planner(method="llm-astar", llm=HandLLM(Proposal([]))).plan(scene, START, GOAL)
    assert off.search.operations == reference_search(blocked_cells(scene), START, GOAL)["operations"]
    assert off.search.operations != r.search.operations  # compat's doubled goal term changes the search


# ------------------------------------------------------------------ seen_by


def mmp_guidance(scene):
    vlm = HandVLM(Selection([2], reply="vlm says 2", usage={"prompt_tokens": 5}, note="picked"))
    llm = HandLLM(Proposal([(5, 10), (12, 2)], reply="llm says", usage={"prompt_tokens": 9}, note="n"))
    g = guide_query(scene, START, GOAL, llm, vlm)
    g.fallbacks = ["llm: something", "vlm: something else"]
    return g


def test_astar_never_asks_the_stages(scene):
    never = HandLLM(error=AssertionError("A* called the LLM stage")), HandVLM(error=AssertionError("nor the VLM"))
    (a,) = plan_query(scene, START, GOAL, [Method("astar", "astar")], never)
    assert a.search.operations == reference_search(blocked_cells(scene), START, GOAL)["operations"]
    a.search = None
    a.timings = {}
    assert a == PlanResult(
        method="astar", search=None, alpha=1.0, llm="none", vlm="none", start=START, goal=GOAL, compat="off"
    )


def test_llm_astar_sees_none_of_what_the_vlm_did(scene):
    g = mmp_guidance(scene)
    llm = seen_by(g, Method("llm-astar", "llm-astar"))
    assert (llm.method, llm.alpha, llm.llm, llm.vlm, llm.vlm_selected) == ("llm-astar", 1.0, "hand-llm", "none", None)
    assert llm.search_waypoints == [(5, 10), (12, 2)] == llm.llm_waypoints
    assert llm.fallbacks == ["llm: something"]
    assert set(llm.timings) == {"llm_s"} and llm.timings["llm_s"] == g.timings["llm_s"]
    assert (llm.replies, llm.usage, llm.notes) == ({"llm": "llm says"}, {"llm": {"prompt_tokens": 9}}, ["llm: n"])
    run_search(scene, llm, guided=True, options={"mode": "reference"})
    ref = reference_search(blocked_cells(scene), START, GOAL, [(5, 10), (12, 2)], 1.0)
    assert llm.search.operations == ref["operations"]
    # The guidance itself is untouched.
    assert g.vlm_selected == [(12, 2)] and len(g.fallbacks) == 2 and "vlm" in g.replies


def test_mmp_astar_sees_a_copy_at_its_methods_alpha(scene):
    g = mmp_guidance(scene)
    quarter = Method("mmp-astar@0.25/normalised", "mmp-astar", alpha=0.25, decay="normalised")
    m = seen_by(g, quarter)
    assert (m.method, m.alpha, m.decay, m.search_waypoints, m.vlm_selected) == (
        "mmp-astar@0.25/normalised",
        0.25,
        "normalised",
        [(12, 2)],
        [(12, 2)],
    )
    assert (m.fallbacks, m.replies, m.usage, m.notes, m.timings) == (
        g.fallbacks,
        g.replies,
        g.usage,
        g.notes,
        g.timings,
    )
    m.fallbacks.append("x"), m.timings.update(llm_s=-1), m.replies.clear(), m.usage.clear(), m.notes.clear()
    m.search_waypoints.append((1, 1))
    assert len(g.fallbacks) == 2 and g.timings["llm_s"] >= 0 and g.replies and g.usage and g.notes
    assert g.search_waypoints == [(12, 2)]
    m = seen_by(g, quarter)
    run_search(scene, m, guided=True, options={"mode": "reference", "decay": m.decay})
    ref = reference_search(
        blocked_cells(scene), START, GOAL, [(12, 2)], 0.25, weights=schedule_weight("normalised", 0.25)
    )
    assert m.search.operations == ref["operations"]


def test_each_view_takes_its_methods_alpha_and_keeps_the_compat(scene):
    g = mmp_guidance(scene)
    assert seen_by(g, Method("mmp-astar", "mmp-astar")).alpha == DEFAULT_ALPHA
    assert seen_by(g, Method("mmp-astar@0.5", "mmp-astar", alpha=0.5)).alpha == 0.5
    g.compat = "llm-astar"
    assert seen_by(g, Method("llm-astar", "llm-astar")).compat == seen_by(g, Method("m", "mmp-astar")).compat
    assert seen_by(g, Method("llm-astar", "llm-astar")).compat == "llm-astar"


def test_without_a_vlm_stage_mmp_astar_sees_every_llm_waypoint(scene):
    llm = HandLLM(Proposal([(5, 10), (12, 2)]))
    g = guide_query(scene, START, GOAL, llm)  # no VLM stage: llm-astar's guidance
    m = seen_by(g, Method("mmp-astar", "mmp-astar"))
    assert (g.method, m.vlm, m.vlm_selected, m.search_waypoints) == ("llm-astar", "none", None, [(5, 10), (12, 2)])
    assert (m.alpha, m.decay) == (DEFAULT_ALPHA, "per-switch")
