"""What samples.jsonl may hold, and what its readers make of a line that is
not a sample line, with real `mmp` processes, a real loopback model server
and real files (docs/design.md section 13.2).

- A reply over the readers' line limit (1 MiB; the client takes 8 MiB) is
  kept cut, marked ``reply_truncated`` with its whole length: the run ends
  with all its reports, and `mmp report` rebuilds them.
- A folder written before that cap (a line over 1 MiB), or a line with a
  field of the wrong type, still gives its reports: the line is left out
  with a note in report.md and on the console, never an internal error.
- A results.jsonl line that is not UTF-8 JSON is named as such."""

import json
from pathlib import Path

import pytest

from mmp_astar.bench.samples import read_samples

from model_server import FakeModelServer, chat_reply
from run_helpers import mmp, model_flags, one_line_error

LINE_LIMIT = 1 << 20  # design.md 12.1: a line of results.jsonl or samples.jsonl
REPORTS = ("report.md", "report.html", "results.csv", "summary.json")
PATH = "Generated Path: [[50, 30]]"


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=1, seed=5)


def bench(dataset, out, server, *extra):
    return mmp("bench", "--dataset", dataset, *model_flags(server), "--out", out, *extra)


def lines_of(out):
    return (Path(out) / "samples.jsonl").read_bytes().splitlines(keepends=True)


@pytest.mark.parametrize("pad", ["x", "é", "\U0001f600"])  # 1, 6 and 12 bytes a character in the line
def test_a_reply_over_the_line_limit_is_kept_cut_and_the_run_has_its_reports(tmp_path, dataset, pad):
    reply = PATH + " " + pad * (1_500_000 // len(pad.encode("utf-8")))
    assert len(reply.encode("utf-8")) > 1_400_000
    with FakeModelServer(responder=lambda req: chat_reply(reply)) as server:
        proc = bench(dataset, tmp_path / "out", server, "--limit", 2)
    assert proc.returncode in (0, 1), proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr
    out = tmp_path / "out"
    for name in REPORTS:
        assert (out / name).is_file(), name
    raw = lines_of(out)
    assert len(raw) == 2 and all(len(line) <= LINE_LIMIT for line in raw)
    for line in map(json.loads, raw):
        assert line["reply_truncated"] is True and line["reply_chars"] == len(reply)
        assert reply.startswith(line["reply"]) and len(PATH) < len(line["reply"]) < len(reply)
        assert line["waypoints"] == [[50, 30]]  # what was taken from the whole reply
    page = (out / "report.html").read_text()
    assert f"the reply was {len(reply)} characters" in page
    again = mmp("report", out)
    assert again.returncode == 0, again.stderr
    assert "Left out" not in again.stderr


def test_a_short_reply_is_kept_whole_and_unmarked(tmp_path, dataset):
    with FakeModelServer(responder=lambda req: chat_reply(PATH + " fine")) as server:
        assert bench(dataset, tmp_path / "out", server, "--limit", 1).returncode == 0
    (line,) = map(json.loads, lines_of(tmp_path / "out"))
    assert line["reply"] == PATH + " fine" and "reply_truncated" not in line and "reply_chars" not in line


@pytest.fixture(scope="module")
def server():
    """A loopback model server for the module (a resumed run needs the run's own URL)."""
    with FakeModelServer(responder=lambda req: chat_reply(PATH)) as server:
        yield server


@pytest.fixture(scope="module")
def model_run(tmp_path_factory, dataset, server):
    """A whole model run (5 queries, an LLM at a loopback server, the offline VLM)."""
    out = tmp_path_factory.mktemp("model") / "run"
    proc = bench(dataset, out, server)
    assert proc.returncode == 0, proc.stderr
    return out


def copy_run(src, dst):
    dst.mkdir()
    for p in Path(src).iterdir():
        if p.is_file():
            (dst / p.name).write_bytes(p.read_bytes())
    return dst


def test_report_on_a_folder_with_a_line_over_the_limit_leaves_it_out_with_a_note(tmp_path, model_run, dataset, server):
    """A folder written before the cap: its first line over 1 MiB."""
    out = copy_run(model_run, tmp_path / "old")
    raw = lines_of(out)
    big = json.loads(raw[0])
    big["reply"] = PATH + " " + "y" * 1_500_000
    raw[0] = (json.dumps(big, sort_keys=True) + "\n").encode()
    (out / "samples.jsonl").write_bytes(b"".join(raw))
    for name in REPORTS:
        (out / name).unlink()
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert f"samples.jsonl that is not a sample line (line 1: over {LINE_LIMIT} bytes)" in proc.stderr
    for name in REPORTS:
        assert (out / name).is_file(), name
    assert f"line 1: over {LINE_LIMIT} bytes" in (out / "report.md").read_text()
    assert len(read_samples(out / "samples.jsonl")) == len(raw) - 1
    # Continued: the file is rewritten without the line, and the run says so.
    resumed = bench(dataset, out, server, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"1 line of samples.jsonl that is not a sample line (line 1: over {LINE_LIMIT} bytes)" in resumed.stderr
    assert all(len(line) <= LINE_LIMIT for line in lines_of(out)) and len(lines_of(out)) == len(raw) - 1


# ------------------------------------------------------------------ fields of the wrong type

# What the readers use, as design.md section 13.2 lists the fields, and
# values of each that are not of the field's type.
TEXT = ["model", "endpoint", "prompt_variant", "prompt_sha256", "reply", "finish_reason", "outcome", "error", "prompt"]
COUNT = ["tokens_in", "tokens_out", "reply_chars"]
POINTS = ["waypoints", "candidates", "waypoints_kept", "waypoints_dropped"]
NOT_TEXT = [5, 1.5, True, [], {}, ["a"]]
NOT_COUNT = ["abc", "5", -1, 1.5, True, [], {}, [1]]
NOT_POINTS = ["abc", 5, {}, [["x", 1]], [[1]], [[1, 2, 3]], [[1.5, 2]], [[True, 1]], [None], [[1, None]], [{}]]
BAD = (
    [(f, v) for f in TEXT for v in NOT_TEXT]
    + [(f, v) for f in COUNT for v in NOT_COUNT]
    + [(f, v) for f in POINTS for v in NOT_POINTS]
    + [("latency_s", v) for v in ["abc", True, [], {}]]
    + [(f, v) for f in ("cached", "reply_truncated") for v in ["abc", 0, 1, [], {}]]
    + [("fallbacks", v) for v in ["abc", 5, [1], [None], [[]], {}]]
    + [("dropped", v) for v in ["abc", 5, [[1, 2]], [[[1, 2]]], [[[1, 2], 5]], [[["x", 2], "r"]], [[[1, 2], "r", 3]]]]
    + [("ids_kept", v) for v in ["abc", 5, [1.5], ["1"], [True], [None], {}]]
    + [("images", v) for v in ["abc", 5, [], {"clean": 5}, {"other": "samples/x.png"}]]
    + [("qid", v) for v in [None, 5, [], {}]]
    + [("stage", v) for v in [None, "LLM", 5, "other"]]
)


def test_every_wrong_typed_field_leaves_its_line_out_with_a_note_naming_it(tmp_path, model_run):
    good = [json.loads(line) for line in lines_of(model_run)]
    path = tmp_path / "samples.jsonl"
    for field, value in BAD:
        bad = dict(good[0], **{field: value})
        path.write_text("".join(json.dumps(line) + "\n" for line in [bad, *good]))
        skipped = []
        lines = read_samples(path, skipped=skipped)
        assert lines == good, (field, value)
        assert len(skipped) == 1 and skipped[0].startswith("line 1: "), (field, value, skipped)
        assert repr(field) in skipped[0] or field in ("qid", "stage"), (field, value, skipped)


def test_report_on_wrong_typed_sample_fields_gives_every_report(tmp_path, model_run):
    """One line per bad value, each before the good copy of its query's line
    (a later copy of a (query, stage) is left out): the report is the whole
    run's, the bad lines are named, and no reader meets a wrong type."""
    out = copy_run(model_run, tmp_path / "bad")
    good = [json.loads(line) for line in lines_of(out)]
    bad = [dict(good[i % len(good)], **{f: v}) for i, (f, v) in enumerate(BAD) if f not in ("qid", "stage")]
    (out / "samples.jsonl").write_text("".join(json.dumps(line) + "\n" for line in [*bad, *good]))
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(bad)} lines of samples.jsonl that are not sample lines (line 1: " in proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr
    assert f"{len(bad)} lines of samples.jsonl" in (out / "report.md").read_text()
    assert (out / "report.html").read_text().count("No picture") == (
        (model_run / "report.html").read_text().count("No picture")
    )


# Values of the right type at their edges: kept, and every reader copes.
EDGES = [
    ("waypoints", [[10**30, -5]]),
    ("waypoints", []),
    ("candidates", [[-(10**40), 3]]),
    ("ids_kept", [10**30, -1, 0]),
    ("ids_kept", None),
    ("dropped", [[[10**40, -1], "outside the map"]]),
    ("tokens_out", 2**62),
    ("latency_s", 1e300),
    ("reply", None),
    ("reply", ""),
    ("reply_chars", 0),
    ("model", None),
    ("fallbacks", []),
    ("images", {}),
]


def test_report_on_edge_values_of_the_right_type_keeps_their_lines(tmp_path, model_run):
    out = copy_run(model_run, tmp_path / "edges")
    good = [json.loads(line) for line in lines_of(out)]
    edges = [dict(good[i % len(good)], **{f: v}) for i, (f, v) in enumerate(EDGES)]
    (out / "samples.jsonl").write_text("".join(json.dumps(line) + "\n" for line in [*edges, *good]))
    skipped = []
    assert len(read_samples(out / "samples.jsonl", skipped=skipped)) == len(good) and skipped == []
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert "Left out" not in proc.stderr and "internal error" not in proc.stderr


# ------------------------------------------------------------------ results.jsonl


JUNK = [b"\x00\x00\x00\x00\n", b"\x00" * 40 + b"\n", b"\xff\xfe{}\n", b'{"qid": "\xe9"}\n']


@pytest.mark.parametrize("junk", JUNK)
def test_a_results_line_that_is_not_utf8_json_is_named_so(tmp_path, model_run, junk):
    out = copy_run(model_run, tmp_path / "run")
    rows = (out / "results.jsonl").read_bytes().splitlines(keepends=True)
    (out / "results.jsonl").write_bytes(rows[0] + junk + b"".join(rows[1:]))
    text = one_line_error(mmp("report", out))
    assert "results.jsonl: line 2 is not a result row: not UTF-8 JSON (" in text, text
    assert "utf-32" not in text and "utf-16" not in text
