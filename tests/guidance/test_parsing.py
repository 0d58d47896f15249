"""Parsing of LLM/VLM replies and waypoint validation (paper Sec. 3.3-3.4)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmp_astar.errors import InputError, ModelOutputError
from mmp_astar.guidance.parsing import (
    parse_llm_waypoints,
    parse_vlm_selection,
    round_half_away,
    validate_waypoints,
)
from mmp_astar.guidance.prompts import LLM_VARIANTS, render_llm_prompt

# ----------------------------------------------------------------- LLM corpus

# (reply, expected points, expected source)
LLM_CORPUS = [
    ("Generated Path: [[5, 5], [26, 9], [25, 23], [20, 20]]", [(5, 5), (26, 9), (25, 23), (20, 20)], "generated_path"),
    # chatty model, markdown bold marker, code fence with language tag
    (
        "Sure! Here is a path that avoids the walls.\n\n**Generated Path:**\n```json\n"
        "[[2, 3], [10, 4], [12, 20]]\n```\nLet me know if you need anything else.",
        [(2, 3), (10, 4), (12, 20)],
        "generated_path",
    ),
    # tuples instead of lists, odd spacing, newlines inside the list
    ("Generated Path: [ (1,1) ,( 4 , 9 ),\n (7,7)]", [(1, 1), (4, 9), (7, 7)], "generated_path"),
    # bare sequence of pairs without outer brackets
    ("Generated Path: [3, 3], [8, 1], [9, 9]", [(3, 3), (8, 1), (9, 9)], "generated_path"),
    # the format line echoed first, the real answer last
    (
        'Format: "Generated Path: [[x1, y1], [x2, y2], ...]".\nGenerated Path: [[0, 0], [4, 4]]',
        [(0, 0), (4, 4)],
        "generated_path",
    ),
    # a revised answer: the last list wins
    (
        "Generated Path: [[1, 1], [5, 5]]\nWait, [5, 5] is blocked.\nGenerated Path: [[1, 1], [6, 4], [9, 9]]",
        [(1, 1), (6, 4), (9, 9)],
        "generated_path",
    ),
    # the last marker is unusable (ellipsis) -> the earlier good one
    (
        "Generated Path: [[1, 2], [3, 4]]\nIn general: Generated Path: [[x1, y1], ...]",
        [(1, 2), (3, 4)],
        "generated_path",
    ),
    # floats, rounded half away from zero
    ("Generated Path: [[5.0, 5.0], [26.5, 9.49], [2.5, 23.51]]", [(5, 5), (27, 9), (3, 24)], "generated_path"),
    # lower case marker with '='
    ("generated path = [[7, 8], [9, 10]]", [(7, 8), (9, 10)], "generated_path"),
    # RePE without a final list: the Selected Point lines
    (
        "-- First Iteration on [5, 5]\nThought: go right.\nSelected Point: [26, 9]\nEvaluation: ok\n"
        "-- Second Iteration on [26, 9]\nSelected Point: (25, 23)\nSelected Point: [20, 20]",
        [(26, 9), (25, 23), (20, 20)],
        "selected_points",
    ),
    # no marker at all, the path given as the last list of pairs
    ("I would go [[1, 1], [2, 8], [9, 9]] which is short.", [(1, 1), (2, 8), (9, 9)], "last_list"),
    # barrier lists echoed back before a real path
    (
        "Horizontal Barriers: [[10, 0, 25], [15, 30, 50]]\nGenerated Path: [[5, 5], [26, 9], [20, 20]]",
        [(5, 5), (26, 9), (20, 20)],
        "generated_path",
    ),
]


@pytest.mark.parametrize("reply,points,source", LLM_CORPUS)
def test_llm_corpus(reply, points, source):
    parsed = parse_llm_waypoints(reply)
    assert parsed.points == points
    assert parsed.source == source
    assert all(isinstance(v, int) for p in parsed.points for v in p)


def test_rounded_flag():
    assert parse_llm_waypoints("Generated Path: [[1.5, 2], [3, 4]]").rounded
    assert not parse_llm_waypoints("Generated Path: [[1, 2], [3, 4]]").rounded


LLM_FAILURES = [
    "",
    "   \n",
    "I cannot find a path, the goal is enclosed.",
    # triples are barrier lists, never waypoints
    "Generated Path: [[10, 0, 25], [15, 30, 50]]",
    "Horizontal Barriers: [[10, 0, 25], [15, 30, 50]]\nVertical Barriers: [[25, 10, 22]]",
    # placeholders only
    "Generated Path: [[x1, y1], [x2, y2], ...]",
    # a mixed list is not a path either
    "Generated Path: [[1, 2], [3, 4, 5]]",
    # a single point is not a path (no marker, no Selected Point)
    "Start Point: [5, 5]",
]


@pytest.mark.parametrize("reply", LLM_FAILURES)
def test_llm_failures(reply):
    with pytest.raises(ModelOutputError):
        parse_llm_waypoints(reply)


def test_round_half_away():
    assert [round_half_away(v) for v in (0.5, 1.5, 2.5, -0.5, -2.5, 2.49, 2.51)] == [1, 2, 3, -1, -3, 2, 3]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 400), st.integers(0, 400)), min_size=1, max_size=12),
    st.sampled_from(["[{x}, {y}]", "({x},{y})", "[ {x} ,{y} ]"]),
    st.text(alphabet="abc .\n:", max_size=20),
)
def test_llm_roundtrip(points, style, prose):
    inner = ", ".join(style.format(x=x, y=y) for x, y in points)
    reply = f"{prose}\nGenerated Path: [{inner}]\n{prose}"
    assert parse_llm_waypoints(reply).points == points


# ------------------------------------------------- cut-off replies (token limit)

# (reply, expected points): the reply ends inside the list, as when the
# endpoint stops at max_tokens (finish_reason "length").
TRUNCATED = [
    # a cut-off reply as a model sent it: every point complete, only the closing bracket missing
    ("Generated Path: [[5, 5], [26, 9], [25, 23], [20, 20]", [(5, 5), (26, 9), (25, 23), (20, 20)]),
    # cut inside a pair: "[25, 2" may be "[25, 23]", so it is left out
    ("Generated Path: [[5, 5], [26, 9], [25, 2", [(5, 5), (26, 9)]),
    ("Generated Path: [[5, 5], [26, 9], [25", [(5, 5), (26, 9)]),
    ("Generated Path: [[5, 5], [26, 9],\n", [(5, 5), (26, 9)]),
    # one complete point after the marker is still an answer
    ("Thought: go left.\nGenerated Path: [[5, 5], [2", [(5, 5)]),
    # bare sequence of pairs, cut
    ("Generated Path: [5, 5], [26, 9], [25, 2", [(5, 5), (26, 9)]),
    # no marker (the standard prompt ends with "Generated Path:"), cut
    ("[[96, 50], [60, 30], [41, 2", [(96, 50), (60, 30)]),
]


@pytest.mark.parametrize("reply,points", TRUNCATED)
def test_cut_off_reply_keeps_its_complete_points(reply, points):
    parsed = parse_llm_waypoints(reply, finish_reason="length")
    assert parsed.points == points
    assert parsed.truncated


def test_closed_list_is_not_truncated():
    assert not parse_llm_waypoints("Generated Path: [[5, 5], [26, 9]]").truncated


@pytest.mark.parametrize(
    "reply",
    [
        "Horizontal Barriers: [[14, 1, 32], [22, 10",  # cut barrier triples are still no path
        "Generated Path: [[5, 5",  # no complete point
        "[[96, 50], [6",  # a bare list needs two complete points
        "Generated Path: [[5, 5], [26, 9], and then",  # words inside the list: not a cut, just no list
    ],
)
def test_cut_off_reply_without_complete_points_fails(reply):
    with pytest.raises(ModelOutputError):
        parse_llm_waypoints(reply, finish_reason="length")


def test_error_says_the_reply_was_cut():
    with pytest.raises(ModelOutputError, match="cut at the token limit"):
        parse_llm_waypoints("Generated Path: [[5, 5", finish_reason="length")
    with pytest.raises(ModelOutputError) as info:
        parse_llm_waypoints("Generated Path: [[5, 5", finish_reason="stop")
    assert "token limit" not in str(info.value)


# ------------------------------------------------ several candidate paths in one reply

START, GOAL = (96, 50), (5, 10)


def test_prefers_this_querys_path_over_an_invented_next_example():
    # A few-shot completion model answers, then writes a new example of its own.
    reply = (
        "[[96, 50], [60, 30], [5, 10]]\n\nStart Point: [3, 3]\nGoal Point: [40, 25]\n"
        "Horizontal Barriers: [[10, 1, 20]]\nVertical Barriers: [[30, 2, 28]]\n"
        "Generated Path: [[3, 3], [31, 1], [40, 25]]"
    )
    parsed = parse_llm_waypoints(reply, start=START, goal=GOAL)
    assert parsed.points == [(96, 50), (60, 30), (5, 10)]
    assert parsed.rejected == [
        (
            [(3, 3), (31, 1), (40, 25)],
            "written under Start Point [3, 3] / Goal Point [40, 25], not this query's (a problem the reply made up)",
        )
    ]
    # Without the query's ends the old rule stands: a marked path wins.
    assert parse_llm_waypoints(reply).points == [(3, 3), (31, 1), (40, 25)]


def test_last_of_the_paths_that_touch_the_query_wins():
    reply = (
        "Generated Path: [[96, 50], [70, 20], [5, 10]]\nWait, [70, 20] is blocked.\n"
        "Generated Path: [[96, 50], [60, 45], [5, 10]]\n"
        "For comparison: Generated Path: [[1, 1], [2, 2], [3, 3]]"
    )
    parsed = parse_llm_waypoints(reply, start=START, goal=GOAL)
    assert parsed.points == [(96, 50), (60, 45), (5, 10)]
    # the earlier revision is superseded, not refused; the stray one is reported
    assert [p for p, _ in parsed.rejected] == [[(1, 1), (2, 2), (3, 3)]]


def test_a_path_that_only_ends_at_the_goal_counts():
    reply = "Generated Path: [[60, 45], [30, 20], [5, 10]]\nGenerated Path: [[7, 7], [8, 8]]"
    assert parse_llm_waypoints(reply, start=START, goal=GOAL).points == [(60, 45), (30, 20), (5, 10)]


def test_a_complete_path_beats_a_later_cut_off_one():
    reply = "Generated Path: [[96, 50], [60, 45], [5, 10]]\nOr shorter: Generated Path: [[96, 50], [5"
    parsed = parse_llm_waypoints(reply, start=START, goal=GOAL, finish_reason="length")
    assert parsed.points == [(96, 50), (60, 45), (5, 10)] and not parsed.truncated


def test_no_path_touches_the_query_takes_the_last():
    # Inner waypoints only (validation adds start and goal): still an answer.
    reply = "Generated Path: [[50, 40], [20, 20]]\nGenerated Path: [[50, 30], [20, 15]]"
    parsed = parse_llm_waypoints(reply, start=START, goal=GOAL)
    assert parsed.points == [(50, 30), (20, 15)] and parsed.rejected == []


def test_lists_given_as_prompt_lists_are_refused():
    demo = [(5, 15), (10, 23), (40, 23), (45, 16)]
    lists = [("demonstration 2 path", demo)]
    reply = "Generated Path: [[5, 15], [10, 23], [40, 23], [45, 16]]"
    with pytest.raises(ModelOutputError, match=r"refused \[\[5, 15\], .*demonstration 2 path"):
        parse_llm_waypoints(reply, start=START, goal=GOAL, prompt_lists=lists)
    # a cut-off echo is refused too (a prefix of the demonstration) ...
    with pytest.raises(ModelOutputError, match="cut off"):
        parse_llm_waypoints("Generated Path: [[5, 15], [10, 23], [4", prompt_lists=lists)
    # ... and an echo never hides a real answer after it
    parsed = parse_llm_waypoints(
        reply + "\nGenerated Path: [[60, 45], [5, 10]]", start=START, goal=GOAL, prompt_lists=lists
    )
    assert parsed.points == [(60, 45), (5, 10)]
    assert parsed.rejected == [(demo, "echo of the prompt (demonstration 2 path)")]


def test_a_path_between_another_querys_ends_is_refused():
    queries = [("demonstration 2", (5, 15), (45, 16))]
    reply = "Generated Path: [[5, 15], [12, 30], [45, 16]]"  # not the demonstration's path, but its ends
    with pytest.raises(ModelOutputError, match="start and goal of demonstration 2"):
        parse_llm_waypoints(reply, start=START, goal=GOAL, other_queries=queries)
    # asked that very query, the same reply is the answer
    parsed = parse_llm_waypoints(
        reply,
        start=(5, 15),
        goal=(45, 16),
        other_queries=queries,
        prompt_lists=[("demonstration 2 path", [(5, 15), (12, 30), (45, 16)])],
    )
    assert parsed.points == [(5, 15), (12, 30), (45, 16)]


# ------------------------------------------- replies that echo our real prompts

# The query a small model echoed the prompt on: a 101 x 61 map, start (96, 50), goal (5, 10).
QUERY_HB, QUERY_VB = [[30, 10, 90]], [[50, 5, 29]]
ANSWER = [(96, 50), (60, 31), (5, 10)]


def query_prompt(variant):
    occ = np.zeros((61, 101), dtype=bool)
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    occ[30, 10:91] = True
    occ[5:30, 50] = True
    scene = SimpleNamespace(
        width=101,
        height=61,
        occupancy=occ,
        horizontal_barriers=QUERY_HB,
        vertical_barriers=QUERY_VB,
        irregular_obstacles=[],
        barrier_source="barriers",
    )
    return render_llm_prompt(variant, scene, START, GOAL)


def parse_for(prompt, reply, **kw):
    return parse_llm_waypoints(
        reply, start=START, goal=GOAL, prompt_lists=prompt.prompt_lists, other_queries=prompt.other_queries, **kw
    )


# What a model that answers the query writes after the prompt's last line.
ANSWER_TAIL = {
    "standard": " [[96, 50], [60, 31], [5, 10]]",
    "cot": " The straight line from [96, 50] to [5, 10] runs into the horizontal barrier at y=30.\n"
    "Generated Path: [[96, 50], [60, 31], [5, 10]]",
    "repe": "\nThought: The straight line is blocked by the horizontal barrier at y=30.\n"
    "Selected Point: [60, 31]\nEvaluation: The segment is free.\n-- Second Iteration on [60, 31]\n"
    "Thought: The straight line to the goal crosses no barrier.\nSelected Point: [5, 10]\n"
    "Evaluation: The goal is reached.\nGenerated Path: [[96, 50], [60, 31], [5, 10]]",
}


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_echoed_prompt_then_answer_takes_the_answer_and_reports_the_echo(variant):
    prompt = query_prompt(variant)
    demos = prompt.demonstrations
    assert len(demos) == (5 if variant == "standard" else 3)
    parsed = parse_for(prompt, prompt.text + ANSWER_TAIL[variant])
    assert parsed.points == ANSWER
    refused_paths = [p for p, why in parsed.rejected if "path)" in why]
    assert refused_paths == [list(d.path) for d in demos]
    if variant == "repe":  # each worked example's Selected Point lines are refused as one group
        assert [p for p, why in parsed.rejected if "selected points" in why] == [d.selected for d in demos]


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_prompt_echoed_alone_is_no_answer(variant):
    prompt = query_prompt(variant)
    with pytest.raises(ModelOutputError, match=r"refused .*echo of the prompt \(demonstration 1 path\)"):
        parse_for(prompt, prompt.text)


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_echo_from_the_second_example_cut_at_the_token_limit(variant):
    """The model repeated our examples from the second one on and was cut
    off; the second example's path [[5, 15], [10, 23], [40, 23], [45, 16]] was taken."""
    prompt = query_prompt(variant)
    text = prompt.text
    begin = text.index("Start Point: [5, 15]")
    cut = text.index("Start Point: [22, 12]") + 60
    with pytest.raises(ModelOutputError) as info:
        parse_for(prompt, text[begin:cut], finish_reason="length")
    msg = str(info.value)
    assert "[[5, 15], [10, 23], [40, 23], [45, 16]] (echo of the prompt (demonstration 2 path))" in msg
    assert "cut at the token limit" in msg


def test_repe_echo_then_cut_answer_takes_the_querys_selected_points():
    prompt = query_prompt("repe")
    tail = ANSWER_TAIL["repe"]
    reply = prompt.text + tail[: tail.index("Generated Path")]  # cut before the final path
    parsed = parse_for(prompt, reply, finish_reason="length")
    assert parsed.source == "selected_points"
    assert parsed.points == [(60, 31), (5, 10)]


@pytest.mark.parametrize("variant", list(LLM_VARIANTS))
def test_reworded_example_between_its_own_ends_is_refused(variant):
    prompt = query_prompt(variant)
    reply = prompt.text.replace(
        "Generated Path: [[5, 15], [10, 23], [40, 23], [45, 16]]",
        "Generated Path: [[5, 15], [10, 24], [40, 24], [45, 16]]",
    )
    with pytest.raises(ModelOutputError) as info:
        parse_for(prompt, reply)
    assert (
        [(5, 15), (10, 24), (40, 24), (45, 16)],
        "runs between the start and goal of demonstration 2, not this query's",
    ) in info.value.rejected


# ----------------------------------------------------------------- VLM corpus

VLM_CORPUS = [
    ('{"selected_waypoints": [2, 5], "final_reasoning": "open corridor"}', 5, [2, 5], "open corridor"),
    ('Here is my answer:\n```json\n{"selected-waypoints": [3, 1], "final-reasoning": "x"}\n```', 4, [3, 1], "x"),
    # out-of-range, goal id, zero, negative, bool, float, string and duplicates ignored; order kept
    ('{"selected_waypoints": [4, 2, 4, 6, 0, -1, true, 2.0, "3", 1]}', 5, [4, 2, 1], None),
    ('{"Selected Waypoints": []}', 3, [], None),
    # nested one level
    ('{"result": {"selected_waypoints": [1]}}', 2, [1], None),
    # truncated JSON: the id list is still read
    ('{"selected_waypoints": [1, 3], "final_reasoning": "the corridor on the le', 3, [1, 3], None),
    # a JSON example in the prose before the real answer: the last object wins
    ('Format {"selected_waypoints": [1, 2, 3]}. My answer: {"selected_waypoints": [2]}', 3, [2], None),
]


@pytest.mark.parametrize("reply,n,ids,reasoning", VLM_CORPUS)
def test_vlm_corpus(reply, n, ids, reasoning):
    sel = parse_vlm_selection(reply, n)
    assert sel.ids == ids
    assert sel.reasoning == reasoning


def test_vlm_ignored_reported():
    sel = parse_vlm_selection('{"selected_waypoints": [2, 2, 9, "a"]}', 3)
    assert sel.ids == [2]
    assert sel.ignored == [2, 9, "a"]


@pytest.mark.parametrize(
    "reply",
    [
        "",
        "I keep waypoints 1 and 3.",
        '{"keep": [1, 2]}',
        '{"selected_waypoints": "all of them"}',
    ],
)
def test_vlm_failures(reply):
    with pytest.raises(ModelOutputError):
        parse_vlm_selection(reply, 3)


# ----------------------------------------------------------------- validation


def grid():
    occ = np.zeros((10, 12), dtype=bool)  # height 10, width 12, indexed [y, x]
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    occ[5, 2:9] = True  # horizontal wall y=5, x=2..8
    return occ


def test_validation_adds_endpoints_and_drops_bad_points():
    occ = grid()
    v = validate_waypoints([(4, 5), (9, 6), (20, 3), (9, 6), (9, 7)], occ, (3, 2), (3, 8))
    assert v.targets == [(3, 2), (9, 6), (9, 7), (3, 8)]
    assert v.waypoints == [(9, 6), (9, 7)]
    assert v.added_start and v.added_goal
    assert ((4, 5), "blocked") in v.dropped and ((20, 3), "outside") in v.dropped


def test_validation_keeps_given_endpoints_and_removes_inner_copies():
    occ = grid()
    v = validate_waypoints([(3, 2), (3, 2), (10, 4), (3, 8), (10, 7), (3, 8)], occ, (3, 2), (3, 8))
    assert v.targets == [(3, 2), (10, 4), (10, 7), (3, 8)]
    assert not v.added_start and not v.added_goal
    assert ((3, 8), "endpoint") in v.dropped


def test_validation_no_waypoints_left():
    occ = grid()
    v = validate_waypoints([(4, 5), (-1, 3)], occ, (3, 2), (3, 8))
    assert v.targets == [(3, 2), (3, 8)] and v.waypoints == []


def test_snap_radius():
    occ = grid()
    # (4, 5) is blocked; nearest free cells are (4, 4) and (4, 6) at distance 1 -> smaller y first
    v = validate_waypoints([(4, 5)], occ, (3, 2), (3, 8), snap_radius=1)
    assert v.waypoints == [(4, 4)]
    assert v.snapped == [((4, 5), (4, 4))]
    # (12, 3) is outside (width 12); within radius 2 the nearest free cell is (10, 3)
    v = validate_waypoints([(12, 3)], occ, (3, 2), (3, 8), snap_radius=2)
    assert v.waypoints == [(10, 3)]
    # radius too small: dropped
    v = validate_waypoints([(30, 3)], occ, (3, 2), (3, 8), snap_radius=2)
    assert v.waypoints == [] and v.dropped == [((30, 3), "outside")]


def test_snap_off_by_default_and_bad_input():
    occ = grid()
    assert validate_waypoints([(4, 5)], occ, (3, 2), (3, 8)).waypoints == []
    with pytest.raises(InputError):
        validate_waypoints([], occ, (4, 5), (3, 8))  # start blocked
    with pytest.raises(InputError):
        validate_waypoints([], occ, (3, 2), (12, 8))  # goal outside
    with pytest.raises(InputError):
        validate_waypoints([(1.5, 2)], occ, (3, 2), (3, 8))
    with pytest.raises(InputError):
        validate_waypoints([], occ, (3, 2), (3, 8), snap_radius=-1)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 14), st.integers(-3, 12)), max_size=15), st.integers(0, 2))
def test_validation_invariants(points, radius):
    occ = grid()
    s, g = (3, 2), (3, 8)
    v = validate_waypoints(points, occ, s, g, snap_radius=radius)
    assert v.targets[0] == s and v.targets[-1] == g
    for x, y in v.targets:
        assert 0 <= x < 12 and 0 <= y < 10 and not occ[y, x]
    assert all(a != b for a, b in zip(v.targets, v.targets[1:]))
    assert s not in v.waypoints and g not in v.waypoints
