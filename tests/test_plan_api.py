"""The one planning API (docs/design.md section 2): ``plan_query`` derives
the stages its methods need from what it is given and refuses, in one line,
what is set elsewhere (a method's alpha and decay are its ``Method``'s, a
stage's settings its ``StageConfig``'s); ``Planner`` is ``plan_query`` with
one method and its stages built once."""

import pytest

import mmp_astar
from mmp_astar.errors import InputError
from mmp_astar.guidance.factories import Endpoint, make_llm_stage, make_vlm_stage
from mmp_astar.guidance.llm import GivenWaypoints
from mmp_astar.guidance.planner import METHODS, Method, Planner, plan_query

START, GOAL = (2, 2), (17, 9)
NEVER = "custom:never-built"  # a model without a base URL: building it is an InputError


class Asked(GivenWaypoints):
    """Given waypoints in the LLM slot, and the queries it was asked."""

    def __init__(self, waypoints):
        super().__init__(waypoints)
        self.asked = []

    def propose(self, scene, start, goal):
        self.asked.append((start, goal))
        return super().propose(scene, start, goal)


def records(results):
    return [{k: v for k, v in r.to_dict().items() if k != "timings"} for r in results]


def test_only_the_stages_a_method_reads_are_built(wall_scene):
    unguided = [Method("astar", "astar"), Method("wastar:2", "wastar", weight=2.0)]
    (a, w) = plan_query(wall_scene, START, GOAL, unguided, (NEVER, NEVER))
    assert (a.llm, a.vlm, w.llm, w.vlm) == ("none", "none", "none", "none") and a.search.found
    llm = Asked([(5, 10), (12, 2)])
    no_vlm = [Method("llm-astar", "llm-astar"), Method("llm-only", "llm-only")]
    results = plan_query(wall_scene, START, GOAL, no_vlm, (llm, NEVER))
    assert llm.asked == [(START, GOAL)] and [r.vlm for r in results] == ["none", "none"]
    with pytest.raises(InputError, match="no preset base URL|base URL"):
        plan_query(wall_scene, START, GOAL, [Method("mmp-astar", "mmp-astar")], (llm, NEVER))


@pytest.mark.parametrize("name", ["alpha", "decay"])
def test_alpha_and_decay_in_the_search_options_are_refused(wall_scene, name):
    value = 0.5 if name == "alpha" else "progress"
    with pytest.raises(InputError) as err:
        plan_query(wall_scene, START, GOAL, [Method("mmp-astar", "mmp-astar")], None, {name: value})
    assert str(err.value).startswith(f"{name} is set on the Method (") and "\n" not in str(err.value)
    assert str(err.value).endswith("not on plan_query's search_options")


def test_stages_of_another_shape_are_refused(wall_scene):
    for stages in ("coarse", ("coarse",), Planner()):
        with pytest.raises(InputError) as err:
            plan_query(wall_scene, START, GOAL, [Method("llm-astar", "llm-astar")], stages)
        assert str(err.value).startswith("stages: a pair (llm, vlm) of spec texts, StageConfigs or stage objects")


def test_a_waypoint_count_needs_the_coarse_guide(wall_scene):
    counted = Method("llm-astar/wp1", "llm-astar", guide_waypoint_count=1)
    with pytest.raises(InputError) as err:
        plan_query(wall_scene, START, GOAL, [counted], (GivenWaypoints([(5, 10)]), None))
    assert str(err.value) == "methods with /wpN or /wpall set the coarse guide's waypoint count: they need --llm coarse"
    (r,) = plan_query(wall_scene, START, GOAL, [counted])  # the offline coarse guide, capped at one
    assert len(r.search_waypoints) <= 1 and r.llm == "coarse"


def test_a_planner_plans_as_plan_query_with_its_one_method(wall_scene):
    methods = [Method(m, m) for m in METHODS] + [
        Method("mmp-astar@0.5/progress", "mmp-astar", alpha=0.5, decay="progress"),
        Method("wastar:1.5", "wastar", weight=1.5),
        Method("corridor:1.2/ring0/block3", "corridor", weight=1.2, ring=0, block=3),
    ]
    together = records(plan_query(wall_scene, START, GOAL, methods, None, {"diagonal": "always"}))
    alone = [records([Planner(method=m, diagonal="always").plan(wall_scene, START, GOAL)])[0] for m in methods]
    assert alone == together
    # The search options reach the search: another move rule, other counts.
    never = Planner(method="astar", diagonal="never").plan(wall_scene, START, GOAL)
    assert never.search.operations != together[0]["operations"]


def test_a_planners_method_names_and_objects_are_one(wall_scene):
    by_name = Planner(method="mmp-astar").plan(wall_scene, START, GOAL)
    by_method = Planner(method=Method("mmp-astar", "mmp-astar")).plan(wall_scene, START, GOAL)
    assert records([by_name]) == records([by_method]) and by_name.alpha == 0.7


@pytest.mark.parametrize(
    "call,message",
    [
        (
            lambda: Endpoint(base_url="http://127.0.0.1:9/v1"),
            "base_url is set on the StageConfig (StageConfig(spec, slot, base_url=...)), not on Endpoint",
        ),
        (
            lambda: Endpoint(api_key_env="K"),
            "api_key_env is set on the StageConfig (StageConfig(spec, slot, key_env=...)), not on Endpoint",
        ),
        (
            lambda: Endpoint(cache_path="c.sqlite"),
            "cache_path is set on the StageConfig (StageConfig(spec, slot, cache=...)), not on Endpoint",
        ),
        (
            lambda: make_llm_stage("coarse", prompt="cot"),
            "prompt is set on the StageConfig (StageConfig(spec, slot, prompt=...)), not on make_llm_stage",
        ),
        (
            lambda: make_vlm_stage("clearance", size=64),
            "size is set on the StageConfig (StageConfig(spec, slot, size=...)), not on make_vlm_stage",
        ),
        (
            lambda: Planner(route_table=True),
            "route_table is set on the StageConfig (StageConfig(spec, slot, route_table=...)), not on the Planner",
        ),
        (lambda: make_llm_stage("coarse", bogus=1), "make_llm_stage() got an unexpected keyword argument 'bogus'"),
    ],
)
def test_a_stage_setting_given_the_old_way_names_its_config_field(call, message):
    with pytest.raises(TypeError) as err:
        call()
    assert str(err.value) == message


def test_the_offline_stages_built_once_serve_many_queries():
    scene = mmp_astar.load_map(mmp_astar.demo_scene_path())
    stages = (make_llm_stage("coarse"), make_vlm_stage("clearance"))
    methods = [Method("mmp-astar", "mmp-astar")]
    q = scene.queries[0]
    first = plan_query(scene, q.start, q.goal, methods, stages)[0]
    second = plan_query(scene, q.goal, q.start, methods, stages)[0]  # the way back
    fresh = plan_query(scene, q.goal, q.start, methods)[0]
    # One guide: its map abstraction, built for the first query, is reused by the second.
    assert any("map abstraction built" in n for n in first.notes)
    assert not any("map abstraction built" in n for n in second.notes)
    assert any("map abstraction built" in n for n in fresh.notes)
    assert second.search.operations == fresh.search.operations
