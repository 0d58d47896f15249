"""The parser on replies a real small model gave (tests/guidance/data/gemma3_270m_replies.json,
recorded by scripts/real_model_smoke.sh): it echoed our few-shot prompts, re-wrote
worked examples with changed numbers and ran into the token limit. None of its
lists answers the query asked, so none may be taken as waypoints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mmp_astar.cli.main import select_query
from mmp_astar.errors import ModelOutputError
from mmp_astar.guidance.parsing import parse_llm_waypoints
from mmp_astar.guidance.prompts import render_llm_prompt

from repo_paths import REPO

RECORDED_FILE = Path(__file__).with_name("data") / "gemma3_270m_replies.json"
RECORDED = json.loads(RECORDED_FILE.read_text(encoding="utf-8"))["replies"]


def recorded(prompt):
    [row] = [r for r in RECORDED if r["prompt"] == prompt]
    return row


def refused_by_the_parser(row, map_path):
    """(message, refused lists) of the ModelOutputError of parsing the recorded reply."""
    err = parse_error(row, map_path)
    return str(err), err.rejected


def parse_error(row, map_path):
    """The ModelOutputError of parsing the recorded reply against the prompt it answered."""
    scene, start, goal, _ = select_query(str(map_path), None, row["query_index"], None, None)
    prompt = render_llm_prompt(row["prompt"], scene, start, goal)
    with pytest.raises(ModelOutputError) as info:
        parse_llm_waypoints(
            row["reply"],
            start=start,
            goal=goal,
            prompt_lists=prompt.prompt_lists,
            other_queries=prompt.other_queries,
            finish_reason=row["finish_reason"],
        )
    return info.value


def test_standard_reply_echoing_the_examples():
    row = recorded("standard")
    assert row["finish_reason"] == "length"
    msg, rejected = refused_by_the_parser(row, REPO / row["map"])
    # Read off the reply by hand: four worked examples repeated exactly, the third
    # re-written as [[22, 12], [35, 7], [45, 16]] under its own Start Point [22, 12]
    # / Goal Point [45, 14]; after our query's "Generated Path:" only garbage.
    assert rejected == [
        ([(6, 6), (38, 4), (39, 5), (44, 24)], "echo of the prompt (demonstration 1 path)"),
        ([(5, 15), (10, 23), (40, 23), (45, 16)], "echo of the prompt (demonstration 2 path)"),
        (
            [(22, 12), (35, 7), (45, 16)],
            "written under the Start Point / Goal Point of demonstration 3, not this query's",
        ),
        ([(10, 4), (19, 10), (7, 24), (8, 25), (36, 27)], "echo of the prompt (demonstration 4 path)"),
        ([(26, 6), (39, 16), (23, 27)], "echo of the prompt (demonstration 5 path)"),
    ]
    assert msg.endswith("(the reply was cut at the token limit)")


def test_cot_reply_with_reworded_examples(dataset_path):
    row = recorded("cot")
    _, rejected = refused_by_the_parser(row, dataset_path)
    paths = [p for p, _ in rejected]
    # The query is (5, 5) -> (20, 20); the model wrote demonstration 2's path
    # [[5, 15], [10, 23], [45, 16]] even under our own Start Point / Goal Point.
    assert paths == [
        [(6, 6), (38, 4), (39, 5), (44, 24)],
        [(5, 15), (10, 23), (45, 16)],
        [(22, 12), (34, 7), (45, 16)],
        [(5, 15), (10, 23), (45, 16)],
    ]
    assert [why for _, why in rejected][1] == "runs between the start and goal of demonstration 2, not this query's"
    assert [why for _, why in rejected][3] == "runs between the start and goal of demonstration 2, not this query's"


def test_repe_reply_repeating_the_first_example(dataset_path):
    row = recorded("repe")
    _, rejected = refused_by_the_parser(row, dataset_path)
    # The first worked example twice (the second time under the second one's
    # Start Point), each with its Selected Point lines and its path; then cut.
    selected = ([(38, 4), (39, 5), (44, 24)], "echo of the prompt (demonstration 1 selected points)")
    path = ([(6, 6), (38, 4), (39, 5), (44, 24)], "echo of the prompt (demonstration 1 path)")
    assert rejected == [selected, path, selected, path]


@pytest.mark.parametrize("variant", ["standard", "cot", "repe"])
def test_each_recorded_reply_counts_as_an_echo_refused(variant, dataset_path):
    # Every recorded reply holds lists, each refused (the prompt's, a
    # demonstration's, one under a worked example's heading), though each was
    # also cut at the token limit: what the account counts is the echo.
    row = recorded(variant)
    err = parse_error(row, REPO / row["map"] if row["map"].startswith("examples") else dataset_path)
    assert row["finish_reason"] == "length" and err.kind == "echo refused"


def test_a_recorded_example_rewritten_for_a_made_up_query_is_refused(dataset_path):
    # The standard reply's third example, moved to ends no demonstration has:
    # the list under it is then a problem the model made up, refused as such.
    row = recorded("standard")
    reply = row["reply"].replace(
        "Start Point: [22, 12]\nGoal Point: [45, 14]", "Start Point: [21, 11]\nGoal Point: [44, 13]"
    )
    assert reply != row["reply"]
    _, rejected = refused_by_the_parser({**row, "reply": reply}, REPO / row["map"])
    assert (
        [(22, 12), (35, 7), (45, 16)],
        "written under Start Point [21, 11] / Goal Point [44, 13], not this query's (a problem the reply made up)",
    ) in rejected
