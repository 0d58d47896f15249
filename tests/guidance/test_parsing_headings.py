"""The "Start Point / Goal Point" heading rule of the LLM reply parser.

A small model often re-writes a worked example of the prompt with changed
numbers under that example's own heading; such a list answers another query
and must not be taken (parsing.parse_llm_waypoints, docs/design.md section 6). A heading
belongs to the text up to the next heading; it names a query by its start or
its goal, each given as one (x, y) pair. Each case below is built so that a
heading read a little wrongly (the next heading's goal borrowed, a two-pair
"point" taken as a point, a start-only heading ignored) changes the verdict.
"""

import pytest

from mmp_astar.errors import ModelOutputError
from mmp_astar.guidance.parsing import parse_llm_waypoints

START, GOAL = (2, 2), (17, 9)
OTHERS = [("demonstration 1", (6, 6), (44, 24)), ("demonstration 2", (5, 15), (45, 16))]
OURS = "Start Point: [2, 2]\nGoal Point: [17, 9]\nGenerated Path: [[2, 2], [5, 10], [17, 9]]\n"
NOT_OURS = "starts not at this query's start and ends not at its goal"


def under(name):
    return f"written under the Start Point / Goal Point of {name}, not this query's"


def parse(text):
    return parse_llm_waypoints(text, start=START, goal=GOAL, other_queries=OTHERS)


def test_a_full_heading_of_a_worked_example():
    text = "Start Point: [6, 6]\nGoal Point: [44, 24]\nGenerated Path: [[6, 6], [20, 20], [30, 30]]\n" + OURS
    p = parse(text)
    assert p.points == [(2, 2), (5, 10), (17, 9)]
    assert p.rejected == [([(6, 6), (20, 20), (30, 30)], under("demonstration 1"))]


def test_a_start_only_heading_does_not_borrow_the_next_headings_goal():
    # The first heading names demonstration 2's start and no goal; the goal
    # after the next heading is this query's and must not count for it.
    text = "Start Point: [5, 15]\nPath: [[5, 15], [9, 9]]\n" + OURS
    p = parse(text)
    assert p.points == [(2, 2), (5, 10), (17, 9)]
    assert p.rejected == [([(5, 15), (9, 9)], under("demonstration 2"))]


def test_with_three_headings_each_ends_at_the_next():
    text = (
        "Start Point: [5, 15]\nPath: [[5, 15], [9, 9]]\n"
        + OURS
        + "Start Point: [6, 6]\nGoal Point: [44, 24]\nGenerated Path: [[6, 6], [7, 7]]\n"
    )
    p = parse(text)
    assert p.points == [(2, 2), (5, 10), (17, 9)]
    assert p.rejected == [([(5, 15), (9, 9)], under("demonstration 2")), ([(6, 6), (7, 7)], under("demonstration 1"))]


def test_a_goal_only_heading_names_its_query():
    text = "Start Point: somewhere\nGoal Point: [45, 16]\nPath: [[3, 3], [45, 16], [8, 8]]\n" + OURS
    p = parse(text)
    assert p.rejected == [([(3, 3), (45, 16), (8, 8)], under("demonstration 2"))]


def test_a_heading_with_two_pairs_names_no_point():
    # "Start Point: [6, 6], [8, 8]" gives no single point: the heading names
    # nothing, and the list under it is refused only for not joining this query.
    text = "Start Point: [6, 6], [8, 8]\nGoal Point: [44, 24], [1, 1]\nPath: [[3, 3], [4, 4]]\n" + OURS
    p = parse(text)
    assert p.rejected == [([(3, 3), (4, 4)], NOT_OURS)]


def test_a_heading_naming_this_querys_start_is_this_querys():
    # This query's start with a demonstration's goal: the model's own query.
    text = "Start Point: [2, 2]\nGoal Point: [44, 24]\nGenerated Path: [[2, 2], [30, 3]]\n"
    assert parse(text).points == [(2, 2), (30, 3)]


def test_without_other_queries_a_foreign_heading_is_a_made_up_problem():
    # No demonstration names (6, 6) / (44, 24) here: the heading still names
    # neither of this query's ends, so the list under it answers another problem.
    text = "Start Point: [6, 6]\nGoal Point: [44, 24]\nGenerated Path: [[6, 6], [20, 20], [30, 30]]\n"
    with pytest.raises(ModelOutputError) as bare:
        parse_llm_waypoints(text, start=START, goal=GOAL)
    assert bare.value.rejected == [
        (
            [(6, 6), (20, 20), (30, 30)],
            "written under Start Point [6, 6] / Goal Point [44, 24], not this query's (a problem the reply made up)",
        )
    ]
    # Without the query's ends nothing is foreign: the list is taken.
    assert parse_llm_waypoints(text).points == [(6, 6), (20, 20), (30, 30)]
    with pytest.raises(ModelOutputError) as err:
        parse(text)
    assert str(err.value) == (
        f"no usable waypoint list in the LLM reply: refused [[6, 6], [20, 20], [30, 30]] ({under('demonstration 1')})"
    )


def test_a_heading_naming_this_querys_goal_is_this_querys():
    text = "Start Point: [6, 6]\nGoal Point: [17, 9]\nGenerated Path: [[6, 6], [12, 2], [17, 9]]\n"
    assert parse(text).points == [(6, 6), (12, 2), (17, 9)]
