"""How the LLM reply parser finds lists in running text (docs/design.md section 6).

Written against the mutants mutmut left alive in parsing.py's scanners: each
case is one way a scanner a character off, or one that stops too early, would
read a reply differently (a later list missed, two adjacent lists read as
one, a nested list taken apart, a cut-off echo not named as such).
"""

import pytest

from mmp_astar.errors import ModelOutputError
from mmp_astar.guidance.parsing import parse_llm_waypoints, parse_vlm_selection, validate_waypoints

NOT_OURS = "starts not at this query's start and ends not at its goal"


def test_a_list_after_a_bracket_of_words_is_found():
    p = parse_llm_waypoints("see [a, b] and [1, x] then [[1, 2], [3, 4]]")
    assert (p.points, p.source, p.rounded, p.truncated) == ([(1, 2), (3, 4)], "last_list", False, False)


def test_adjacent_lists_are_two_lists():
    assert parse_llm_waypoints("[[1, 2], [3, 4]][[5, 6], [7, 8]]").points == [(5, 6), (7, 8)]


def test_a_bare_sequence_of_pairs_without_separators():
    p = parse_llm_waypoints("Generated Path: [1, 2][3, 4] [5, 6]")
    assert (p.points, p.source) == ([(1, 2), (3, 4), (5, 6)], "generated_path")


def test_every_bare_list_after_a_marked_one_is_seen():
    # The marked list joins the start; the bare ones after it (the first right
    # at its end) are each refused, in reply order, for not joining the query.
    text = "Generated Path: [[1, 2], [3, 4]][[5, 6], [7, 8]] or [[9, 9], [8, 8]], else [[7, 7], [6, 6]]"
    p = parse_llm_waypoints(text, start=(1, 2), goal=(30, 30))
    assert (p.points, p.source) == ([(1, 2), (3, 4)], "generated_path")
    assert p.rejected == [([(5, 6), (7, 8)], NOT_OURS), ([(9, 9), (8, 8)], NOT_OURS), ([(7, 7), (6, 6)], NOT_OURS)]
    # Each list's number in the reply: the three refused ones share a reason, not a number.
    assert (p.taken_list, p.rejected_lists) == (1, [2, 3, 4])


def test_refused_lists_are_numbered_in_reply_order_when_none_is_taken():
    demo = [("demonstration 1 path", [(6, 6), (38, 4), (39, 5)])]
    text = "[[6, 6], [38, 4], [39, 5]] and again [[6, 6], [38, 4], [39, 5]]"
    with pytest.raises(ModelOutputError) as err:
        parse_llm_waypoints(text, start=(1, 1), goal=(30, 30), prompt_lists=demo)
    assert err.value.rejected_lists == [1, 2]
    assert [why for _, why in err.value.rejected] == ["echo of the prompt (demonstration 1 path)"] * 2


def test_a_list_of_lists_of_pairs_is_skipped_whole():
    with pytest.raises(ModelOutputError) as err:
        parse_llm_waypoints("[[[1, 2], [3, 4]], [[5, 6], [7, 8]]]")
    assert str(err.value) == "no waypoint list [[x, y], ...] found in the LLM reply"


def test_selected_point_lines_are_complete_and_a_single_one_counts():
    p = parse_llm_waypoints("Selected Point: [5, 10]\nSelected Point: [12, 2]\n")
    assert (p.points, p.source, p.truncated, p.rounded) == ([(5, 10), (12, 2)], "selected_points", False, False)
    one = parse_llm_waypoints("First iteration\nSelected Point: [5, 10]\n")
    assert (one.points, one.source) == ([(5, 10)], "selected_points")


def test_a_cut_off_echo_of_the_prompt_is_named_so():
    demo = [("demonstration 1 path", [(6, 6), (38, 4), (39, 5), (44, 24)])]
    with pytest.raises(ModelOutputError) as err:
        parse_llm_waypoints("[[6, 6], [38, 4], [39", prompt_lists=demo, finish_reason="length")
    assert err.value.rejected == [([(6, 6), (38, 4)], "echo of the prompt (demonstration 1 path, cut off)")]
    assert str(err.value) == (
        "no usable waypoint list in the LLM reply: refused [[6, 6], [38, 4]] "
        "(echo of the prompt (demonstration 1 path, cut off)) "
        "(the reply was cut at the token limit)"
    )


@pytest.mark.parametrize(
    "n,shown",
    [
        (6, "[1, 1], [2, 2], [3, 3], [4, 4], [5, 5], [6, 6]"),
        (7, "[1, 1], [2, 2], [3, 3], [4, 4], [5, 5], [6, 6], ..."),
    ],
)
def test_a_refused_list_shows_its_first_six_points(n, shown):
    points = [(i, i) for i in range(1, n + 1)]
    with pytest.raises(ModelOutputError) as err:
        parse_llm_waypoints(str([list(p) for p in points]), prompt_lists=[("the path", points)])
    assert (
        str(err.value) == f"no usable waypoint list in the LLM reply: refused [{shown}] (echo of the prompt (the path))"
    )


def test_a_vlm_reply_without_ids_is_an_error():
    for text in ("I would keep the first two.", '{"final_reasoning": "all fine"}'):
        with pytest.raises(ModelOutputError) as err:
            parse_vlm_selection(text, 3)
        assert str(err.value) == "no selected_waypoints found in the VLM reply"


def test_snapping_goes_to_the_nearest_free_cell_and_radius_zero_snaps_nothing():
    import numpy as np

    occ = np.zeros((5, 5), bool)
    occ[2, 1:4] = True  # a wall on row 2, x = 1..3
    start, goal = (0, 0), (4, 4)
    snapped = validate_waypoints([(2, 2)], occ, start, goal, snap_radius=1)
    assert snapped.waypoints == [(2, 1)] and snapped.snapped == [((2, 2), (2, 1))]  # (2, 1), (2, 3) tie: smaller y
    assert validate_waypoints([(2, 2)], occ, start, goal).dropped == [((2, 2), "blocked")]
    far = validate_waypoints([(9, 9)], occ, start, goal, snap_radius=2)  # the window lies off the map
    assert far.waypoints == [] and far.dropped == [((9, 9), "outside")]
    edge = validate_waypoints([(5, 2)], occ, start, goal, snap_radius=1)
    assert edge.waypoints == [(4, 2)]


def test_a_bracket_that_opens_no_clean_list_is_stepped_over_by_one():
    assert parse_llm_waypoints("[x[[1, 2], [3, 4]]").points == [(1, 2), (3, 4)]
    # The clean list starts one character after the unclean one.
    assert parse_llm_waypoints("[[[1, 2], [3, 4]]x]").points == [(1, 2), (3, 4)]


@pytest.mark.parametrize("n,tail", [(3, ""), (4, "; and 1 more"), (5, "; and 2 more")])
def test_the_error_names_the_first_three_refused_lists(n, tail):
    lists = [[(i, 0), (i, 1)] for i in range(1, n + 1)]
    text = " ".join(str([list(p) for p in points]) for points in lists)
    with pytest.raises(ModelOutputError) as err:
        parse_llm_waypoints(text, prompt_lists=[(f"list {i}", points) for i, points in enumerate(lists, 1)])
    shown = "; ".join(f"[[{i}, 0], [{i}, 1]] (echo of the prompt (list {i}))" for i in range(1, 4))
    assert str(err.value) == f"no usable waypoint list in the LLM reply: refused {shown}{tail}"
    assert len(err.value.rejected) == n


@pytest.mark.parametrize(
    "text,rounded",
    [
        ("[[5.4, 10], [12, 2]]", True),
        ("[[5, 10], [12, 2.5]]", True),
        ("[[5, 10], [12.0, 2]]", False),
        ("[[5, 10], [12, 2]]", False),
    ],
)
def test_rounding_is_noticed_in_either_coordinate(text, rounded):
    assert parse_llm_waypoints(text).rounded is rounded


def test_a_vlm_reply_in_a_code_fence_with_prose_around():
    text = 'Here:\n```json\n{"selected_waypoints": [2, 1], "final_reasoning": "clear"}\n```\nDone.'
    sel = parse_vlm_selection(text, 3)
    assert (sel.ids, sel.reasoning, sel.ignored) == ([2, 1], "clear", [])
    # The object cut after its list: no JSON decodes, the loose reading takes the list.
    assert parse_vlm_selection('```json\n{"selected_waypoints": [3, 1], "final_rea', 3).ids == [3, 1]
    with pytest.raises(ModelOutputError):  # cut inside the list: which ids were meant is unknown
        parse_vlm_selection('```json\n{"selected_waypoints": [3, 1', 3)


def test_a_selected_point_line_holds_one_point():
    # A line with two pairs is no RePE point (nor a list of pairs); the group keeps the others.
    p = parse_llm_waypoints("Selected Point: [5, 10], [7, 7]\nSelected Point: [12, 2]\n")
    assert (p.points, p.source) == ([(12, 2)], "selected_points")
