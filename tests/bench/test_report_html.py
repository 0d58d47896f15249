"""report.html, checked in a real browser: a real `mmp bench`
against a real loopback model server whose replies carry markup, then the page
loaded in Debian's headless Chromium. The page shows report.md's tables with
summary.json's numbers, makes no network request (a live loopback proxy sees
none of the page's requests; the browser's own update and sign-in calls are
told apart by host), logs nothing on the console, has no external src or href,
shows the replies' markup as text, and pictures the queries it promises
(searched again at report time from the dataset and samples.jsonl, with the
model server gone). The detectors are shown to work on a control page with an
external picture and a console error.

Without chromium the browser tests are skipped with a message, except under
CI=true, where a missing browser fails them (scripts/bootstrap.sh installs it).
"""

import base64
import html
import io
import json
import os
import re
import shutil
import threading
from html.parser import HTMLParser

import pytest
from PIL import Image

from mmp_astar.bench.out_dir import BENCH_OUTPUTS
from mmp_astar.bench.report_html import MAX_LISTED, MAX_PICTURES
from mmp_astar.bench.results import ResultsWriter

from chromium import browse
from model_server import FakeModelServer, chat_reply, has_images
from run_helpers import mmp, model_flags, rows_of

LLM_MARKUP = '<script>alert("llm-7f3a")</script>'
VLM_MARKUP = "<img src=http://198.51.100.7/v.png onerror=alert(1)>"  # no quote: the reply is JSON
LLM_TEXT = f"{LLM_MARKUP} Generated Path: [[12, 9], [30, 20], [50, 30], [70, 40], [88, 50]]"
REFUSED_TEXT = f"{LLM_MARKUP} I will not give a path."


class MarkupModel:
    """LLM replies carry a <script> and a path, except the first one, which is
    a refusal (that query falls back to A*); VLM replies keep candidate 1 and
    reason with an <img> tag."""

    def __init__(self):
        self.lock = threading.Lock()
        self.llm_calls = 0
        self.server = FakeModelServer(responder=self.respond)

    def respond(self, req):
        if has_images(req):
            return chat_reply(json.dumps({"selected_waypoints": [1], "final_reasoning": VLM_MARKUP}))
        with self.lock:
            self.llm_calls += 1
            first = self.llm_calls == 1
        return chat_reply(REFUSED_TEXT if first else LLM_TEXT)


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=1, seed=11)


@pytest.fixture(scope="module")
def model_run(dataset, tmp_path_factory):
    """A 5-query run against the markup model; the server is gone before the
    report is rebuilt, so the pictures cannot come from calling it again."""
    out = tmp_path_factory.mktemp("html-run") / "out"
    model = MarkupModel()
    with model.server:
        args = ("bench", "--dataset", dataset, *model_flags(model.server, vlm=True))
        proc = mmp(
            *args, "--methods", "astar,llm-astar,mmp-astar", "--out", out, "--workers", 1, "--max-failed-calls", 0.5
        )
    assert proc.returncode == 0, proc.stderr
    (out / "report.html").unlink()
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    return out


# ------------------------------------------------------------------ reading a page


class Page(HTMLParser):
    """What a page holds: its tables (under the heading before each), every
    src and href, its script elements, pictures and text."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.tables, self.links, self.scripts, self.images, self.text = [], [], 0, [], []
        self._heading, self._in_heading, self._cell, self._row = "", False, None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.links += [(tag, k, v) for k, v in attrs if k in ("src", "href", "action", "srcset", "poster")]
        if tag == "script":
            self.scripts += 1
        if tag == "img":
            self.images.append(a.get("src") or "")
        if tag in ("h1", "h2", "h3"):
            self._in_heading, self._heading = True, ""
        if tag == "table":
            self.tables.append((self._heading, []))
        if tag == "tr":
            self._row = []
            self.tables[-1][1].append(self._row)
        if tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("h1", "h2", "h3"):
            self._in_heading = False
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append(self._cell.strip())
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._in_heading:
            self._heading += data
        if self._cell is not None:
            self._cell += data

    def table(self, heading):
        """The first table under ``heading`` as {first cell: {column: cell}}."""
        rows = next(rows for h, rows in self.tables if h == heading)
        header = rows[0]
        return {r[0]: dict(zip(header, r)) for r in rows[1:]}


def decoded_png(src):
    assert src.startswith("data:image/png;base64,")
    return Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))


def test_the_detectors_see_a_network_request_and_a_console_error(tmp_path):
    """The checks below can fail: an external picture reaches the proxy and a
    script's error reaches the console lines."""
    page = tmp_path / "control.html"
    page.write_text(
        "<!DOCTYPE html><html><body><table><tr><td>1</td></tr></table>"
        '<img src="http://198.51.100.7/control.png"><script>console.error("control-error")</script></body></html>'
    )
    dom, console, requests = browse(page, tmp_path / "profile", "--dump-dom")
    assert "<td>1</td>" in dom
    assert any("control-error" in line for line in console), console
    assert any("198.51.100.7/control.png" in r for r in requests), requests


def test_the_page_in_chromium(model_run, tmp_path):
    out = model_run
    raw = (out / "report.html").read_text()
    dom, console, requests = browse(out / "report.html", tmp_path / "profile", "--dump-dom")
    assert console == [] and requests == []
    page = Page(dom)
    # No script, and nothing the page would load from elsewhere: every src and href is inline.
    assert page.scripts == 0 and "<script" not in dom
    assert page.links and all(v.startswith("data:") or v.startswith("#") for _, _, v in page.links), page.links
    assert all(v.startswith("data:") or v.startswith("#") for _, _, v in Page(raw).links)
    # The replies' markup is text on the page.
    text = "".join(page.text)
    assert LLM_MARKUP in text and VLM_MARKUP in text
    assert "&lt;script&gt;" in raw and LLM_MARKUP not in raw
    # The summary tables hold summary.json's numbers, one decimal as report.md writes them.
    summary = json.loads((out / "summary.json").read_text())
    overall = page.table("Overall")
    columns = {
        "operation ratio (geo)": "ops_geo",
        "storage ratio (geo)": "storage_geo",
        "relative path length (geo)": "length_geo",
        "valid path ratio": "valid_ratio",
        "operation ratio (mean of groups)": "ops_mean_of_groups",
    }
    assert set(overall) == {"astar", "llm-astar", "mmp-astar"}
    for method, cells in overall.items():
        s = summary[method]["overall"]
        for column, key in columns.items():
            assert cells[column] == f"{s[key]:.1f}", (method, column)
        assert cells["failures"] == f"{s['failures']}/{s['queries']}"
    by_group = page.table("Operation ratio (geo) by group")
    for method, cells in by_group.items():
        for group in (g for g in summary[method] if g != "overall"):
            assert cells[group] == f"{summary[method][group]['ops_geo']:.1f}", (method, group)
    calls = page.table("Model calls")
    assert calls["llm"]["queries"] == "5" and calls["llm"]["failed"] == "1"
    assert calls["llm"]["failed by kind"] == "no list 1"
    # Every query is pictured (5 < MAX_PICTURES): the refused one (a fallback) too,
    # searched again with the server gone; each picture is a real PNG.
    qids = [r["qid"] for r in rows_of(out) if r["method"] == "astar"]
    pictures = [src for src in page.images if src.startswith("data:image/png")]
    plots = [p for p in BENCH_OUTPUTS if p.endswith(".png") and (out / p).exists()]
    assert len(pictures) == len(qids) + len(plots)
    assert "No picture" not in text
    refused = next(r["qid"] for r in rows_of(out) if r.get("llm_call") == "failed: no list")
    assert refused in text
    widths = {decoded_png(src).size[0] for src in pictures[len(plots) :]}
    assert all(800 < w <= 1600 for w in widths), widths
    # A screenshot of the page as a reader sees it, kept in the test's folder.
    shot = tmp_path / "report.png"
    browse(out / "report.html", tmp_path / "profile2", f"--screenshot={shot}", "--window-size=1280,2400")
    img = Image.open(shot)
    assert img.size == (1280, 2400)
    assert len(img.convert("L").getcolors(1 << 16)) > 16  # tables and plots drawn, not a blank page


# ------------------------------------------------------------------ without the browser


def test_the_page_is_inert_without_a_browser(model_run):
    """The same promises read from the file itself: no script element, every
    src and href inline, the replies' markup escaped, a picture per query."""
    raw = (model_run / "report.html").read_text()
    page = Page(raw)
    assert page.scripts == 0 and "<script" not in raw and "<link" not in raw
    assert all(v.startswith("data:") for _, _, v in page.links)
    assert html.escape(LLM_MARKUP) in raw and html.escape(VLM_MARKUP) in raw
    assert LLM_MARKUP not in raw and VLM_MARKUP not in raw
    assert raw.count('<section class="query"') == 5 and "No picture" not in raw


def test_report_html_is_a_bench_output_that_force_replaces(dataset, tmp_path):
    assert "report.html" in BENCH_OUTPUTS
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "outside.html"
    outside.write_text("keep me")
    (out / "report.html").symlink_to(outside)  # a planted link is replaced, never followed
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar,llm-astar", "--out", out, "--force")
    assert proc.returncode == 0, proc.stderr
    assert outside.read_text() == "keep me"
    assert not (out / "report.html").is_symlink()
    page = Page((out / "report.html").read_text())
    assert set(page.table("Overall")) == {"astar", "llm-astar"}


def test_a_changed_dataset_gives_a_reason_not_a_wrong_picture(dataset, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", data, "--methods", "astar,mmp-astar", "--out", out)
    assert proc.returncode == 0, proc.stderr
    first = sorted(data.rglob("query_*.json"))[0]
    doc = json.loads(first.read_text())
    doc["horizontal_barriers"], doc["vertical_barriers"] = [], []  # no wall: the straight line, other counts
    first.write_text(json.dumps(doc))
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    raw = (out / "report.html").read_text()
    changed = first.relative_to(data).with_suffix("").as_posix()
    sections = {s.split("<h3>", 1)[1].split("</h3>", 1)[0]: s for s in raw.split('<section class="query"')[1:]}
    assert len(sections) == 5
    assert "No picture:" in sections[changed] and "differs from the run" in sections[changed]
    assert "has the dataset changed since?" in sections[changed] and "<img" not in sections[changed]
    assert all("<img" in s and "No picture" not in s for q, s in sections.items() if q != changed)


def test_a_ten_thousand_query_run_keeps_the_page_bounded(dataset, tmp_path):
    """10^4 queries (copies of the 5 real ones, so each redrawn search matches
    its row) with every third one marked with a fallback: MAX_PICTURES
    pictures, MAX_LISTED listed rows, a note for the rest, and a page of a few
    megabytes."""
    small = tmp_path / "small"
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar,llm-astar,mmp-astar", "--out", small)
    assert proc.returncode == 0, proc.stderr
    rows, run = rows_of(small), json.loads((small / "run.json").read_text())
    data = tmp_path / "big"
    files = sorted(dataset.rglob("query_*.json"))
    copies, qids, big_rows = 2000, [], []
    for f in files:
        rel = f.relative_to(dataset).with_suffix("")
        (data / rel.parent).mkdir(parents=True, exist_ok=True)
        for k in range(copies):
            qid = f"{rel.parent.as_posix()}/{rel.name}_{k}"
            shutil.copyfile(f, data / f"{qid}.json")
            qids.append(qid)
            for r in rows:
                if r["qid"] == rel.as_posix():
                    copy = dict(r, qid=qid, query=f"{rel.name}_{k}", index=len(qids) - 1)
                    if k % 3 == 0 and r["method"] != "astar":
                        copy["fallbacks"] = "vlm kept no waypoint -> A*"
                    big_rows.append(copy)
    assert len(qids) == 10_000
    out = tmp_path / "out"
    out.mkdir()
    run.update(qids=qids, dataset_path=str(data.resolve()))
    run["settings"]["queries"] = len(qids)
    (out / "run.json").write_text(json.dumps(run))
    writer = ResultsWriter(out / "results.jsonl")
    for i in range(0, len(big_rows), 3):
        writer.write_query(big_rows[i : i + 3])
    writer.close()
    proc = mmp("report", out, timeout=600)
    assert proc.returncode == 0, proc.stderr
    size = (out / "report.html").stat().st_size
    raw = (out / "report.html").read_text()
    page = Page(raw)
    plots = [p for p in BENCH_OUTPUTS if p.endswith(".png") and (out / p).exists()]
    text = "".join(page.text)
    assert len(page.images) == MAX_PICTURES + len(plots) and "No picture" not in text
    listed = next(rows for h, rows in page.tables if h == "Other queries with a fallback or an error")
    assert len(listed) - 1 == MAX_LISTED
    # Every flagged query is pictured, listed or counted in the note.
    flagged = len(files) * len(range(0, copies, 3))
    pictured = len(re.findall(r'<p class="why">[^<]*fallback', raw))
    more = int(re.search(r"(\d+) more in results.csv", text).group(1))
    assert pictured + MAX_LISTED + more == flagged
    assert size < 8 << 20, size
    print(f"report.html of a 10^4-query run: {size} bytes")


def test_without_matplotlib_a_run_says_so_and_keeps_its_rows(dataset, tmp_path):
    """matplotlib is a dependency: a Python that cannot import it gets one line
    naming it (exit 1) and keeps every row, never a report whose plots vanished."""
    stub = tmp_path / "stub" / "matplotlib"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('no matplotlib here')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path / "stub"), os.environ.get("PYTHONPATH", "")]))
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar,llm-astar", "--out", out, env=env)
    assert proc.returncode == 1, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert "matplotlib is not installed" in last and "Traceback" not in proc.stderr
    assert len({r["qid"] for r in rows_of(out)}) == 5


def test_only_the_pictured_queries_files_are_read(dataset, tmp_path):
    """report.html redraws a few queries of a large run: load_dataset(only=...)
    reads just their files (a malformed file beside them is never opened)."""
    from mmp_astar.bench.datasets import load_dataset

    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    (data / "level_1" / "query_9.json").write_text("{ not json")
    (data / "level_2" / "multi.json").write_text(
        json.dumps([{"range_x": [0, 20], "range_y": [0, 10], "start_goal": [[[2, 2], [15, 7]], [[3, 3], [16, 6]]]}])
    )
    every = load_dataset(str(data))
    assert {it.qid for it in every if it.problem} == {"level_1/query_9"}
    picked = load_dataset(str(data), only=["level_3/query_1", "level_2/multi#1", "no/such"])
    assert [it.qid for it in picked] == ["level_2/multi#1", "level_3/query_1"]
    assert all(it.problem is None for it in picked)
    assert (picked[0].start, picked[0].goal) == ((3, 3), (16, 6))


def test_a_picture_shows_at_most_four_searched_methods(dataset, tmp_path):
    """Six methods, one a polyline: each picture has astar, the focus method
    (mmp-astar) and the next two searched ones, each searched again and
    matching its row; the polyline and the last weighted A* are not drawn."""
    out = tmp_path / "out"
    methods = "wastar:1.5,llm-only,astar,llm-astar,wastar:2,mmp-astar"
    proc = mmp("bench", "--dataset", dataset, "--methods", methods, "--out", out)
    assert proc.returncode == 0, proc.stderr
    raw = (out / "report.html").read_text()
    sections = raw.split('<section class="query"')[1:]
    assert len(sections) == 5 and "No picture" not in raw
    one = decoded_png(Page(sections[0]).images[0])
    # Panels of PANEL_PX (360) side by side, 12 px apart: four of them.
    assert one.size[0] == 4 * 360 + 3 * 12, one.size
