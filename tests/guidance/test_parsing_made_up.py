"""A worked example the model made up, and what a reply that gave nothing was.

A small model often writes an example of its own before (or instead of)
answering: "Start Point: [7, 7] / Goal Point: [10, 10] ... Generated Path:
[[7, 7], [10, 10], [10, 24], ...]" for a query from (73, 34) to (7, 33). A
list written under a Start Point / Goal Point that are not the query's answers
another problem, whatever the words around it (parsing.parse_llm_waypoints,
docs/design.md section 6). The kinds of failed replies
(parsing.failure_kind_of_reply) are read off each crafted reply by hand.
"""

import pytest

from mmp_astar.errors import ModelOutputError
from mmp_astar.guidance.parsing import failure_kind_of_reply, parse_llm_waypoints, template_marker

START, GOAL = (73, 34), (7, 33)
MADE_UP = "written under Start Point [7, 7] / Goal Point [10, 10], not this query's (a problem the reply made up)"
# The issue's reply, in the shape the model wrote it: its own example, ending at this query's goal.
ISSUES_REPLY = (
    "Let me show how this works on a small example.\n"
    "Start Point: [7, 7]\nGoal Point: [10, 10]\n"
    "Horizontal Barriers: [[8, 1, 9]]\nVertical Barriers: []\n"
    "Generated Path: [[7, 7], [10, 10], [10, 24], [7, 33]]\n"
)


def refused(text, **kw):
    with pytest.raises(ModelOutputError) as info:
        parse_llm_waypoints(text, start=START, goal=GOAL, **kw)
    return info.value


def test_the_issues_made_up_example_is_refused_with_its_reason():
    err = refused(ISSUES_REPLY)
    # Its last point is this query's goal: it would have been taken by the rule
    # "the last list that touches this query"; the heading says whose it is.
    assert err.rejected == [([(7, 7), (10, 10), (10, 24), (7, 33)], MADE_UP)]
    assert err.kind == "echo refused"
    assert (
        str(err)
        == f"no usable waypoint list in the LLM reply: refused [[7, 7], [10, 10], [10, 24], [7, 33]] ({MADE_UP})"
    )


def test_the_answer_after_a_made_up_example_is_taken():
    text = (
        ISSUES_REPLY
        + "\nNow our query.\nStart Point: [73, 34]\nGoal Point: [7, 33]\nGenerated Path: [[73, 34], [40, 20], [7, 33]]"
    )
    p = parse_llm_waypoints(text, start=START, goal=GOAL)
    assert p.points == [(73, 34), (40, 20), (7, 33)]
    assert p.rejected == [([(7, 7), (10, 10), (10, 24), (7, 33)], MADE_UP)]


@pytest.mark.parametrize(
    "heading",
    [
        "Start Point: [7, 7]\nGoal Point: [10, 10]\n",
        "**Start Point:** (7, 7)\n**Goal Point:** (10, 10)\n",
        "Example: start (7, 7), goal (10, 10).\n",
        "The start position is [7, 7] and the end point = [10, 10].\n",
        "Starting point: [7,7]; target: [10,10]\n",
        '{"start": [7, 7], "goal": [10, 10]}\n',
    ],
)
@pytest.mark.parametrize("lead", ["Generated Path: ", "Path: ", "The path is ", ""])
def test_whatever_the_wording_the_made_up_problem_is_refused(heading, lead):
    err = refused(heading + lead + "[[7, 7], [9, 8], [10, 10]]\n")
    assert err.rejected == [([(7, 7), (9, 8), (10, 10)], MADE_UP)]


def test_prose_naming_the_start_and_goal_is_no_heading():
    # "from the start point to the goal point" gives no point: the example's
    # heading still rules the list after it (a heading there would give the list no owner).
    text = (
        "Start Point: [7, 7]\nGoal Point: [10, 10]\n"
        "We go from the start point to the goal point around the wall.\n"
        "Generated Path: [[7, 7], [9, 8], [10, 10]]\n"
    )
    assert refused(text).rejected == [([(7, 7), (9, 8), (10, 10)], MADE_UP)]


def test_a_heading_naming_one_of_this_querys_ends_is_this_querys():
    for heading in ("Start Point: [73, 34]\nGoal Point: [10, 10]\n", "Start Point: [7, 7]\nGoal Point: [7, 33]\n"):
        p = parse_llm_waypoints(heading + "Generated Path: [[7, 7], [30, 30], [10, 10]]", start=START, goal=GOAL)
        assert p.points == [(7, 7), (30, 30), (10, 10)]


def test_a_path_from_this_querys_start_to_its_goal_is_taken_under_any_heading():
    text = "Start Point: [7, 7]\nGoal Point: [10, 10]\nGenerated Path: [[73, 34], [40, 20], [7, 33]]"
    assert parse_llm_waypoints(text, start=START, goal=GOAL).points == [(73, 34), (40, 20), (7, 33)]


def test_barrier_words_are_no_heading():
    # The prompt's own wording "[y, x_start, x_end]" names no start: nothing is refused for it.
    text = "Horizontal barriers are written as [y, x_start, x_end].\nGenerated Path: [[73, 34], [7, 33]]"
    p = parse_llm_waypoints(text, start=START, goal=GOAL)
    assert p.points == [(73, 34), (7, 33)] and p.rejected == []


# ------------------------------------------------------------------ what a failed reply was


@pytest.mark.parametrize(
    "text, finish, kind",
    [
        ("I would go around the wall on its left side.", "stop", "no list"),
        ("Generated Path:\nなります\nなります", "length", "no list (cut at token limit)"),
        (ISSUES_REPLY, "stop", "echo refused"),
        (
            "[/INST] Start Point: [7, 7]\nGoal Point: [10, 10]\nGenerated Path: [[7, 7], [10, 10]]",
            "stop",
            "template echo",
        ),
        ("  <start_of_turn>model\nThe path goes", "length", "template echo"),
        ("<|im_start|>assistant\n", "stop", "template echo"),
        ("I'm sorry, but I can't help with planning this path.", "stop", "refused"),
        ("I cannot determine a path from the information given.", "stop", "refused"),
    ],
)
def test_the_kind_of_a_reply_that_gave_nothing(text, finish, kind):
    assert refused(text, finish_reason=finish).kind == kind


def test_an_empty_reply_is_no_list():
    assert refused("   ", finish_reason="length").kind == "no list (cut at token limit)"
    assert refused("").kind == "no list"


def test_kinds_by_the_rule_alone():
    assert failure_kind_of_reply("Sorry, I can not do that", refusal=False) == "refused"
    assert failure_kind_of_reply("anything", refusal=True) == "refused"
    assert failure_kind_of_reply("[INST] hello", refusal=True) == "template echo"
    # A refusal phrase after lists that were refused is the echo, not the refusal.
    assert failure_kind_of_reply("I cannot... [[1, 1], [2, 2]]", refused_lists=True) == "echo refused"
    assert template_marker("\n <|start_header_id|>assistant") == "<|start_header_id|>"
    assert template_marker("The [/INST] marker in the middle") is None
