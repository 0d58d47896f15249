"""Model failures are loud (docs/design.md section 10): the Model calls account
in report.md, summary.json and on the console, and a run whose model stage
failed on more than --max-failed-calls of its queries exits 1 after writing
every row. Real `mmp` processes against loopback servers: a dead port, a
server that answers with a marker, one that fails one call in twenty."""

import json
import threading

import pytest

from mmp_astar.bench.metrics import model_calls, model_failure

from model_server import FakeModelServer, Reply, chat_reply, has_images, refused_url
from run_helpers import endpoint_flags, mmp, rows_of


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """20 queries (4 per complexity level)."""
    return complexity_set(per_level=4, seed=11)


@pytest.fixture
def dead_bench(dataset):
    """`mmp bench` of A* and LLM-A* with the LLM at a port that refuses every connection."""
    with refused_url() as url:
        yield ["bench", "--dataset", dataset, "--methods", "astar,llm-astar", *endpoint_flags(url, "custom:gone")]


def test_a_dead_endpoint_fails_the_run_after_writing_every_row(tmp_path, dead_bench):
    out = tmp_path / "out"
    proc = mmp(*dead_bench, "--timeout", "5", "--limit", 5, "--out", out)
    assert proc.returncode == 1, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(
        "mmp bench: error: the llm stage failed on 5 of 5 queries (100.0 %, over "
        "--max-failed-calls 0.1); first: llm failed (EndpointError: "
    )
    assert f"every row is in {out}" in last
    assert len(rows_of(out)) == 10  # A* and LLM-A* on all five queries
    summary = json.loads((out / "summary.json").read_text())
    llm = summary["model_calls"]["stages"]["llm"]
    assert (llm["queries"], llm["answered"], llm["cached"], llm["failed"]) == (5, 0, 0, 5)
    assert llm["failed_by"] == {"no usable response": 5}
    assert summary["model_calls"]["fallbacks"] == {"llm-astar": {"llm failed (no usable response)": 5}}
    md = (out / "report.md").read_text()
    assert "## Model calls" in md
    assert "| llm | 5 | 0 | 0 | 5 | no usable response 5 | 0 | 0 |" in md
    assert "| llm-astar | 5 | llm failed (no usable response) 5 |" in md
    assert "model calls, llm: 5 queries, 0 answered, 0 cached, 5 failed, no usable response 5" in proc.stdout


def test_the_share_is_a_flag(tmp_path, dead_bench):
    flags = [*dead_bench, "--timeout", "5", "--limit", 2]
    assert mmp(*flags, "--max-failed-calls", 1, "--out", tmp_path / "a").returncode == 0
    bad = mmp(*flags, "--max-failed-calls", "nan", "--out", tmp_path / "b")
    assert bad.returncode == 2 and "--max-failed-calls nan must be within 0..1" in bad.stderr
    assert not (tmp_path / "b").exists()


class OneBadCall:
    """LLM calls answer a marked path; the fifth is refused with HTTP 400 (not retried);
    VLM calls keep candidate 1."""

    def __init__(self):
        self.lock, self.llm_calls = threading.Lock(), 0

    def __call__(self, req):
        if has_images(req):
            return chat_reply(json.dumps({"selected_waypoints": [1]}), prompt_tokens=30, completion_tokens=3)
        with self.lock:
            self.llm_calls += 1
            n = self.llm_calls
        if n == 5:
            return Reply(400, {"error": {"message": "marker-bad-request"}})
        return chat_reply("Generated Path: [[50, 30]] marker-ok", prompt_tokens=100, completion_tokens=9)


def test_one_failed_call_in_twenty_is_counted_not_fatal(tmp_path, dataset):
    out = tmp_path / "out"
    with FakeModelServer(responder=OneBadCall()) as server:
        flags = [
            "bench",
            "--dataset",
            dataset,
            "--methods",
            "astar,llm-astar,mmp-astar",
            *endpoint_flags(server.base_url, "custom:m", "custom:v"),
        ]
        proc = mmp(*flags, "--out", out)
        # A second run on the same endpoint answers from the first run's cache, and says so;
        # the refused call was not cached, so it is asked again (and answered).
        again = mmp(*flags, "--cache", out / "responses.sqlite", "--out", tmp_path / "again")
    assert proc.returncode == 0, proc.stderr
    calls = json.loads((out / "summary.json").read_text())["model_calls"]
    llm, vlm = calls["stages"]["llm"], calls["stages"]["vlm"]
    assert (llm["queries"], llm["answered"], llm["failed"], llm["failed_by"]) == (20, 19, 1, {"HTTP 400": 1})
    assert (llm["tokens_in"], llm["tokens_out"]) == (19 * 100, 19 * 9)
    assert "marker-bad-request" in llm["first_error"]
    # The VLM is asked only where the LLM gave waypoints (19 queries); each keeps candidate 1.
    assert (vlm["queries"], vlm["answered"], vlm["failed"], vlm["tokens_in"]) == (19, 19, 0, 19 * 30)
    assert calls["fallbacks"]["llm-astar"] == {"llm failed (HTTP 400)": 1}
    assert again.returncode == 0, again.stderr
    second = json.loads((tmp_path / "again" / "summary.json").read_text())["model_calls"]["stages"]
    assert (second["llm"]["cached"], second["llm"]["answered"], second["llm"]["failed"]) == (19, 1, 0)
    assert (second["llm"]["tokens_in"], second["llm"]["tokens_out"]) == (100, 9)  # cache hits cost nothing
    assert (second["vlm"]["cached"], second["vlm"]["answered"]) == (19, 1)


def test_offline_stages_make_no_account(tmp_path, dataset):
    out = tmp_path / "out"
    assert mmp("bench", "--dataset", dataset, "--limit", 2, "--out", out).returncode == 0
    assert "model_calls" not in json.loads((out / "summary.json").read_text())
    assert "## Model calls" not in (out / "report.md").read_text()


def test_the_threshold_is_a_share_over_which_a_run_fails():
    rows = [{"qid": f"q{i}", "method": "llm-astar", "fallbacks": "", "llm_call": "answered"} for i in range(19)]
    rows.append(
        {
            "qid": "q19",
            "method": "llm-astar",
            "fallbacks": "llm failed (EndpointTimeout: slow) -> A*",
            "llm_call": "failed: timeout",
        }
    )
    calls = model_calls(rows)
    assert model_failure(calls, 0.1) is None and model_failure(calls, 0.05) is None  # 5 % is not over 5 %
    assert model_failure(calls, 0.04) == (
        "the llm stage failed on 1 of 20 queries (5.0 %, over --max-failed-calls "
        "0.04); first: llm failed (EndpointTimeout: slow) -> A*"
    )


def test_plan_says_why_each_waypoint_was_dropped():
    proc = mmp("plan", "--demo", "--waypoints", "20,5;25,15;60,3", "--vlm", "none")
    assert proc.returncode == 0, proc.stderr
    assert "dropped: (20, 5) blocked; (60, 3) blocked" in proc.stdout.splitlines()
