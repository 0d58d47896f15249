"""Building a planner: which stages a method gets, which options it refuses,
and how a model spec becomes a client (key variable, cache, replay, limiter).

Every refusal is checked by its exact one-line message; every wiring by its
effect on a real HTTP server on loopback (the requests it sees, or does not).
Also here: what the LLM stage notes about a reply (cut, rounded, over budget)
and which of several lists in a reply it takes (docs/design.md section 6).
"""

import threading

import pytest

from mmp_astar.errors import CacheMiss, InputError, ModelOutputError, PromptTooLarge
from mmp_astar.guidance.factories import Endpoint, make_llm_stage, make_vlm_stage
from mmp_astar.guidance.llm import ModelLLM, NoLLM
from mmp_astar.guidance.offline.clearance import ClearanceFilter
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import DEFAULT_ALPHA, DEFAULT_DECAY, Method, Planner
from mmp_astar.guidance.prompts import estimate_tokens, render_llm_prompt
from mmp_astar.guidance.stage_config import StageConfig
from mmp_astar.guidance.vlm import ModelVLM, NoVLM
from mmp_astar.search import check_free

from model_server import FakeModelServer, chat_reply

START, GOAL = (2, 2), (17, 9)


# ------------------------------------------------------------------ stages and options


def test_each_method_gets_the_stages_it_uses():
    astar = Planner(method="astar", llm="custom:never-built", vlm="custom:never-built")
    assert (type(astar.llm), type(astar.vlm), astar.method.alpha) == (NoLLM, NoVLM, 1.0)
    llm = Planner(method="llm-astar", vlm="custom:never-built")
    assert (type(llm.llm), type(llm.vlm), llm.method.alpha) == (CoarseGuide, NoVLM, 1.0)
    mmp = Planner()  # the default method, offline stages
    # The paper's alpha (Sec. 4.1), written out: the default is that value, not whatever the constant says.
    assert (mmp.method.name, type(mmp.llm), type(mmp.vlm), mmp.method.alpha) == (
        "mmp-astar",
        CoarseGuide,
        ClearanceFilter,
        0.7,
    )
    named = Planner(method="mmp-astar", llm="none", vlm="none")
    assert (type(named.llm), type(named.vlm)) == (NoLLM, NoVLM)
    # Decay: the paper's per-switch alpha^k (Algorithm 1) for every method (for LLM-A*, alpha 1, it cannot matter).
    assert [Planner(method=m).method.decay for m in ("astar", "llm-astar", "mmp-astar")] == [
        "per-switch",
        "per-switch",
        "per-switch",
    ]
    progress = Method("mmp-astar@0.7/progress", "mmp-astar", decay="progress")
    assert Planner(method=progress).method.decay == "progress"
    assert (DEFAULT_ALPHA, DEFAULT_DECAY) == (0.7, "per-switch")


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"method": "dijkstra"}, "method 'dijkstra' is not one of astar, llm-astar, mmp-astar"),
        ({"snap_radius": -1}, "snap radius must be >= 0"),
        ({"compat": "llm-astar", "snap_radius": 2}, "snapping waypoints is not part of compat mode llm-astar"),
    ],
)
def test_refused_planner_options(kwargs, message):
    with pytest.raises(InputError) as err:
        Planner(**kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"kind": "llm-astar", "alpha": 0.5}, "llm-astar is alpha = 1; use mmp-astar for a decaying alpha"),
        ({"kind": "wastar", "alpha": 0.5}, "wastar is alpha = 1; use mmp-astar for a decaying alpha"),
        ({"kind": "mmp-astar", "alpha": 0.0}, "alpha=0.0 must be within (0, 1]"),
        ({"kind": "mmp-astar", "alpha": 1.5}, "alpha=1.5 must be within (0, 1]"),
    ],
)
def test_a_method_refuses_an_alpha_it_cannot_search_with(kwargs, message):
    with pytest.raises(InputError) as err:
        Method("m", **kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize("name", ["alpha", "decay"])
def test_alpha_and_decay_are_the_methods_not_the_planners(name):
    value = 0.5 if name == "alpha" else "progress"
    with pytest.raises(TypeError) as err:
        Planner(method="mmp-astar", **{name: value})
    assert str(err.value) == (
        f"{name} is set on the Method (Method(name, 'mmp-astar', {name}={'A' if name == 'alpha' else 'D'}), "
        f"or the name mmp-astar{'@A' if name == 'alpha' else '/D'}), not on the Planner"
    )


def test_alpha_one_is_accepted():
    assert Method("mmp-astar@1", "mmp-astar", alpha=1.0).alpha == 1.0
    assert Planner(method=Method("mmp-astar@1", "mmp-astar", alpha=1.0)).method.alpha == 1.0
    assert Method("llm-astar", "llm-astar", alpha=1.0).alpha == 1.0


@pytest.mark.parametrize(
    "point,message",
    [
        ((20, 5), "start (20, 5) is outside the 20 x 12 map"),
        ((5, 12), "start (5, 12) is outside the 20 x 12 map"),
        ((-1, 5), "start (-1, 5) is outside the 20 x 12 map"),
        ((5, -1), "start (5, -1) is outside the 20 x 12 map"),
        ((9, 3), "start (9, 3) is on a blocked cell"),
        ((1,), "start must be an (x, y) pair of integers, got (1,)"),
        ("ab", "start must be an (x, y) pair of integers, got 'ab'"),
        (("5", 3), "start must be an (x, y) pair of integers, got ('5', 3)"),
        ((2.5, 3), "start must be an (x, y) pair of integers, got (2.5, 3)"),
        ((True, 3), "start must be an (x, y) pair of integers, got (True, 3)"),
        ((float("inf"), 3), "start must be an (x, y) pair of integers, got (inf, 3)"),
    ],
)
def test_endpoints_are_checked_with_one_line(wall_scene, point, message):
    with pytest.raises(InputError) as err:
        check_free(wall_scene, point, "start")
    assert str(err.value) == message


def test_endpoints_on_the_last_row_and_column():
    import numpy as np

    from mmp_astar.maps import Scene

    scene = Scene.from_array(np.zeros((4, 6), bool))  # no border added: every cell free
    assert check_free(scene, (5, 3), "goal") == (5, 3)
    assert check_free(scene, (0, 0), "goal") == (0, 0)
    assert check_free(scene, (np.int64(5), 3.0), "goal") == (5, 3)  # whole floats, as JSON may give


def test_astar_reports_no_stages_and_its_total_is_its_search(wall_scene):
    r = Planner(method="astar").plan(wall_scene, START, GOAL)
    assert (r.llm, r.vlm, r.alpha) == ("none", "none", 1.0)
    assert set(r.timings) == {"search_s", "total_s"} and r.timings["total_s"] == r.timings["search_s"]


def test_a_compat_planner_refuses_a_map_loaded_without_compat(wall_scene):
    with pytest.raises(InputError) as err:
        Planner(method="llm-astar", compat="llm-astar").plan(wall_scene, START, GOAL)
    assert str(err.value) == (
        "wall.json was loaded with compat 'off', searched with compat 'llm-astar': load it with compat='llm-astar'"
    )


def test_compat_fallbacks_and_filter_are_named(wall_scene_compat):
    from mmp_astar.guidance.stages import Proposal

    scene = wall_scene_compat

    class Given:
        name = "given"

        def __init__(self, points):
            self.points = points

        def propose(self, scene, start, goal):
            if self.points is None:
                raise ModelOutputError("no usable waypoint list in the LLM reply")
            return Proposal(self.points)

    failed = Planner(method="llm-astar", llm=Given(None), compat="llm-astar").plan(scene, START, GOAL)
    assert failed.fallbacks == [
        "llm failed (ModelOutputError: no usable waypoint list in the LLM reply) -> goal as target (compat llm-astar)"
    ]
    # The published code's filter drops points on a barrier or off the map.
    # (5, 10) is free but outside its strict interior 1 < y < H - 2 (docs/design.md section 5).
    r = Planner(method="llm-astar", llm=Given([(5, 9), (9, 4), (40, 40), (5, 10)]), compat="llm-astar").plan(
        scene, START, GOAL
    )
    assert r.llm_waypoints == [(5, 9)]
    assert r.dropped == [((9, 4), "llm-astar filter"), ((40, 40), "llm-astar filter"), ((5, 10), "llm-astar filter")]
    empty = Planner(method="llm-astar", llm=Given([(9, 4)]), compat="llm-astar").plan(scene, START, GOAL)
    assert empty.fallbacks == ["no usable LLM waypoints -> goal as target (compat llm-astar)"]


def test_documented_defaults():
    with FakeModelServer() as server:
        client = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url)).client
        llm, vlm = ModelLLM(client), ModelVLM(client)
        assert (llm.prompt, llm.include_size, vlm.size) == ("standard", False, 768)


# ------------------------------------------------------------------ specs to clients


def test_spec_names_pick_the_stage():
    assert type(make_llm_stage(None)) is CoarseGuide and type(make_llm_stage(" none ")) is NoLLM
    assert type(make_vlm_stage(None)) is ClearanceFilter and type(make_vlm_stage("none")) is NoVLM
    oracle = make_llm_stage("oracle:exact:1")
    assert type(oracle).__module__ == "mmp_astar.guidance.oracles"
    with pytest.raises(InputError):
        make_llm_stage("oracle:nonsense")


def test_a_prompt_variant_reaches_the_model(wall_scene):
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        stage = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url, prompt="cot"))
        stage.propose(wall_scene, START, GOAL)
        [req] = server.chat_requests
    assert req.json["messages"][-1]["content"] == render_llm_prompt("cot", wall_scene, START, GOAL).text
    assert (stage.name, stage.client.provider, stage.client.model) == ("custom:m", "custom", "m")


def test_the_key_comes_from_the_named_variable(wall_scene, monkeypatch):
    monkeypatch.setenv("MMP_TEST_KEY", "sk-test-0123456789abcdef")
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url, key_env="MMP_TEST_KEY")).propose(
            wall_scene, START, GOAL
        )
        [req] = server.chat_requests
    assert req.headers.get("Authorization") == "Bearer sk-test-0123456789abcdef"


def test_a_cache_answers_the_second_call_and_replay_reads_it_only(wall_scene, tmp_path):
    cache = str(tmp_path / "replies.sqlite")
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        live = StageConfig("custom:m", "llm", base_url=server.base_url, cache=cache)
        recorded = live.replace(spec="replay:custom:m")
        first = make_llm_stage(live).propose(wall_scene, START, GOAL)
        again = make_llm_stage(live).propose(wall_scene, START, GOAL)
        assert len(server.chat_requests) == 1 and (first.usage["cached"], again.usage["cached"]) == (False, True)
        replayed = make_llm_stage(StageConfig("replay:custom:m", "llm", base_url=server.base_url, cache=cache)).propose(
            wall_scene, START, GOAL
        )
        assert len(server.chat_requests) == 1
        assert replayed.waypoints == first.waypoints and replayed.usage["cached"] is True
        # cache "off" is no cache: every call reaches the server.
        off = live.replace(cache="off")
        make_llm_stage(off).propose(wall_scene, START, GOAL)
        make_llm_stage(off).propose(wall_scene, START, GOAL)
        assert len(server.chat_requests) == 3
    # Replay of a query the cache never saw: a miss, never a request.
    with pytest.raises(CacheMiss):
        make_llm_stage(recorded).propose(wall_scene, (3, 3), GOAL)
    replay = make_llm_stage(recorded)
    assert (replay.client.provider, replay.client.model, replay.name) == ("custom", "m", "replay:custom:m")
    with pytest.raises(InputError) as err:
        make_llm_stage("replay:custom:m")
    assert str(err.value) == "replay needs a response cache: give --cache PATH"


def test_replay_of_a_known_provider_keeps_its_name_and_needs_no_key(tmp_path, monkeypatch):
    from mmp_astar.guidance.cache import ResponseCache

    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    ResponseCache(str(tmp_path / "c.sqlite")).close()
    stage = make_llm_stage(StageConfig("replay:openai:gpt-4o", "llm", cache=str(tmp_path / "c.sqlite")))
    assert (stage.client.provider, stage.client.model) == ("openai", "gpt-4o")
    # Replay names the endpoint the replies came from (no request goes there).
    assert stage.client.base_url == "https://api.openai.com/v1"
    # An unknown provider has no base URL to name, and the endpoint is part of every key.
    with pytest.raises(InputError) as err:
        make_llm_stage(StageConfig("replay:my-server:m", "llm", cache=str(tmp_path / "c.sqlite")))
    assert str(err.value) == (
        "--llm replay:my-server:m: provider 'my-server' has no preset base URL; give the one "
        "its replies were recorded from (--llm-base-url URL): cache keys include the endpoint"
    )
    with pytest.raises(InputError, match="--vlm-base-url"):
        make_vlm_stage(StageConfig("replay:my-server:v", "vlm", cache=str(tmp_path / "c.sqlite")))


def test_a_shared_limiter_bounds_the_stage(wall_scene):
    class CountingLimiter:
        def __init__(self):
            self.entered, self._lock = 0, threading.Lock()

        def __enter__(self):
            with self._lock:
                self.entered += 1

        def __exit__(self, *exc):
            return False

    limiter = CountingLimiter()
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url), Endpoint(limiter=limiter)).propose(
            wall_scene, START, GOAL
        )
    assert limiter.entered == 1


# ------------------------------------------------------------------ what the LLM stage notes


def llm_reply(wall_scene, text, finish_reason="stop", **stage_options):
    with FakeModelServer(responder=lambda req: chat_reply(text, finish_reason=finish_reason)) as server:
        stage = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url, **stage_options))
        return stage.propose(wall_scene, START, GOAL), server.chat_requests


def test_a_cut_reply_keeps_its_complete_points_and_says_so(wall_scene):
    p, _ = llm_reply(wall_scene, "[[5, 10], [12, 2], [1", finish_reason="length")
    assert p.waypoints == [(5, 10), (12, 2)]
    assert p.note == "reply cut at the token limit; the path list was cut off; its complete points were kept"
    assert p.usage["finish_reason"] == "length"


def test_rounded_coordinates_are_noted(wall_scene):
    p, _ = llm_reply(wall_scene, "[[5.4, 9.6], [12, 2]]")
    assert (p.waypoints, p.note) == ([(5, 10), (12, 2)], "non-integer coordinates rounded to cells")


def test_of_several_lists_the_last_that_joins_this_querys_start_or_goal_is_taken(wall_scene):
    # A starts at the start, B ends at the goal, C touches neither: B, the last that joins.
    p, _ = llm_reply(wall_scene, "A [[2, 2], [5, 10]] B [[12, 2], [17, 9]] C [[3, 3], [4, 4]]")
    assert p.waypoints == [(12, 2), (17, 9)]
    # B ends at the goal, A starts at the start and comes later: A.
    p, _ = llm_reply(wall_scene, "B [[12, 2], [17, 9]] A [[2, 2], [5, 10]] C [[3, 3], [4, 4]]")
    assert p.waypoints == [(2, 2), (5, 10)]


def test_a_new_path_for_a_worked_example_is_not_the_answer(wall_scene):
    # Demonstration 1 of the standard prompt runs (6, 6) -> (44, 24); a reply
    # that answers it anew (a path the prompt never showed) answers the wrong query.
    text = "Start Point: [6, 6]\nGoal Point: [44, 24]\nGenerated Path: [[6, 6], [20, 20], [44, 24]]"
    with pytest.raises(ModelOutputError):
        llm_reply(wall_scene, text)


def test_the_prompt_budget_is_a_ceiling_not_a_floor(wall_scene):
    tokens = estimate_tokens(render_llm_prompt("standard", wall_scene, START, GOAL).text)
    p, sent = llm_reply(wall_scene, "[[5, 10], [12, 2]]")
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        client = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url)).client
        assert ModelLLM(client, max_prompt_tokens=tokens).propose(wall_scene, START, GOAL).waypoints
        with pytest.raises(PromptTooLarge) as err:
            ModelLLM(client, max_prompt_tokens=tokens - 1).propose(wall_scene, START, GOAL)
        assert len(server.chat_requests) == 1  # the refused prompt was never sent
    assert str(err.value) == (
        f"the prompt is about {tokens} tokens, over the budget of {tokens - 1}; the LLM was not called"
    )


def test_a_reply_cut_at_the_token_limit_says_so_when_it_holds_no_list(wall_scene):
    with pytest.raises(ModelOutputError) as err:
        llm_reply(wall_scene, "Let me think about the barriers first", finish_reason="length")
    assert str(err.value) == (
        "no waypoint list [[x, y], ...] found in the LLM reply (the reply was cut at the token limit)"
    )


def test_a_tasks_cache_answers_in_its_mode(wall_scene):
    """A Dask task's clients use bench.tasks.TaskCache (Endpoint.cache): new replies
    are recorded to travel back; replay answers from the handed-over replies only."""
    from mmp_astar.bench.tasks import TaskCache

    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        task = TaskCache()
        task.bind({})
        first = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url), Endpoint(cache=task)).propose(
            wall_scene, START, GOAL
        )
        assert len(server.chat_requests) == 1 and len(task.new) == 1
        handed = TaskCache()
        handed.bind({key: response for key, response, _ in task.new})
        again = make_llm_stage(
            StageConfig("replay:custom:m", "llm", base_url=server.base_url), Endpoint(cache=handed)
        ).propose(wall_scene, START, GOAL)
        assert len(server.chat_requests) == 1 and again.waypoints == first.waypoints
        with pytest.raises(CacheMiss):
            make_llm_stage(
                StageConfig("replay:custom:m", "llm", base_url=server.base_url), Endpoint(cache=handed)
            ).propose(wall_scene, (3, 3), GOAL)


def test_replay_keys_include_the_sampling_settings(wall_scene, tmp_path):
    from mmp_astar.guidance.client import ClientSettings

    cache, warm = str(tmp_path / "c.sqlite"), ClientSettings(temperature=0.5)
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        make_llm_stage(
            StageConfig("custom:m", "llm", base_url=server.base_url, cache=cache), Endpoint(settings=warm)
        ).propose(wall_scene, START, GOAL)
        url = server.base_url
    assert make_llm_stage(
        StageConfig("replay:custom:m", "llm", base_url=url, cache=cache), Endpoint(settings=warm)
    ).propose(wall_scene, START, GOAL).waypoints == [(5, 10), (12, 2)]
    with pytest.raises(CacheMiss):  # the reply was sampled at another temperature
        make_llm_stage(StageConfig("replay:custom:m", "llm", base_url=url, cache=cache)).propose(
            wall_scene, START, GOAL
        )
    replay_vlm = make_vlm_stage(StageConfig("replay:custom:v", "vlm", base_url=url, cache=cache))
    assert (replay_vlm.name, replay_vlm.client.model) == ("replay:custom:v", "v")


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut", "never"])
def test_offline_stages_follow_the_searchs_move_rule(diagonal):
    """Two regions that touch only at a corner (9, 5) / (10, 6): a route exists
    only when diagonal steps may cut corners. The coarse guide and the
    clearance filter a Planner builds must use the search's rule, or they
    guide the search along moves it cannot make."""
    import numpy as np

    from mmp_astar.maps import Scene

    occ = np.zeros((12, 20), bool)
    occ[6:, 9] = True
    occ[:6, 10] = True
    planner = Planner(method="mmp-astar", diagonal=diagonal)
    assert (planner.llm.diagonal, planner.vlm.diagonal) == (diagonal, diagonal)
    result = planner.plan(Scene.from_array(occ), (2, 2), (17, 9))
    reachable = diagonal == "always"
    assert result.search.found is reachable
    note = (
        "llm: goal in sight of the start: no waypoints needed"
        if reachable
        else "llm: goal unreachable from start on the coarse map (block 6): no waypoints"
    )
    assert note in result.notes


def test_bench_stages_follow_the_move_rule():
    from mmp_astar.bench.tasks import PlannerSpec, build_stages

    llm, vlm = build_stages(PlannerSpec(llm="coarse", vlm="clearance", diagonal="no-corner-cut"))
    assert (llm.diagonal, vlm.diagonal) == ("no-corner-cut", "no-corner-cut")
