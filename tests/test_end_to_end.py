"""The pipeline and the `mmp` command end to end, with a loopback model server
standing in for the LLM and the VLM (no other network)."""

import base64
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import mmp_astar
from mmp_astar.bench.datasets import load_dataset
from mmp_astar.bench.query import path_valid
from mmp_astar.guidance.factories import make_llm_stage, make_vlm_stage
from mmp_astar.guidance.llm import GivenWaypoints
from mmp_astar.guidance.planner import Method, Planner
from mmp_astar.guidance.stage_config import StageConfig

from model_server import FakeModelServer, Reply, chat_reply, has_images
from run_helpers import llm_plan_args, mmp

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "examples" / "demo_scene.json"


@pytest.fixture(scope="module")
def demo():
    return mmp_astar.load_map(str(DEMO))


def run_cli(*args, env=None):
    """`mmp ARGS` (run_helpers.mmp: in this process, a real one with ``env``
    added to this one's); returns (rc, stdout, stderr)."""
    proc = mmp(*args, env=None if env is None else {**os.environ, **env}, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def _png_from_data_url(url):
    assert url.startswith("data:image/png;base64,")
    return Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))


def test_scripted_models_dictate_the_waypoints(demo):
    start, goal, _ = demo.queries[0]
    llm_text = (
        "Thought: go up the left corridor.\nGenerated Path: [[4, 55], [14, 12], [24, 50], "
        "[40, 10], [20, 30], [95, 4]]"
    )  # (20, 30) is on a wall: validation drops it
    vlm_text = 'Here you go: {"selected_waypoints": [1, 3, 9], "final_reasoning": "1 and 3 are clear"}'

    def responder(req):
        return chat_reply(vlm_text if has_images(req) else llm_text)

    with FakeModelServer(responder=responder) as server:
        url = server.base_url
        planner = Planner(
            method=Method("mmp-astar", "mmp-astar", alpha=0.7),
            llm=make_llm_stage(StageConfig("custom:fake-llm", "llm", base_url=url)),
            vlm=make_vlm_stage(StageConfig("custom:fake-vlm", "vlm", base_url=url)),
        )
        r = planner.plan(demo, start, goal)
        requests = server.chat_requests
    assert r.llm_waypoints == [(14, 12), (24, 50), (40, 10)]
    assert [p for p, _ in r.dropped] == [(20, 30)]
    assert r.vlm_selected == [(14, 12), (40, 10)]  # ids 1 and 3; 9 is out of range
    assert r.waypoints == [start, (14, 12), (40, 10), goal]
    assert r.fallbacks == []
    assert r.search.found
    assert r.replies["llm"] == llm_text and r.replies["vlm"] == vlm_text
    # The VLM request carried the two pictures as PNG data URLs of the same size.
    vlm_req = [q for q in requests if has_images(q)]
    assert len(vlm_req) == 1
    parts = vlm_req[0].json["messages"][-1]["content"]
    images = [_png_from_data_url(p["image_url"]["url"]) for p in parts if p.get("type") == "image_url"]
    assert len(images) == 2 and images[0].size == images[1].size
    assert max(images[0].size) == 768
    llm_req = [q for q in requests if not has_images(q)][0]
    prompt = llm_req.json["messages"][-1]["content"]
    assert "[4, 55]" in prompt and "[95, 4]" in prompt


def test_garbage_llm_reply_falls_back_to_astar(demo):
    start, goal, _ = demo.queries[0]
    with FakeModelServer(responder=lambda req: chat_reply("I cannot help with paths, sorry.")) as server:
        planner = Planner(
            method="mmp-astar", llm=make_llm_stage(StageConfig("custom:x", "llm", base_url=server.base_url)), vlm="none"
        )
        r = planner.plan(demo, start, goal)
    astar = mmp_astar.search(demo.grid, start, goal, mode="reference")  # the Planner's mode
    assert any("llm failed" in f and "A*" in f for f in r.fallbacks)
    assert r.waypoints == [start, goal]
    assert (r.search.operations, r.search.storage) == (astar.operations, astar.storage)
    assert r.replies["llm"].startswith("I cannot")


def test_model_echoing_the_prompt_and_cut_off(demo):
    """A small model repeats our few-shot prompt, then starts the answer
    and hits the token limit. The worked examples are refused and reported, the
    answer's complete points are taken, the cut is noted."""
    start, goal, _ = demo.queries[0]
    answer = f" [[{start[0]}, {start[1]}], [14, 12], [40, 10], [9"

    def responder(req):
        prompt = req.json["messages"][-1]["content"]
        return chat_reply(prompt + answer, finish_reason="length")

    with FakeModelServer(responder=responder) as server:
        planner = Planner(
            method="llm-astar", llm=make_llm_stage(StageConfig("custom:echo", "llm", base_url=server.base_url))
        )
        r = planner.plan(demo, start, goal)
    assert r.llm_waypoints == [(14, 12), (40, 10)]
    assert r.waypoints == [start, (14, 12), (40, 10), goal]
    assert r.fallbacks == []
    out = r.to_dict()
    refused = [(tuple(p), why) for p, why in out["dropped_waypoints"]]
    # the second worked example, the list the parser took in the issue, point by point
    assert [p for p, why in refused if "demonstration 2 path" in why] == [(5, 15), (10, 23), (40, 23), (45, 16)]
    assert len({why for _, why in refused if "echo of the prompt" in why}) == 5  # the five paths of standard
    assert out["usage"]["llm"]["finish_reason"] == "length"
    assert any("reply cut at the token limit" in n for n in out["notes"])


def test_model_echoing_only_the_prompt_falls_back_to_astar(demo):
    start, goal, _ = demo.queries[0]
    with FakeModelServer(responder=lambda req: chat_reply(req.json["messages"][-1]["content"])) as server:
        planner = Planner(
            method="llm-astar", llm=make_llm_stage(StageConfig("custom:echo", "llm", base_url=server.base_url))
        )
        r = planner.plan(demo, start, goal)
    assert r.waypoints == [start, goal]
    [fallback] = r.fallbacks
    assert fallback.startswith(
        "llm failed (ModelOutputError: no usable waypoint list in the LLM reply: refused [[6, 6]"
    )
    assert "echo of the prompt (demonstration 1 path)" in fallback and fallback.endswith("-> A*")
    assert r.usage["llm"]["finish_reason"] == "stop"  # the failed call's usage is kept too


def test_vlm_failure_keeps_all_llm_waypoints(demo):
    start, goal, _ = demo.queries[0]

    def responder(req):
        if has_images(req):
            return Reply(status=400, body={"error": {"message": "bad"}})
        return chat_reply("Generated Path: [[14, 12], [40, 10]]")

    with FakeModelServer(responder=responder) as server:
        url = server.base_url
        planner = Planner(
            method="mmp-astar",
            llm=make_llm_stage(StageConfig("custom:l", "llm", base_url=url)),
            vlm=make_vlm_stage(StageConfig("custom:v", "vlm", base_url=url)),
        )
        r = planner.plan(demo, start, goal)
    assert any("vlm failed" in f for f in r.fallbacks)
    assert r.vlm_selected == [(14, 12), (40, 10)]
    assert r.waypoints == [start, (14, 12), (40, 10), goal]


def test_methods_and_alpha_rules(demo):
    start, goal, _ = demo.queries[0]
    given = GivenWaypoints([(14, 12), (40, 10)])
    llm = Planner(method="llm-astar", llm=given).plan(demo, start, goal)
    assert llm.alpha == 1.0 and llm.vlm_selected is None
    direct = mmp_astar.search(demo.grid, start, goal, waypoints=[(14, 12), (40, 10)], alpha=1.0, mode="reference")
    assert llm.search.operations == direct.operations
    a = Planner(method="astar").plan(demo, start, goal)
    assert a.waypoints == [start, goal] and a.llm == "none"
    with pytest.raises(mmp_astar.InputError, match="alpha"):
        Planner(method=Method("mmp-astar@0", "mmp-astar", alpha=0.0), llm=given, vlm="none")
    with pytest.raises(mmp_astar.InputError, match="llm-astar"):
        Planner(method=Method("llm-astar", "llm-astar", alpha=0.5), llm=given)
    with pytest.raises(TypeError, match="alpha is set on the Method"):
        Planner(method="mmp-astar", llm=given, vlm="none", alpha=0.5)
    with pytest.raises(mmp_astar.InputError, match="blocked"):
        Planner(method="astar").plan(demo, (0, 0), goal)


def test_cli_plan_json_contract(tmp_path):
    out = tmp_path / "plan.png"
    rc, stdout, stderr = run_cli(
        "plan", "--map", str(DEMO), "--waypoints", "14,12;40,10", "--vlm", "none", "--json", "--out-image", str(out)
    )
    assert rc == 0, stderr
    doc = json.loads(stdout)
    for key in (
        "found",
        "path",
        "length",
        "operations",
        "storage",
        "expansions",
        "waypoints",
        "llm_waypoints",
        "vlm_selected",
        "fallbacks",
        "timings",
    ):
        assert key in doc
    assert doc["waypoints"] == [[4, 55], [14, 12], [40, 10], [95, 4]]
    assert Image.open(out).size[0] > 0


def test_cli_plan_on_llm_astar_file_movingai_and_png(tmp_path, dataset_path):
    rc, stdout, stderr = run_cli(
        "plan",
        "--map",
        str(dataset_path),
        "--start",
        "5,5",
        "--goal",
        "45,25",
        "--llm",
        "none",
        "--vlm",
        "none",
        "--out-image",
        str(tmp_path / "a.png"),
    )
    assert rc == 0, stderr
    assert "found" not in stderr and (tmp_path / "a.png").exists()
    mapfile = tmp_path / "room.map"
    mapfile.write_text("type octile\nheight 4\nwidth 6\nmap\n......\n.@@@@.\n......\n......\n")
    rc, stdout, _ = run_cli(
        "plan",
        "--map",
        str(mapfile),
        "--start",
        "0,0",
        "--goal",
        "5,0",
        "--method",
        "astar",
        "--json",
        "--diagonal",
        "no-corner-cut",
    )
    assert rc == 0 and json.loads(stdout)["length"] == pytest.approx(5.0)
    img = np.full((20, 30), 255, np.uint8)
    img[:15, 12] = 0
    Image.fromarray(img).save(tmp_path / "map.png")
    rc, stdout, _ = run_cli(
        "plan", "--map", str(tmp_path / "map.png"), "--start", "2,2", "--goal", "25,2", "--method", "astar", "--json"
    )
    doc = json.loads(stdout)
    assert rc == 0 and doc["found"] and all(p[0] != 12 or p[1] >= 15 for p in doc["path"])


@pytest.mark.parametrize(
    "args, needle",
    [
        (["plan", "--map", "/nonexistent.json"], "cannot read"),
        (["plan", "--map", str(DEMO), "--start", "0,0", "--goal", "5,5"], "blocked"),
        (["plan", "--map", str(DEMO), "--start", "500,5", "--goal", "5,5"], "outside"),
        (["plan", "--map", str(DEMO), "--start", "5;5", "--goal", "5,5"], "X,Y"),
        (["plan", "--map", str(DEMO), "--alpha", "1.5", "--waypoints", "14,12"], "alpha"),
        (["plan", "--map", str(DEMO), "--query-index", "7"], "out of range"),
        (["plan", "--map", str(DEMO), "--query-index", "99999999999999999999"], "too large"),
        (["plan", "--map", str(DEMO), "--map-index", "-1"], "not a non-negative integer"),
        (["plan", "--map", str(DEMO), "--map-index", "1"], "--map-index 1 is out of range"),
        (["plan", "--map", str(DEMO), "--llm", "nonsense"], "--llm"),
        (["plan", "--map", str(DEMO), "--llm", "replay:openai:gpt-4o-mini"], "cache"),
        (["plan", "--map", str(REPO / "README.md")], "unsupported"),
        (["plan", "--bogus"], "unrecognized"),
        (["plan", "--map", str(DEMO), "--waypoints", "14,12;500,5", "--vlm", "none"], "waypoint 2 (500, 5) is outside"),
        (["render", "--map", str(DEMO), "--out", "x.jpg"], "png"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(args, needle):
    rc, stdout, stderr = run_cli(*args)
    assert rc == 2, (stdout, stderr)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], stderr
    assert "Traceback" not in stderr


# $MMP_PLAN first: a development build (cmake --build build/...) is tested before installing.
MMP_PLAN = (
    os.environ.get("MMP_PLAN")
    or shutil.which("mmp_plan", path=os.path.dirname(sys.executable))
    or shutil.which("mmp_plan")
)


@pytest.mark.skipif(MMP_PLAN is None, reason="mmp_plan is not installed beside this Python")
@pytest.mark.parametrize(
    "args, needle",
    [
        (["--map", "/nonexistent.json"], "cannot read"),
        (["--map", str(DEMO), "--query-index", "7"], "out of range"),
        (["--map", str(DEMO), "--query-index", "99999999999999999999"], "too large"),
        (["--map", str(DEMO), "--map-index", "-1"], "not a non-negative integer"),
        (["--map", str(DEMO), "--map-index", "1"], "--map-index 1 is out of range"),
        (["--map", str(DEMO), "--alpha", "0"], "alpha"),
        (["--map", str(DEMO), "--start", "500,5", "--goal", "5,5"], "outside"),
        (["--bogus"], "unknown option"),
        # nlohmann's indent buffer cannot take any width (23622 crashed), and 2^31 wrapped to negative.
        (["--map", str(DEMO), "--indent", "23622"], "--indent '23622' is out of range 0..16"),
        (["--map", str(DEMO), "--indent", "2147483648"], "--indent '2147483648' is out of range 0..16"),
        (["--map", str(DEMO), "--indent", "-2"], "--indent '-2' is not a non-negative integer"),
    ],
)
def test_mmp_plan_bad_input_is_one_line_exit_2(args, needle):
    proc = subprocess.run([MMP_PLAN, *args], capture_output=True, text=True, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and proc.stdout == "", proc.stderr
    assert len(lines) == 1 and needle in lines[0], proc.stderr


@pytest.mark.skipif(MMP_PLAN is None, reason="mmp_plan is not installed beside this Python")
def test_mmp_plan_indents_up_to_its_bound():
    proc = subprocess.run([MMP_PLAN, "--map", str(DEMO), "--indent", "16"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert '\n                "found": true' in proc.stdout and json.loads(proc.stdout)["found"] is True


def test_both_front_ends_pick_the_same_query_across_maps(dataset_path):
    # --query-index counts across the maps of an environment list in both.
    dataset = dataset_path  # the fixture: a missing dataset fails under CI=true
    if MMP_PLAN is None:
        pytest.skip("needs mmp_plan")
    plan = json.loads(
        subprocess.run(
            [MMP_PLAN, "--map", str(dataset), "--query-index", "13", "--mode", "reference"],  # mmp plan's
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        ).stdout
    )
    rc, stdout, _ = run_cli("plan", "--map", str(dataset), "--query-index", "13", "--method", "astar", "--json")
    mine = json.loads(stdout)
    assert rc == 0 and mine["start"] == plan["start"] and mine["goal"] == plan["goal"]
    assert mine["operations"] == plan["operations"] and mine["map"] == plan["map"]


def test_cli_truncated_json_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"range_x": [0, 10], "range_y": [0, ')
    rc, _, stderr = run_cli("plan", "--map", str(bad), "--start", "1,1", "--goal", "3,3")
    assert rc == 2 and "invalid JSON" in stderr and str(bad) in stderr


def test_cli_unreachable_goal_exits_3_not_as_an_error(tmp_path):
    q = tmp_path / "q.json"
    q.write_text(
        json.dumps(
            {
                "range_x": [0, 12],
                "range_y": [0, 8],
                "horizontal_barriers": [],
                "vertical_barriers": [[6, 0, 7]],
                "start": [2, 2],
                "goal": [9, 5],
            }
        )
    )
    rc, stdout, stderr = run_cli("plan", "--map", str(q), "--method", "astar", "--json")
    assert rc == 3 and stderr == ""  # no path: its own status, no error message, the JSON printed
    assert json.loads(stdout)["found"] is False


def test_cli_render_writes_the_vlm_picture(tmp_path):
    out = tmp_path / "vlm.png"
    rc, stdout, stderr = run_cli(
        "render", "--map", str(DEMO), "--waypoints", "14,12;40,10", "--out", str(out), "--size", "400"
    )
    assert rc == 0, stderr
    img = Image.open(out)
    assert max(img.size) == 400


def test_cli_replay_mode_answers_from_the_cache_only(tmp_path, demo):
    cache = tmp_path / "cache.sqlite"
    llm_text = "Generated Path: [[14, 12], [40, 10]]"
    with FakeModelServer(responder=lambda req: chat_reply(llm_text)) as server:
        rc, first, stderr = run_cli(*llm_plan_args(DEMO, server.base_url, cache))
        assert rc == 0, stderr
        served, url = len(server.chat_requests), server.base_url
    assert served == 1
    # The server is gone; replay answers from the cache. It names the endpoint
    # the replies came from: the key includes it, another URL is another model.
    rc, again, stderr = run_cli(*llm_plan_args(DEMO, url, cache, llm="replay:custom:m"))
    assert rc == 0, stderr
    assert json.loads(again)["waypoints"] == json.loads(first)["waypoints"]
    rc, _, stderr = run_cli(*llm_plan_args(DEMO, "http://127.0.0.1:9/v1", cache, llm="replay:custom:m"))
    assert rc == 1 and "not in replay cache" in stderr, stderr
    # A query that was never asked is a miss: an error, not a silent fallback.
    rc, _, stderr = run_cli(
        *llm_plan_args(DEMO, url, cache, llm="replay:custom:m", query=("5,5", "90,50"), json_out=False)
    )
    assert rc == 1 and "cache" in stderr.lower()


def test_offline_mmp_beats_astar_on_most_generated_complexity_queries(tmp_path):
    """coarse + clearance, alpha 0.7, on generated 100 x 60 complexity maps
    (levels 1-5, up to ~12 barrier clusters): fewer operations than A* on the
    large majority of queries (measured 0.93 with 20 per level, seed 0), every
    path collision-free."""
    from mmp_astar.bench.generate import generate

    generate("complexity", 6, 0, tmp_path / "c")
    items = load_dataset(str(tmp_path / "c"))
    assert len(items) == 30 and {it.scene.width for it in items} == {101}
    planner = Planner(method="mmp-astar")  # offline defaults, the paper's alpha 0.7
    fewer = 0
    for it in items:
        r = planner.plan(it.scene, it.start, it.goal)
        a = mmp_astar.search(it.scene.grid, it.start, it.goal, mode="reference")  # the Planner's mode
        assert r.search.found and path_valid(it.scene, r.search.path)
        fewer += r.search.operations < a.operations
    share = fewer / len(items)
    print(f"share of queries with fewer operations than A*: {share:.2f}")
    assert share >= 0.8
