"""Exact behaviour of the model-output parsers and the waypoint validation,
written to kill the mutants mutmut found alive in parsing.py
(scripts/mutation.sh): exact messages, the rounded flag of every rule, the
edges of the map, the order in which JSON objects are tried, and snapping
checked against a brute-force nearest free cell."""

from __future__ import annotations

import random

import numpy as np
import pytest

from mmp_astar.errors import InputError, ModelOutputError
from mmp_astar.guidance.parsing import parse_llm_waypoints, parse_vlm_selection, validate_waypoints

# ------------------------------------------------------------------ LLM replies


@pytest.mark.parametrize("text", ["", "   \n", None, 42])
def test_empty_or_non_text_llm_reply(text):
    with pytest.raises(ModelOutputError) as info:
        parse_llm_waypoints(text)
    assert str(info.value) == "the LLM reply is empty"


def test_llm_reply_without_a_list_has_the_exact_message():
    with pytest.raises(ModelOutputError) as info:
        parse_llm_waypoints("I would go left, then up.")
    assert str(info.value) == "no waypoint list [[x, y], ...] found in the LLM reply"


@pytest.mark.parametrize(
    "text, cells, rounded",
    [
        ("Selected Point: [1.4, 2]\nSelected Point: [5, 6]", [(1, 2), (5, 6)], True),
        ("Selected Point: [1, 2]\nSelected Point: [5, 6]", [(1, 2), (5, 6)], False),
    ],
)
def test_selected_points_rule_and_its_rounded_flag(text, cells, rounded):
    p = parse_llm_waypoints(text)
    assert (p.points, p.source, p.rounded) == (cells, "selected_points", rounded)


@pytest.mark.parametrize(
    "text, cells, rounded",
    [
        ("my route: [[1, 2], [3, 4]] done", [(1, 2), (3, 4)], False),  # exactly two pairs
        ("my route: [[1.5, 2], [3, 4], [5, 6]]", [(2, 2), (3, 4), (5, 6)], True),
        ("[[1, 2], [3, 4]] is the answer [", [(1, 2), (3, 4)], False),  # a list at position 0
    ],
)
def test_last_list_rule_and_its_rounded_flag(text, cells, rounded):
    p = parse_llm_waypoints(text)
    assert (p.points, p.source, p.rounded) == (cells, "last_list", rounded)


def test_one_pair_alone_is_not_a_path():
    with pytest.raises(ModelOutputError):
        parse_llm_waypoints("somewhere near [[1, 2]]")


def test_bare_sequence_after_the_marker_reads_every_pair_and_stops_at_a_non_pair():
    p = parse_llm_waypoints("Generated Path: [1, 2], [3, 4], [5, 6]")
    assert (p.points, p.source) == ([(1, 2), (3, 4), (5, 6)], "generated_path")
    p = parse_llm_waypoints("Generated Path: [1, 2], [3, 4], [5]")
    assert (p.points, p.source) == ([(1, 2), (3, 4)], "generated_path")


def test_words_between_marker_and_list_or_inside_the_list():
    p = parse_llm_waypoints("Generated Path: XX [[1, 2], [3, 4]]")
    assert p.source == "last_list"  # the marker rule wants the list right after it
    with pytest.raises(ModelOutputError):
        parse_llm_waypoints("Generated Path: [[1, 2], X[3, 4]]")


def test_infinite_coordinates_are_skipped_not_a_crash():
    p = parse_llm_waypoints("Generated Path: [[1e999, 2], [3, 4], [5, 1e999], [7, 8]]")
    assert p.points == [(3, 4), (7, 8)]


# ------------------------------------------------------------------ VLM replies


@pytest.mark.parametrize("text", ["", "  ", None])
def test_empty_vlm_reply(text):
    with pytest.raises(ModelOutputError) as info:
        parse_vlm_selection(text, 3)
    assert str(info.value) == "the VLM reply is empty"


def test_vlm_messages_are_exact():
    with pytest.raises(ModelOutputError) as info:
        parse_vlm_selection("keep them all", 3)
    assert str(info.value) == "no selected_waypoints found in the VLM reply"
    with pytest.raises(ModelOutputError) as info:
        parse_vlm_selection('{"selected_waypoints": "x"}', 3)
    assert str(info.value) == "selected_waypoints must be a list of integers, got str"
    with pytest.raises(ModelOutputError) as info:
        parse_vlm_selection('{"selected_waypoints": true}', 3)
    assert str(info.value) == "selected_waypoints must be a list of integers, got bool"
    with pytest.raises(InputError) as info:
        parse_vlm_selection('{"selected_waypoints": [1]}', -1)
    assert str(info.value) == "num_waypoints must be >= 0, got -1"


def test_vlm_single_id_nested_object_and_reasoning_type():
    assert parse_vlm_selection('{"selected_waypoints": 2}', 3).ids == [2]
    nested = parse_vlm_selection('{"result": {"selected_waypoints": [3, 1], "final_reasoning": "r"}}', 3)
    assert (nested.ids, nested.reasoning) == ([3, 1], "r")
    odd = parse_vlm_selection('{"selected_waypoints": [1], "final_reasoning": 5}', 3)
    assert odd.reasoning is None


@pytest.mark.parametrize(
    "text",
    [
        # the selection is in the first of two objects (the reasoning shows the JSON rule, not the loose one, read it)
        '{"selected_waypoints": [1], "final_reasoning": "ok"} then {"note": "x"}',
        # a '{' that does not start an object, just before one that does
        '{{"selected_waypoints": [1], "final_reasoning": "ok"}',
        # the same with a nested object inside
        '{{"a": {"b": 1}, "selected_waypoints": [1], "final_reasoning": "ok"}',
        # objects before and after the one holding the selection
        '{"x": 1} {"selected_waypoints": [1], "final_reasoning": "ok"} {"y": 2}',
    ],
)
def test_every_json_object_is_tried_in_order(text):
    sel = parse_vlm_selection(text, 3)
    assert (sel.ids, sel.reasoning) == ([1], "ok")


# ------------------------------------------------------------------ validation


def _map():
    occ = np.zeros((4, 5), dtype=bool)  # 5 wide, 4 high
    occ[1, 2] = True
    return occ


@pytest.mark.parametrize(
    "start, goal, message",
    [
        ((9, 1), (0, 0), "start (9, 1) is outside the 5 x 4 map"),
        ((0, 4), (0, 0), "start (0, 4) is outside the 5 x 4 map"),
        ((0, 0), (-1, 0), "goal (-1, 0) is outside the 5 x 4 map"),
        ((0, 0), (2, 1), "goal (2, 1) is on a blocked cell"),
        ((0, 0), ("a", 1), "goal must be an (x, y) pair of integers, got ('a', 1)"),
        ((True, 0), (1, 1), "start must be an (x, y) pair of integers, got (True, 0)"),
    ],
)
def test_validation_messages_name_the_endpoint(start, goal, message):
    with pytest.raises(InputError) as info:
        validate_waypoints([], _map(), start, goal)
    assert str(info.value) == message


def test_validation_other_messages():
    with pytest.raises(InputError) as info:
        validate_waypoints([(1, 1, 1)], _map(), (0, 0), (4, 3))
    assert str(info.value) == "waypoint must be an (x, y) pair of integers, got (1, 1, 1)"
    with pytest.raises(InputError) as info:
        validate_waypoints([], np.zeros(5, bool), (0, 0), (4, 3))
    assert str(info.value) == "occupancy must be a 2-D array, got shape (5,)"
    with pytest.raises(InputError) as info:
        validate_waypoints([], _map(), (0, 0), (4, 3), snap_radius=-1)
    assert str(info.value) == "snap_radius must be >= 0, got -1"


def test_waypoints_on_the_first_and_last_rows_and_columns_are_inside():
    v = validate_waypoints([(0, 2), (3, 0), (4, 1), (1, 3)], _map(), (0, 0), (4, 3))
    assert v.waypoints == [(0, 2), (3, 0), (4, 1), (1, 3)] and v.dropped == []
    out = validate_waypoints([(5, 1), (1, 4), (-1, 1), (1, -1)], _map(), (0, 0), (4, 3))
    assert v.targets[0] == (0, 0) and out.waypoints == []
    assert [why for _, why in out.dropped] == ["outside"] * 4


def _nearest_free_brute(occ, p, r):
    h, w = occ.shape
    best = None
    for y in range(h):
        for x in range(w):
            if occ[y, x] or max(abs(x - p[0]), abs(y - p[1])) > r:
                continue
            key = ((x - p[0]) ** 2 + (y - p[1]) ** 2, x, y)
            best = key if best is None or key < best else best
    return None if best is None else best[1:]


def test_snapping_moves_to_the_brute_force_nearest_free_cell():
    rng = random.Random(5)
    nprng = np.random.default_rng(5)
    checked = snapped = 0
    for _ in range(60):
        h, w = rng.randint(3, 9), rng.randint(3, 9)
        occ = nprng.random((h, w)) < 0.5
        free = [(x, y) for y in range(h) for x in range(w) if not occ[y, x]]
        if len(free) < 3:
            continue
        s, g = free[0], free[-1]
        for _ in range(10):
            p = (rng.randint(-3, w + 2), rng.randint(-3, h + 2))
            inside = 0 <= p[0] < w and 0 <= p[1] < h
            if p in (s, g) or (inside and not occ[p[1], p[0]]):
                continue
            r = rng.randint(1, 4)
            v = validate_waypoints([p], occ, s, g, snap_radius=r)
            want = _nearest_free_brute(occ, p, r)
            if want is None or want in (s, g):
                assert v.waypoints == [] and v.dropped == [(p, "blocked" if inside else "outside")]
            else:
                assert v.snapped == [(p, want)] and v.waypoints == [want], (occ, p, r)
                snapped += 1
            checked += 1
    assert checked > 200 and snapped > 100
