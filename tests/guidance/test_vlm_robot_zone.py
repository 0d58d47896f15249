"""The VLM's two pictures show a robot's inflated zone (docs/design.md
sections 7.1 and 14.4): the cells free on the map that the scene's travel
costs block are hatched grey in both, with a legend line under the map; the
VLM's prompt says what the hatching means; the LLM's text stays on the map's
own cells. Checked on real rendered pixels, and on what a VLM behind a
loopback endpoint receives from `mmp plan --robot-radius`.
"""

from __future__ import annotations

import base64
import io
import json

import numpy as np
import pytest
from PIL import Image

import mmp_astar
from mmp_astar.guidance.prompts import ROBOT_ZONE_SENTENCE, render_vlm_prompt
from mmp_astar.render import (
    FREE,
    ROBOT_ZONE,
    ROBOT_ZONE_HATCH,
    WALL,
    robot_zone,
    to_png_bytes,
    vlm_canvas,
    vlm_images,
    vlm_layout,
)
from mmp_astar.robot import costed_scene

from model_server import FakeModelServer, chat_reply, has_images
from run_helpers import mmp

START, GOAL, CANDIDATES = (4, 9), (36, 11), [(20, 11), (30, 5)]


def rooms():
    """Two rooms, a wall at x = 20 with a door of rows 8..14, the map's border blocked."""
    occ = np.zeros((24, 41), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[:8, 20] = True
    occ[15:, 20] = True
    return occ


def robot_scene(radius=1.5):
    occ = rooms()
    costs = mmp_astar.inflate(occ, robot_radius=radius, inflation_radius=4.0, cost_scaling_factor=0.5)
    return occ, costed_scene(mmp_astar.Scene.from_array(occ), costs), costs


def cell_pixels(img, layout, x, y):
    """The set of colours inside cell (x, y), one pixel in from its edges."""
    x0, y0, x1, y1 = layout.cell_box(x, y)
    block = np.asarray(img)[y0 + 1 : y1, x0 + 1 : x1].reshape(-1, 3)
    return {tuple(int(v) for v in c) for c in np.unique(block, axis=0)}


def test_the_zone_is_the_cells_the_costs_block_beyond_the_map():
    occ, scene, costs = robot_scene()
    zone = robot_zone(scene)
    np.testing.assert_array_equal(zone, ~np.isfinite(costs) & ~occ)
    assert zone[4, 19] and zone[1, 1] and not zone[5, 10]  # beside the wall; the corner; open floor
    assert robot_zone(mmp_astar.Scene.from_array(occ)) is None  # no costs, no zone
    flat = costed_scene(mmp_astar.Scene.from_array(occ), np.where(occ, np.inf, 1.0))
    assert robot_zone(flat) is None  # costs that block nothing the map leaves free


@pytest.mark.parametrize("size", [768, 300])
def test_both_pictures_hatch_the_zone_and_say_so_under_the_map(size):
    occ, scene, _ = robot_scene()
    clean, marked = vlm_images(scene, START, GOAL, CANDIDATES, size=size)
    assert clean.size == marked.size == vlm_canvas(scene, size=size)
    layout = vlm_layout(scene, size=size, legend=1)
    assert marked.size == layout.canvas
    plain_clean, _ = vlm_images(mmp_astar.Scene.from_array(occ), START, GOAL, CANDIDATES, size=size)
    assert marked.size[1] > plain_clean.size[1]  # the legend's band
    for img in (clean, marked):
        # A zone cell far from every mark: light grey with dark stripes, nothing else.
        assert cell_pixels(img, layout, 1, 22) == {ROBOT_ZONE, ROBOT_ZONE_HATCH}
        assert cell_pixels(img, layout, 19, 20) == {ROBOT_ZONE, ROBOT_ZONE_HATCH}  # beside the wall
        assert cell_pixels(img, layout, 10, 3) == {FREE}  # open floor stays white
        assert cell_pixels(img, layout, 20, 2) == {WALL}  # a wall stays black
        band = np.asarray(img)[layout.top + layout.map_h :].reshape(-1, 3)
        colours = {tuple(int(v) for v in c) for c in np.unique(band, axis=0)}
        assert ROBOT_ZONE_HATCH in colours and ROBOT_ZONE in colours  # the legend's swatch
        assert any(max(c) < 60 for c in colours)  # its words (black, smoothed at small sizes)
    # The stripes run diagonally: along a zone cell's row they alternate.
    x0, y0, x1, y1 = layout.cell_box(1, 22)
    row = np.asarray(clean)[(y0 + y1) // 2, x0 : x1 + 1]
    assert {tuple(p) for p in row} == {ROBOT_ZONE, ROBOT_ZONE_HATCH}


def test_without_a_zone_the_pictures_are_the_maps_own():
    occ, _, _ = robot_scene()
    plain = mmp_astar.Scene.from_array(occ)
    flat = costed_scene(plain, np.where(occ, np.inf, 2.0))  # costs, but none the robot cannot enter
    for a, b in zip(vlm_images(plain, START, GOAL, CANDIDATES), vlm_images(flat, START, GOAL, CANDIDATES)):
        assert to_png_bytes(a) == to_png_bytes(b)
    assert render_vlm_prompt(2) == render_vlm_prompt(2, robot_zone=False)
    said = render_vlm_prompt(2, robot_zone=True)
    assert said.replace(" " + ROBOT_ZONE_SENTENCE, "") == render_vlm_prompt(2)
    assert said.splitlines()[0].endswith(ROBOT_ZONE_SENTENCE)


def _png(url):
    assert url.startswith("data:image/png;base64,")
    return Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")


def _plan_with_models(map_path, robot):
    llm_text = "Generated Path: [[4, 9], [20, 11], [30, 5], [36, 11]]"
    vlm_text = '{"selected_waypoints": [1], "final_reasoning": "the door"}'
    with FakeModelServer(responder=lambda req: chat_reply(vlm_text if has_images(req) else llm_text)) as server:
        url = server.base_url
        args = ["plan", "--map", map_path, "--start", "4,9", "--goal", "36,11", "--method", "mmp-astar", "--json"]
        args += ["--llm", "custom:fake", "--llm-base-url", url, "--vlm", "custom:fake", "--vlm-base-url", url]
        proc = mmp(*args, *robot)
        requests = server.chat_requests
    assert proc.returncode == 0, proc.stderr
    llm = [q for q in requests if not has_images(q)]
    vlm = [q for q in requests if has_images(q)]
    assert len(llm) == 1 and len(vlm) == 1
    parts = vlm[0].json["messages"][-1]["content"]
    text = "".join(p.get("text", "") for p in parts if p.get("type") == "text")
    images = [_png(p["image_url"]["url"]) for p in parts if p.get("type") == "image_url"]
    return json.loads(proc.stdout), llm[0].json["messages"], text, images


def test_mmp_plan_shows_the_vlm_the_zone_and_tells_the_llm_the_map(tmp_path):
    occ = rooms()
    query = {
        "range_x": [0, 41],
        "range_y": [0, 24],
        "horizontal_barriers": [],
        "vertical_barriers": [[20, 0, 7], [20, 15, 24]],
        "start": list(START),
        "goal": list(GOAL),
    }
    path = tmp_path / "rooms.json"
    path.write_text(json.dumps(query))
    assert (np.asarray(mmp_astar.load_map(str(path)).occupancy) == occ).all()
    robot = ["--robot-radius", "1.5", "--inflation-radius", "4", "--cost-scaling-factor", "0.5"]
    doc, llm_messages, vlm_text, images = _plan_with_models(str(path), robot)
    plain_doc, plain_llm, plain_vlm_text, plain_images = _plan_with_models(str(path), [])
    assert llm_messages == plain_llm  # the LLM's text is the map's, with or without the robot
    assert ROBOT_ZONE_SENTENCE in vlm_text and ROBOT_ZONE_SENTENCE not in plain_vlm_text
    assert vlm_text.replace(" " + ROBOT_ZONE_SENTENCE, "") == plain_vlm_text
    _, scene, _ = robot_scene()
    layout = vlm_layout(scene, legend=1)
    assert len(images) == 2 and images[0].size == images[1].size == layout.canvas
    for img in images:
        assert cell_pixels(img, layout, 1, 22) == {ROBOT_ZONE, ROBOT_ZONE_HATCH}
    for img in plain_images:
        colours = {tuple(int(v) for v in c) for c in np.unique(np.asarray(img).reshape(-1, 3), axis=0)}
        assert ROBOT_ZONE_HATCH not in colours
    assert doc["vlm_selected"] == plain_doc["vlm_selected"] == [[20, 11]]
    assert doc["clearance"] > 1.5 and doc["cost"] > doc["length"]
