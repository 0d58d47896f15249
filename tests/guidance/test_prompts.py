"""Prompt templates, barrier text and the correctness of our in-context demonstrations."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmp_astar.errors import InputError
from mmp_astar.guidance.parsing import parse_llm_waypoints
from mmp_astar.guidance.prompts import (
    LLM_VARIANTS,
    barrier_text,
    demonstrations,
    estimate_tokens,
    extract_runs,
    load_template,
    prompts_dir,
    render_llm_prompt,
    render_vlm_prompt,
)

from repo_paths import REPO as ROOT


def load_script():
    spec = importlib.util.spec_from_file_location("make_prompt_demos", ROOT / "scripts" / "make_prompt_demos.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def bordered(w, h):
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    return occ


def scene_from_barriers(hb, vb, w=51, h=31, irregular=()):
    occ = bordered(w, h)
    for y, a, b in hb:
        occ[y, a : b + 1] = True
    for x, a, b in vb:
        occ[a : b + 1, x] = True
    return SimpleNamespace(
        width=w,
        height=h,
        occupancy=occ,
        horizontal_barriers=hb,
        vertical_barriers=vb,
        irregular_obstacles=list(irregular),
        barrier_source="barriers",
    )


def scene_from_occupancy(occ):
    h, w = occ.shape
    return SimpleNamespace(
        width=w,
        height=h,
        occupancy=occ,
        horizontal_barriers=[],
        vertical_barriers=[],
        irregular_obstacles=[],
        barrier_source="occupancy",
    )


# ----------------------------------------------------------------- templates


def test_templates_found_and_placeholders():
    assert (prompts_dir() / "llm_standard.txt").is_file()
    for variant in LLM_VARIANTS:
        text = load_template(variant)
        for name in ("{start}", "{goal}", "{horizontal_barriers}", "{vertical_barriers}", "{size_line}"):
            assert name in text, (variant, name)
    assert "{num_waypoints}" in load_template("vlm")
    with pytest.raises(InputError):
        load_template("zero-shot")


@pytest.mark.parametrize(
    "variant,shots,cue",
    [("standard", 5, "Generated Path:"), ("cot", 3, "Thought:"), ("repe", 3, "-- First Iteration on [5, 5]")],
)
def test_render_llm_variants(variant, shots, cue):
    scene = scene_from_barriers([[10, 1, 25], [15, 30, 49]], [[25, 10, 22]])
    prompt = render_llm_prompt(variant, scene, (5, 5), (20, 20))
    text = prompt.text
    assert text.count("Start Point:") == shots + 1
    assert len(re.findall(r"Generated Path: \[\[\d", text)) == shots  # demos; the query's answer is open
    query = text[text.rindex("Start Point:") :]
    assert query == (
        "Start Point: [5, 5]\nGoal Point: [20, 20]\n"
        "Horizontal Barriers: [[10, 1, 25], [15, 30, 49]]\nVertical Barriers: [[25, 10, 22]]\n"
        f"{cue}\n"
    )
    assert "Map Size" not in text and "{" not in text and "}" not in text
    assert "Generated Path: [[x1, y1], [x2, y2], ...]" in text
    if variant == "cot":
        assert text.count("Thought:") == shots + 1
    if variant == "repe":
        assert "Selected Point:" in text and "Evaluation:" in text
    sized = render_llm_prompt(variant, scene, (5, 5), (20, 20), include_size=True).text
    assert "Map Size: 51 x 31 (x from 0 to 50, y from 0 to 30)\nStart Point: [5, 5]" in sized
    assert sized.count("Map Size") == 1


def test_render_vlm_prompt():
    text = render_vlm_prompt(4)
    assert "numbered 1..4" in text and "id 5" in text
    assert "between 1 and 4" in text
    assert '{"selected_waypoints": [' in text  # literal braces survive formatting
    assert "{" not in text.replace('{"selected_waypoints"', "")
    for bad in (-1, 2.0, True):
        with pytest.raises(InputError):
            render_vlm_prompt(bad)


# ----------------------------------------------------------------- barrier text


def test_barrier_text_from_lists_and_skeletons():
    blob = SimpleNamespace(skeleton_horizontal=[20, 30, 36], skeleton_vertical=[33, 17, 23])
    scene = scene_from_barriers([[10, 1, 25]], [[25, 10, 22]], irregular=[blob])
    bt = barrier_text(scene)
    assert bt.horizontal == [[10, 1, 25], [20, 30, 36]]
    assert bt.vertical == [[25, 10, 22], [33, 17, 23]]
    assert bt.horizontal_text == "[[10, 1, 25], [20, 30, 36]]"
    assert bt.source == "barriers" and not bt.lossy
    assert any("skeleton" in n for n in bt.notes)
    empty = barrier_text(scene_from_barriers([], []))
    assert empty.horizontal_text == "[]" and empty.vertical_text == "[]"


def test_runs_from_occupancy_simple_shapes():
    occ = bordered(20, 12)
    occ[3, 2:10] = True  # horizontal wall
    occ[2:11, 15] = True  # vertical wall (touches the border at y=11? no: 2..10)
    occ[7:10, 4:12] = True  # thick wall, 3 rows x 8 columns: listed along its long side
    occ[5, 18] = True  # a single cell next to the border
    h, v = extract_runs(occ)
    assert [3, 2, 9] in h and [15, 2, 10] in v
    assert [[7, 4, 11], [8, 4, 11], [9, 4, 11]] == [r for r in h if r[0] in (7, 8, 9)]
    assert [5, 18, 18] in h
    assert not any(r[0] in (0, 11) for r in h) and not any(r[0] in (0, 19) for r in v)  # no border runs
    hb, vb = extract_runs(occ, include_border=True)
    assert [0, 0, 19] in hb and [0, 0, 11] in vb


@settings(max_examples=60, deadline=None)
@given(st.integers(3, 14), st.integers(3, 14), st.data())
def test_runs_cover_exactly_the_blocked_cells(w, h, data):
    bits = data.draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))
    occ = np.array(bits, dtype=bool).reshape(h, w)
    hr, vr = extract_runs(occ, include_border=True)
    cover = np.zeros_like(occ)
    for y, a, b in hr:
        assert occ[y, a : b + 1].all()
        cover[y, a : b + 1] = True
    for x, a, b in vr:
        assert occ[a : b + 1, x].all()
        cover[a : b + 1, x] = True
    assert (cover == occ).all()
    bt = barrier_text(scene_from_occupancy(occ), include_border=True)
    assert bt.uncovered_cells == 0 and bt.source == "occupancy"


def test_token_budget_merges_then_drops_and_reports():
    occ = bordered(60, 40)
    occ[5:8, 5:40] = True  # a thick wall: 3 parallel runs with the same span
    occ[20, 10:50] = True
    occ[25:35, 30] = True
    for x in range(3, 57, 4):  # many tiny bits
        occ[37, x] = True
    scene = scene_from_occupancy(occ)
    full = barrier_text(scene)
    assert full.uncovered_cells == 0 and not full.lossy
    budget = full.tokens // 3
    bt = barrier_text(scene, token_budget=budget)
    assert bt.tokens <= budget
    assert estimate_tokens(bt.horizontal_text) + estimate_tokens(bt.vertical_text) == bt.tokens
    assert bt.merged and bt.dropped and bt.uncovered_cells > 0
    assert [6, 5, 39] in bt.horizontal  # the thick wall as its middle line
    assert [20, 10, 49] in bt.horizontal and [30, 25, 34] in bt.vertical  # long runs kept
    assert all(r[2] == r[1] for _, r in bt.dropped)  # the dropped ones are the single cells
    assert any("dropped" in n for n in bt.notes) and any("merged" in n for n in bt.notes)
    # a generous budget changes nothing
    assert barrier_text(scene, token_budget=full.tokens).horizontal == full.horizontal
    with pytest.raises(InputError):
        barrier_text(scene, token_budget=-1)


def test_estimate_tokens():
    assert estimate_tokens("[[10, 0, 25]]") == 9
    assert estimate_tokens("[1234]") == 4


# ----------------------------------------------------------------- demonstrations


DEMO = re.compile(
    r"Start Point: (\[.*?\])\nGoal Point: (\[.*?\])\nHorizontal Barriers: (\[.*?\])\n"
    r"Vertical Barriers: (\[.*?\])\n(.*?)Generated Path: (\[\[.*?\]\])\n",
    re.S,
)


def demos(variant):
    out = []
    for m in DEMO.finditer(load_template(variant)):
        s, g, hb, vb, between, path = m.groups()
        out.append(
            {
                "start": tuple(json.loads(s)),
                "goal": tuple(json.loads(g)),
                "horizontal": json.loads(hb),
                "vertical": json.loads(vb),
                "waypoints": parse_llm_waypoints("Generated Path: " + path).points,
                "between": between,
            }
        )
    return out


def test_demo_counts_and_shared_maps():
    std, cot, repe = demos("standard"), demos("cot"), demos("repe")
    assert (len(std), len(cot), len(repe)) == (5, 3, 3)

    def key(d):
        return (d["start"], d["goal"], d["waypoints"])

    assert [key(d) for d in cot] == [key(d) for d in std[:3]] == [key(d) for d in repe]
    for d in repe:  # the RePE iterations select exactly the path's points
        selected = [tuple(json.loads(p)) for p in re.findall(r"Selected Point: (\[.*?\])", d["between"])]
        assert selected == d["waypoints"][1:]


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_demonstrations_handed_to_the_parser_match_the_template(variant):
    """prompts.demonstrations against this file's own reading of the template (DEMO above)."""
    expected = demos(variant)
    got = demonstrations(variant)
    assert [(d.start, d.goal, d.horizontal, d.vertical, d.path) for d in got] == [
        (e["start"], e["goal"], e["horizontal"], e["vertical"], e["waypoints"]) for e in expected
    ]
    for d, e in zip(got, expected):
        selected = [tuple(json.loads(p)) for p in re.findall(r"Selected Point: (\[.*?\])", e["between"])]
        assert d.selected == selected
    scene = scene_from_barriers([[20, 3, 40]], [[30, 2, 19]])
    prompt = render_llm_prompt(variant, scene, (2, 2), (45, 25))
    assert prompt.demonstrations == got
    names = dict(prompt.prompt_lists)
    assert names["the horizontal barriers"] == [[20, 3, 40]] and names["the vertical barriers"] == [[30, 2, 19]]
    for i, d in enumerate(got, 1):
        assert names[f"demonstration {i} path"] == d.path
        assert f"{list(d.path)}".replace("(", "[").replace(")", "]") in prompt.text  # it is in the text
    assert prompt.other_queries == [(f"demonstration {i}", d.start, d.goal) for i, d in enumerate(got, 1)]


def test_line_cells_are_octile_paths():
    mod = load_script()
    for a, b in [((0, 0), (7, 3)), ((5, 9), (1, 0)), ((3, 3), (3, 3)), ((2, 8), (9, 8))]:
        cells = mod.line_cells(a, b)
        assert cells[0] == a and cells[-1] == b
        assert len(cells) == max(abs(a[0] - b[0]), abs(a[1] - b[1])) + 1
        steps = sum(math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(cells, cells[1:]))
        assert steps == pytest.approx(mod.octile(a, b))


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_demos_are_collision_free_and_optimal(variant):
    """Core-free check: waypoints free, in the map, the straight lines between them free,
    the polyline's octile length equal to the optimal path length (script's Dijkstra)."""
    mod = load_script()
    for d in demos(variant):
        occ = mod.occupancy(d)
        wps = d["waypoints"]
        assert occ.shape == (31, 51)
        assert wps[0] == d["start"] and wps[-1] == d["goal"] and len(wps) >= 3
        assert not mod.line_clear(occ, d["start"], d["goal"])  # the demo is not trivial
        for x, y in wps:
            assert 0 <= x < 51 and 0 <= y < 31 and not occ[y, x]
        for a, b in zip(wps, wps[1:]):
            assert mod.line_clear(occ, a, b), (a, b)
        best = mod._dijkstra(occ, d["start"], d["goal"])
        best_len = sum(math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(best, best[1:]))
        poly_len = sum(mod.octile(a, b) for a, b in zip(wps, wps[1:]))
        assert poly_len == pytest.approx(best_len, abs=1e-9)


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_demos_checked_with_core_search(variant):
    pytest.importorskip("mmp_astar._core")
    import mmp_astar

    mod = load_script()
    for d in demos(variant):
        occ = mod.occupancy(d)
        wps = d["waypoints"]
        best = mmp_astar.search(occ, d["start"], d["goal"])
        assert best.found
        legs = [mmp_astar.search(occ, a, b) for a, b in zip(wps, wps[1:])]
        assert all(leg.found for leg in legs)
        # every leg is a straight octile run, and together they are as short as the optimum
        for (a, b), leg in zip(zip(wps, wps[1:]), legs):
            assert leg.length == pytest.approx(mod.octile(a, b), abs=1e-9)
        assert sum(leg.length for leg in legs) == pytest.approx(best.length, abs=1e-9)
        guided = mmp_astar.search(occ, d["start"], d["goal"], waypoints=wps[1:-1], alpha=1.0)
        assert guided.found
