"""What the model stages send and keep, seen from a real HTTP server on loopback.

The LLM stage must send the prompt the options ask for (map size, token
budget); the VLM stage the two pictures of docs/design.md section 7 (the clean map and
the map with the numbered candidates) and the prompt for that many
candidates, at the size asked for. What they keep of the reply (the ids, the
notes, the usage) is checked against what the server was made to answer.
"""

import base64
import io
from pathlib import Path

import pytest
from PIL import Image

from mmp_astar.errors import InputError
from mmp_astar.guidance.factories import make_llm_stage, make_vlm_stage
from mmp_astar.guidance.llm import ModelLLM
from mmp_astar.guidance.prompts import render_llm_prompt, render_vlm_prompt
from mmp_astar.guidance.stage_config import StageConfig
from mmp_astar.guidance.vlm import ModelVLM
from mmp_astar.render import to_png_bytes, vlm_images

from model_server import FakeModelServer, chat_reply, has_images

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
START, GOAL = (2, 2), (17, 9)
CANDIDATES = [(5, 10), (10, 10), (12, 2)]


def images_of(request):
    parts = request.json["messages"][-1]["content"]
    urls = [p["image_url"]["url"] for p in parts if p.get("type") == "image_url"]
    return [base64.b64decode(u.split(",", 1)[1]) for u in urls]


def text_of(request):
    content = request.json["messages"][-1]["content"]
    if isinstance(content, str):
        return content
    return "".join(p["text"] for p in content if p.get("type") == "text")


def test_the_vlm_is_shown_both_pictures_and_told_how_many_candidates(wall_scene):
    with FakeModelServer(
        responder=lambda req: chat_reply('{"selected_waypoints": [3, 9, 1]}', prompt_tokens=40, completion_tokens=3)
    ) as server:
        stage = make_vlm_stage(StageConfig("custom:vlm-model", "vlm", base_url=server.base_url, size=256))
        sel = stage.select(wall_scene, START, GOAL, CANDIDATES)
        [req] = server.chat_requests
    clean, marked = vlm_images(wall_scene, START, GOAL, CANDIDATES, size=256)
    assert images_of(req) == [to_png_bytes(clean), to_png_bytes(marked)]
    assert to_png_bytes(clean) != to_png_bytes(marked)  # the candidates are drawn on the second
    assert max(Image.open(io.BytesIO(images_of(req)[0])).size) == 256
    assert text_of(req) == render_vlm_prompt(3)
    # Id 9 is no candidate (4 would be the goal): ignored and noted; the order is the VLM's.
    assert sel.ids == [3, 1]
    assert sel.note == "ignored ids [9]"
    assert sel.reply == '{"selected_waypoints": [3, 9, 1]}'
    assert sel.usage == {"prompt_tokens": 40, "completion_tokens": 3, "cached": False}
    assert stage.name == "custom:vlm-model" and stage.size == 256


def test_a_clean_vlm_reply_leaves_no_note(wall_scene):
    with FakeModelServer(responder=lambda req: chat_reply('{"selected_waypoints": [2]}')) as server:
        sel = ModelVLM(make_vlm_stage(StageConfig("custom:m", "vlm", base_url=server.base_url)).client).select(
            wall_scene, START, GOAL, CANDIDATES
        )
    assert (sel.ids, sel.note) == ([2], "")


def test_the_llm_prompt_follows_the_stage_options(wall_scene):
    with FakeModelServer(responder=lambda req: chat_reply("[[5, 10], [12, 2]]")) as server:
        config = StageConfig("custom:llm-model", "llm", base_url=server.base_url)
        plain = make_llm_stage(config)
        sized = make_llm_stage(config.replace(include_size=True))
        plain.propose(wall_scene, START, GOAL)
        p = sized.propose(wall_scene, START, GOAL)
        sent_plain, sent_sized = (text_of(r) for r in server.chat_requests)
    assert sent_plain == render_llm_prompt("standard", wall_scene, START, GOAL).text
    assert sent_sized == render_llm_prompt("standard", wall_scene, START, GOAL, include_size=True).text
    assert sent_sized != sent_plain
    assert (plain.name, p.waypoints, p.reply) == ("custom:llm-model", [(5, 10), (12, 2)], "[[5, 10], [12, 2]]")


@pytest.mark.parametrize(
    "maker,flag,offline", [(make_llm_stage, "--llm", "coarse"), (make_vlm_stage, "--vlm", "clearance")]
)
def test_a_model_name_without_provider_names_the_flag(maker, flag, offline):
    with pytest.raises(InputError) as err:
        maker("gpt-4o")
    assert str(err.value) == (f"{flag} 'gpt-4o': use {offline}, none, replay:PROVIDER:MODEL or PROVIDER:MODEL")


def test_stage_names_default_to_provider_and_model():
    with FakeModelServer() as server:
        client = make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url)).client
        assert ModelLLM(client).name == ModelVLM(client).name == f"{client.provider}:{client.model}"
        assert ModelLLM(client, name="mine").name == "mine"


def test_a_refused_vlm_reply_still_counts_its_tokens(wall_scene):
    from mmp_astar.guidance.planner import Planner
    from mmp_astar.guidance.stages import Proposal

    class Given:
        name = "given"

        def propose(self, scene, start, goal):
            return Proposal(list(CANDIDATES))

    with FakeModelServer(
        responder=lambda req: chat_reply("I like the second picture", prompt_tokens=300, completion_tokens=9)
    ) as server:
        vlm = make_vlm_stage(StageConfig("custom:v", "vlm", base_url=server.base_url))
        r = Planner(method="mmp-astar", llm=Given(), vlm=vlm).plan(wall_scene, START, GOAL)
    assert r.fallbacks == [
        "vlm failed (ModelOutputError: no selected_waypoints found in the VLM reply) -> all LLM waypoints kept"
    ]
    assert r.usage["vlm"] == {"prompt_tokens": 300, "completion_tokens": 9, "cached": False}
    assert r.replies["vlm"] == "I like the second picture" and r.search_waypoints == CANDIDATES


def test_a_huge_llm_reply_gives_the_vlm_the_capped_candidates_with_a_note(tmp_path):
    # A 200,000-point reply had the VLM stage draw 195,671 stars (177 s, past
    # --timeout); the first MAX_LLM_WAYPOINTS are kept and the rest noted.
    from mmp_astar.guidance.llm import MAX_LLM_WAYPOINTS
    from mmp_astar.guidance.planner import Method, plan_query
    from mmp_astar.maps import load_map

    scene = load_map(str(EXAMPLES / "demo_scene.json"))
    start, goal = scene.queries[0].start, scene.queries[0].goal
    free = [
        (x, y)
        for y in range(scene.height)
        for x in range(scene.width)
        if not scene.occupancy[y, x] and (x, y) not in (start, goal)
    ]
    points = [free[i % len(free)] for i in range(200_000)]
    reply = "Generated Path: [" + ", ".join(f"[{x}, {y}]" for x, y in points) + "]"

    def answer(req):
        if has_images(req):
            return chat_reply('{"selected_waypoints": [1, 2]}')
        return chat_reply(reply)

    with FakeModelServer(responder=answer) as server:
        url = server.base_url
        llm = make_llm_stage(StageConfig("custom:llm", "llm", base_url=url))
        vlm = make_vlm_stage(StageConfig("custom:vlm", "vlm", base_url=url, size=256))
        (res,) = plan_query(scene, start, goal, [Method("mmp-astar", "mmp-astar")], (llm, vlm))
        vlm_requests = [r for r in server.chat_requests if has_images(r)]
    assert MAX_LLM_WAYPOINTS == 64
    assert res.llm_waypoints == points[:64]
    [req] = vlm_requests
    assert text_of(req) == render_vlm_prompt(64)  # the VLM was shown 64 numbered candidates
    clean, marked = vlm_images(scene, start, goal, points[:64], size=256)
    assert images_of(req) == [to_png_bytes(clean), to_png_bytes(marked)]
    assert res.notes == [
        "llm: 2 irregular obstacle(s) given by their skeleton segments; LLM proposed 200000 points; the first 64 kept"
    ]
    assert res.search_waypoints == points[:2]
    assert res.fallbacks == []
