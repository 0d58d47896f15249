"""The failure policy (docs/design.md section 6), one case each, against a real model
server on 127.0.0.1: what the result holds when a stage fails, checked
against an independent plain A* (the core with no waypoints) and the
waypoints the stage should have left. A replay-cache miss is an error."""

from __future__ import annotations

from pathlib import Path

import pytest

import mmp_astar
from mmp_astar.errors import CacheMiss
from mmp_astar.guidance.cache import ResponseCache
from mmp_astar.guidance.client import ClientSettings
from mmp_astar.guidance.factories import Endpoint, make_llm_stage, make_vlm_stage
from mmp_astar.guidance.llm import GivenWaypoints
from mmp_astar.guidance.planner import DEFAULT_DECAY, Method, Planner
from mmp_astar.guidance.stage_config import StageConfig

from model_server import FakeModelServer, Reply, chat_reply, has_images

DEMO = Path(__file__).resolve().parents[1] / "examples" / "demo_scene.json"
QUICK = ClientSettings(
    connect_timeout_s=1.0, read_timeout_s=1.0, total_timeout_s=1.0, max_retries=0, max_retry_time_s=1.5
)
LLM_OK = "Generated Path: [[4, 55], [14, 12], [40, 10], [95, 4]]"


@pytest.fixture(scope="module")
def demo():
    return mmp_astar.load_map(str(DEMO))


def plan(demo, responder, *, vlm=True, settings=QUICK, script=()):
    start, goal, _ = demo.queries[0]
    with FakeModelServer(list(script), responder=responder) as server:
        ep = Endpoint(settings=settings)
        url = server.base_url
        planner = Planner(
            method="mmp-astar",  # the paper's alpha 0.7
            llm=make_llm_stage(StageConfig("custom:l", "llm", base_url=url), ep),
            vlm=make_vlm_stage(StageConfig("custom:v", "vlm", base_url=url, size=64), ep) if vlm else "none",
        )
        result = planner.plan(demo, start, goal)
        requests = server.chat_requests
    return result, requests


def assert_plain_astar(demo, r):
    start, goal, _ = demo.queries[0]
    a = mmp_astar.search(demo.grid, start, goal, mode="reference")  # the Planner's mode
    assert r.waypoints == [start, goal]
    assert (r.search.operations, r.search.storage, r.search.path) == (a.operations, a.storage, a.path)


def test_no_usable_llm_waypoint_is_plain_astar(demo):
    # Every point is on a wall or outside the map: validation drops them all.
    blocked = [(x, y) for y in range(demo.height) for x in range(demo.width) if demo.occupancy[y, x]][:3]
    text = "Generated Path: " + str([list(p) for p in blocked] + [[500, 500], [-3, 2]])
    r, reqs = plan(demo, lambda q: chat_reply(text), vlm=True)
    assert r.fallbacks == ["no usable LLM waypoints -> A*"]
    assert r.llm_waypoints == [] and len(r.dropped) == 5
    assert not any(has_images(q) for q in reqs)  # no VLM call for nothing to judge
    assert_plain_astar(demo, r)


def test_vlm_keeping_nothing_is_plain_astar(demo):
    def answer(q):
        return chat_reply('{"selected_waypoints": [], "final_reasoning": "all bad"}' if has_images(q) else LLM_OK)

    r, _ = plan(demo, answer)
    assert r.fallbacks == ["vlm kept no waypoint -> A*"]
    assert r.llm_waypoints == [(14, 12), (40, 10)] and r.vlm_selected == []
    assert_plain_astar(demo, r)


@pytest.mark.parametrize(
    "reply, error",
    [
        (Reply(404, {"error": {"message": "no such model"}}), "EndpointError"),
        (Reply(401, {"error": {"message": "bad key"}}), "AuthError"),
        (Reply(200, b"{}", delay_s=10), "EndpointTimeout"),
        (Reply(200, b"<html>not json</html>"), "EndpointError"),
    ],
)
def test_llm_endpoint_failures_are_plain_astar(demo, reply, error):
    r, reqs = plan(demo, lambda q: reply)
    [fallback] = r.fallbacks
    assert fallback.startswith(f"llm failed ({error}:") and fallback.endswith("-> A*"), fallback
    assert r.llm_waypoints == [] and r.vlm_selected is None
    assert len(reqs) == 1  # no VLM call after a failed LLM
    assert_plain_astar(demo, r)


@pytest.mark.parametrize(
    "vlm_reply",
    [
        "I like waypoint three best.",  # no selection at all
        '{"selected_waypoints": "all of them"}',  # wrong type
    ],
)
def test_garbage_vlm_reply_keeps_every_llm_waypoint(demo, vlm_reply):
    def answer(q):
        return chat_reply(vlm_reply if has_images(q) else LLM_OK)

    r, _ = plan(demo, answer)
    [fallback] = r.fallbacks
    assert fallback.startswith("vlm failed (ModelOutputError:") and fallback.endswith("all LLM waypoints kept")
    assert r.vlm_selected == [(14, 12), (40, 10)]
    start, goal, _ = demo.queries[0]
    direct = mmp_astar.search(
        demo.grid, start, goal, waypoints=[(14, 12), (40, 10)], alpha=0.7, decay=DEFAULT_DECAY, mode="reference"
    )
    assert r.waypoints == [start, (14, 12), (40, 10), goal]
    assert (r.search.operations, r.search.path) == (direct.operations, direct.path)
    assert r.replies["vlm"] == vlm_reply


def test_vlm_replay_miss_is_an_error_not_a_fallback(demo, tmp_path):
    cache = tmp_path / "c.sqlite"
    ResponseCache(str(cache), mode="rw")  # an empty cache file
    start, goal, _ = demo.queries[0]
    config = StageConfig("replay:custom:v", "vlm", base_url="http://127.0.0.1:9/v1", cache=str(cache), size=64)
    planner = Planner(
        method="mmp-astar",
        llm=GivenWaypoints([(14, 12), (40, 10)]),
        vlm=make_vlm_stage(config, Endpoint(settings=QUICK)),
    )
    with pytest.raises(CacheMiss):
        planner.plan(demo, start, goal)


def _nearest_free(demo, p, r):
    best = None
    for y in range(demo.height):
        for x in range(demo.width):
            if not demo.occupancy[y, x] and max(abs(x - p[0]), abs(y - p[1])) <= r:
                key = ((x - p[0]) ** 2 + (y - p[1]) ** 2, x, y)
                best = key if best is None or key < best else best
    return best[1:]


def test_the_record_of_a_guided_plan(demo):
    """What a result says about its stages: names, timings, usage, notes, and
    the snap radius reaching the validation (mutants in guiding.guide_query
    that the fallback tests do not see)."""
    start, goal, _ = demo.queries[0]
    wall = next(
        (x, y)
        for y in range(5, demo.height - 5)
        for x in range(5, demo.width - 5)
        if demo.occupancy[y, x] and not demo.occupancy[y, x + 1]
    )
    snapped_to = _nearest_free(demo, wall, 2)
    text = f"Generated Path: [[14, 12], [{wall[0]}, {wall[1]}], [40, 10]]"

    def answer(q):
        return chat_reply('{"selected_waypoints": [1, 2, 3], "final_reasoning": "ok"}' if has_images(q) else text)

    with FakeModelServer(responder=answer) as server:
        ep = Endpoint(settings=QUICK)
        url = server.base_url
        planner = Planner(
            method=Method("mmp-astar", "mmp-astar", alpha=0.7),
            llm=make_llm_stage(StageConfig("custom:l", "llm", base_url=url), ep),
            vlm=make_vlm_stage(StageConfig("custom:v", "vlm", base_url=url, size=64), ep),
            snap_radius=2,
        )
        r = planner.plan(demo, start, goal)
    assert (r.method, r.llm, r.vlm, r.alpha) == ("mmp-astar", "custom:l", "custom:v", 0.7)
    assert r.llm_waypoints == [(14, 12), snapped_to, (40, 10)]
    assert "snapped 1 waypoint(s) to free cells" in r.notes
    assert set(r.timings) == {"llm_s", "vlm_s", "search_s", "total_s"}
    assert all(0.0 <= t < 60.0 for t in r.timings.values())
    assert r.timings["total_s"] == pytest.approx(r.timings["llm_s"] + r.timings["vlm_s"] + r.timings["search_s"])
    want = {"prompt_tokens": 11, "completion_tokens": 7, "cached": False}
    assert r.usage == {"llm": {**want, "finish_reason": "stop"}, "vlm": want}
    assert r.guide_operations == 0 and r.fallbacks == []
    coarse = Planner(method="llm-astar").plan(demo, start, goal)
    assert coarse.llm == "coarse" and coarse.vlm == "none" and coarse.guide_operations > 0
    astar = Planner(method="astar").plan(demo, start, goal)
    assert (astar.method, astar.llm, astar.vlm, astar.alpha) == ("astar", "none", "none", 1.0)
    assert set(astar.timings) == {"search_s", "total_s"}


@pytest.mark.parametrize("which", ["start", "goal"])
def test_bad_endpoints_are_named(demo, which):
    start, goal, _ = demo.queries[0]
    wall = next((x, y) for y in range(demo.height) for x in range(demo.width) if demo.occupancy[y, x])
    args = (wall, goal) if which == "start" else (start, wall)
    with pytest.raises(mmp_astar.InputError) as info:
        Planner(method="astar").plan(demo, *args)
    assert str(info.value) == f"{which} ({wall[0]}, {wall[1]}) is on a blocked cell"
