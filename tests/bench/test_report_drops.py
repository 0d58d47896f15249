"""report.html shows a query's dropped waypoints grouped by the reply list
they came from: each refused list's points together under its number and
reason (two refused for the same reason stay two), the taken list's points
that the checks dropped under "taken list". Checked on the grouping, on the
page's HTML (a parser) from a real run against a model server, and on the
page as Chromium builds it."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest

from mmp_astar.bench.report_html import _dropped, drop_groups

from model_server import FakeModelServer, chat_reply
from run_helpers import mmp, model_flags

NOT_OURS = "starts not at this query's start and ends not at its goal"


class Drops(HTMLParser):
    """The items of every ``ul.drops``: (heading, rest of the item's text)."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.lists: list = []
        self._in_ul = self._in_head = False
        self._item = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "ul" and a.get("class") == "drops":
            self._in_ul = True
            self.lists.append([])
        elif tag == "li" and self._in_ul:
            self._item = ["", ""]
        elif tag == "span" and self._item is not None and a.get("class") == "list":
            self._in_head = True

    def handle_endtag(self, tag):
        if tag == "span":
            self._in_head = False
        elif tag == "li" and self._item is not None:
            self.lists[-1].append((self._item[0], self._item[1].removeprefix(": ")))
            self._item = None
        elif tag == "ul":
            self._in_ul = False

    def handle_data(self, data):
        if self._item is not None:
            self._item[0 if self._in_head else 1] += data


def test_refused_lists_group_by_number_and_the_checks_drops_under_the_taken_list():
    pairs = [
        ([1, 1], f"reply list 1 refused: {NOT_OURS}"),
        ([2, 2], f"reply list 1 refused: {NOT_OURS}"),
        ([3, 3], f"reply list 2 refused: {NOT_OURS}"),  # same reason, another list
        ([9, 4], "blocked"),
        ([4, 4], "reply list 4 refused: echo of the prompt (demonstration 1 path)"),
        ([30, 3], "outside"),
    ]
    assert drop_groups(pairs) == [
        (f"reply list 1, refused: {NOT_OURS}", ["(1, 1)", "(2, 2)"]),
        (f"reply list 2, refused: {NOT_OURS}", ["(3, 3)"]),
        ("taken list", ["(9, 4) blocked", "(30, 3) outside"]),
        ("reply list 4, refused: echo of the prompt (demonstration 1 path)", ["(4, 4)"]),
    ]
    assert Drops(_dropped(pairs)).lists == [
        [
            (f"reply list 1, refused: {NOT_OURS}", "(1, 1), (2, 2)"),
            (f"reply list 2, refused: {NOT_OURS}", "(3, 3)"),
            ("taken list", "(9, 4) blocked; (30, 3) outside"),
            ("reply list 4, refused: echo of the prompt (demonstration 1 path)", "(4, 4)"),
        ]
    ]
    assert _dropped([]) == "none"


def test_records_without_list_numbers_group_by_runs_of_one_reason():
    old = "reply list refused: "
    pairs = [([1, 1], old + "a"), ([2, 2], old + "a"), ([3, 3], old + "b"), ([4, 4], old + "a"), ([5, 5], "blocked")]
    assert drop_groups(pairs) == [
        ("a reply list, refused: a", ["(1, 1)", "(2, 2)"]),
        ("a reply list, refused: b", ["(3, 3)"]),
        ("a reply list, refused: a", ["(4, 4)"]),
        ("taken list", ["(5, 5) blocked"]),
    ]


def test_a_reason_with_markup_is_text():
    html = _dropped([([1, 1], 'reply list 1 refused: <img src="x">'), ([2, 2], "<b>blocked</b>")])
    assert "<img" not in html and "<b>" not in html
    assert Drops(html).lists == [
        [('reply list 1, refused: <img src="x">', "(1, 1)"), ("taken list", "(2, 2) <b>blocked</b>")]
    ]


def reply_with_three_lists(req):
    """Two bare lists that join neither end (refused, for one reason), then
    the query's path with a point outside the map (taken; that point dropped)."""
    if "Start Point" not in req.json["messages"][-1]["content"]:
        return chat_reply("{}")
    prompt = req.json["messages"][-1]["content"]
    (sx, sy), (gx, gy) = (
        tuple(map(int, p)) for p in re.findall(r"(?:Start|Goal) Point: \[(\d+), (\d+)\]", prompt)[-2:]
    )
    text = f"Maybe [[1, 1], [2, 2]] or [[3, 3], [4, 4]].\nGenerated Path: [[{sx}, {sy}], [999, 999], [{gx}, {gy}]]"
    return chat_reply(text)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("drops")
    data = root / "data"
    assert mmp("gen", "--kind", "complexity", "--per-level", 1, "--seed", 4, "--out", data).returncode == 0
    out = root / "out"
    with FakeModelServer(responder=reply_with_three_lists) as server:
        args = ("bench", "--dataset", data, *model_flags(server), "--methods", "astar,llm-astar", "--limit", 2)
        proc = mmp(*args, "--out", out, "--workers", 1)
    assert proc.returncode == 0, proc.stderr
    return out


def expected_items(page_lists):
    assert len(page_lists) == 2  # one LLM stage per query pictured
    for items in page_lists:
        assert [h for h, _ in items] == [
            f"reply list 1, refused: {NOT_OURS}",
            f"reply list 2, refused: {NOT_OURS}",
            "taken list",
        ]
        assert [rest for _, rest in items][:2] == ["(1, 1), (2, 2)", "(3, 3), (4, 4)"]
        assert items[2][1].split("; ")[-1] == "(999, 999) outside"


def test_the_run_page_groups_each_querys_drops_by_list(run):
    expected_items(Drops((run / "report.html").read_text()).lists)


def test_the_grouping_in_chromium(run, tmp_path):
    from chromium import browse

    dom, console, requests = browse(run / "report.html", tmp_path / "profile", "--dump-dom")
    assert console == [] and requests == []
    expected_items(Drops(dom).lists)
