"""What the model said, kept per query: OUT/samples.jsonl, with real
`mmp` processes against a real loopback model server. Every query's model
stages have a line holding the raw reply, the server's token counts and the
SHA-256 of the prompt the server received; a refused key writes failed lines
and the key appears in no file; --log-samples full writes the prompt and the
VLM's two images; --resume after SIGKILL keeps one line per (query, stage);
an offline run (and --log-samples off) writes no samples.jsonl."""

import hashlib
import json
import os
import signal
import threading
from pathlib import Path

import pytest

from mmp_astar.bench.samples import read_samples, safe_name, samples_by_qid

from model_server import FakeModelServer, Reply, chat_reply, has_images
from run_helpers import SlowModel, mmp, model_flags, queries_done, rows_of, start_mmp, wait_for

MARKER = "MARKER-5c1e-say-what"
CANARY = "sk-canary-7Q2wX9vB4nM1kL8pR3tY"
TOKENS_IN, TOKENS_OUT = 321, 54
# Spread over a 101 x 61 map: some are free whatever the barriers.
LLM_TEXT = f"{MARKER} Generated Path: [[12, 9], [30, 20], [50, 30], [70, 40], [88, 50], [25, 45], [75, 15]]"


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """5 queries (one per complexity level) on 101 x 61 maps."""
    return complexity_set(per_level=1, seed=5)


def prompt_of(request) -> str:
    content = request.json["messages"][-1]["content"]
    if isinstance(content, str):
        return content
    return next(p["text"] for p in content if p.get("type") == "text")


def sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class MarkerModel:
    """Answers every LLM request with a marked path, every VLM request with a
    marked selection of candidate 1; the usage is TOKENS_IN / TOKENS_OUT."""

    def __init__(self, llm_text=LLM_TEXT):
        self.llm_text = llm_text
        self.lock = threading.Lock()
        self.prompts = {"llm": set(), "vlm": set()}
        self.server = FakeModelServer(responder=self.respond)

    def respond(self, req):
        stage = "vlm" if has_images(req) else "llm"
        with self.lock:
            self.prompts[stage].add(prompt_of(req))
        if stage == "vlm":
            text = json.dumps({"selected_waypoints": [1], "final_reasoning": MARKER})
        else:
            text = self.llm_text
        return chat_reply(text, prompt_tokens=TOKENS_IN, completion_tokens=TOKENS_OUT)

    def __enter__(self):
        self.server.start()
        return self

    def __exit__(self, *exc):
        self.server.stop()


def samples_of(out):
    return [json.loads(line) for line in (Path(out) / "samples.jsonl").read_text().splitlines() if line.strip()]


def bench(dataset, out, server, *extra, vlm=True, env=None):
    return mmp("bench", "--dataset", dataset, *model_flags(server, vlm=vlm), "--out", out, *extra, env=env)


def test_every_query_has_its_stages_lines_with_the_reply_tokens_and_prompt_hash(tmp_path, dataset):
    out = tmp_path / "out"
    with MarkerModel() as model:
        proc = bench(dataset, out, model.server)
        assert proc.returncode == 0, proc.stderr
        base_url = model.server.base_url
        rows = rows_of(out)
        lines = samples_of(out)
        by = samples_by_qid(read_samples(out / "samples.jsonl"))
        qids = {r["qid"] for r in rows}
        assert len(qids) == 5 and set(by) == qids  # a row and its lines join by qid
        assert sorted((s["qid"], s["stage"]) for s in lines) == sorted((q, st) for q in qids for st in ("llm", "vlm"))
        hashes = {stage: {sha(p) for p in prompts} for stage, prompts in model.prompts.items()}
        for s in lines:
            assert MARKER in s["reply"]
            assert (s["tokens_in"], s["tokens_out"]) == (TOKENS_IN, TOKENS_OUT)
            assert s["prompt_sha256"] in hashes[s["stage"]]
            assert s["endpoint"] == base_url
            assert s["model"] == "custom:fake" and s["outcome"] == "answered" and s["cached"] is False
            assert s["finish_reason"] == "stop" and s["latency_s"] >= 0 and s["error"] == ""
            assert "prompt" not in s and "images" not in s  # only with --log-samples full
            if s["stage"] == "llm":
                assert s["prompt_variant"] == "standard" and s["waypoints"]
                assert all(len(p) == 2 for p in s["waypoints"])
            else:
                assert s["prompt_variant"] == "vlm_filter" and s["ids_kept"] == [1]
                assert s["waypoints_kept"] == s["candidates"][:1]
                assert s["waypoints_dropped"] == s["candidates"][1:]
        # The LLM prompts differ per query: each line's hash is its own query's prompt.
        assert len({s["prompt_sha256"] for s in lines if s["stage"] == "llm"}) == 5
        # The same run again (--force keeps the reply cache) answers from the cache: the lines say so.
        sent = len(model.server.chat_requests)
        again = bench(dataset, out, model.server, "--force")
        assert again.returncode == 0, again.stderr
        assert len(model.server.chat_requests) == sent
    assert {(s["outcome"], s["cached"]) for s in samples_of(out)} == {("cached", True)}


def test_a_refused_key_writes_failed_lines_and_the_key_is_in_no_file(tmp_path, dataset):
    out = tmp_path / "out"

    def refuse(req):  # a server that echoes the key it was sent, in its body and a header
        auth = req.headers.get("Authorization", "")
        return Reply(401, {"error": {"message": f"invalid key {auth}"}}, headers={"X-Echo": auth})

    env = {**os.environ, "MMP_SAMPLES_KEY": CANARY}
    with FakeModelServer(responder=refuse) as server:
        proc = bench(dataset, out, server, "--api-key-env", "MMP_SAMPLES_KEY", "--max-failed-calls", "1", env=env)
        assert proc.returncode == 0, proc.stderr
        assert all(r.headers.get("Authorization") == f"Bearer {CANARY}" for r in server.chat_requests)
    lines = samples_of(out)
    assert {s["stage"] for s in lines} == {"llm"}  # the VLM is not called without a waypoint
    assert len(lines) == 5
    for s in lines:
        assert s["outcome"] == "failed: key refused" and s["reply"] is None
        assert "MMP_SAMPLES_KEY" in s["error"] and s["prompt_sha256"]
        assert any("llm failed (AuthError" in f for f in s["fallbacks"])
    assert "| llm | failed: key refused | (no reply) |" in (out / "report.md").read_text()
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {p.name for p in files} >= {"samples.jsonl", "results.jsonl", "report.md", "responses.sqlite"}
    for p in files:
        data = p.read_bytes()
        assert CANARY.encode() not in data and CANARY[:12].encode() not in data, p
    assert CANARY not in proc.stdout + proc.stderr


def test_report_lists_the_first_failed_calls_with_their_reply(tmp_path, dataset):
    out = tmp_path / "out"
    with MarkerModel(llm_text=f"{MARKER}: I would rather not draw a path") as model:
        proc = bench(dataset, out, model.server, "--max-failed-calls", "1")
        assert proc.returncode == 0, proc.stderr
    lines = samples_of(out)
    assert {s["outcome"] for s in lines} == {"failed: no list"}
    assert all(s["reply"] == f"{MARKER}: I would rather not draw a path" for s in lines)
    (out / "report.md").unlink()
    report = mmp("report", out)  # reads samples.jsonl again
    assert report.returncode == 0, report.stderr
    md = (out / "report.md").read_text()
    assert "First 5 of 5 failed calls" in md
    for s in lines:
        assert f"| {s['qid']} | llm | failed: no list | {MARKER}: I would rather not draw a path |" in md


def test_full_samples_keep_the_prompt_and_the_two_images(tmp_path, dataset):
    out = tmp_path / "out"
    with MarkerModel() as model:
        proc = bench(dataset, out, model.server, "--log-samples", "full")
        assert proc.returncode == 0, proc.stderr
    lines = samples_of(out)
    assert len(lines) == 10
    for s in lines:
        assert s["prompt"] in model.prompts[s["stage"]] and sha(s["prompt"]) == s["prompt_sha256"]
        if s["stage"] == "llm":
            assert "images" not in s
            continue
        assert set(s["images"]) == {"clean", "marked"}
        for kind, rel in s["images"].items():
            assert rel == f"samples/{safe_name(s['qid'])}-vlm-{kind}.png"
            assert (out / rel).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert len(list((out / "samples").iterdir())) == 10
    # --force replaces the run's own files, the images too.
    with MarkerModel() as model:
        again = bench(dataset, out, model.server, "--force", "--methods", "astar,llm-astar")
        assert again.returncode == 0, again.stderr
    assert not (out / "samples").exists()
    assert {s["stage"] for s in samples_of(out)} == {"llm"}


def test_safe_names_have_no_separator_and_no_dot_dot():
    for qid in ("../../etc/passwd", "a/b/../c", "..", "/", "é ü", "x" * 500, "a\\b:c"):
        name = safe_name(qid)
        assert "/" not in name and "\\" not in name and not name.startswith(".") and len(name) <= 70
    assert safe_name("a/b") != safe_name("a_b")  # two ids never share a name


def test_resume_after_sigkill_keeps_one_line_per_query_and_stage(tmp_path, dataset):
    out = tmp_path / "out"
    with SlowModel(delay_s=0.3) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server, vlm=True), "--out", out]
        proc = start_mmp(*flags)
        assert wait_for(lambda: queries_done(out) >= 2), proc.stderr.read() if proc.poll() else ""
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        before = {(s["qid"], s["stage"]) for s in samples_of(out)}
        resumed = mmp(*flags, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    rows = rows_of(out)
    lines = samples_of(out)
    keys = [(s["qid"], s["stage"]) for s in lines]
    assert len(keys) == len(set(keys))  # exactly one line per (query, stage)
    assert {q for q, _ in keys} <= {r["qid"] for r in rows}
    assert {q for q, _ in before} <= {q for q, _ in keys}
    llm_queries = {r["qid"] for r in rows if r.get("llm_call")}
    assert {q for q, st in keys if st == "llm"} == llm_queries and len(llm_queries) == 5
    vlm_queries = {r["qid"] for r in rows if r.get("vlm_call")}
    assert {q for q, st in keys if st == "vlm"} == vlm_queries


def test_offline_runs_and_log_samples_off_write_no_samples_file(tmp_path, dataset):
    proc = mmp("bench", "--dataset", dataset, "--out", tmp_path / "offline")
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "offline" / "samples.jsonl").exists()
    with MarkerModel() as model:
        off = bench(dataset, tmp_path / "off", model.server, "--log-samples", "off")
        assert off.returncode == 0, off.stderr
    assert not (tmp_path / "off" / "samples.jsonl").exists()
    assert mmp("report", tmp_path / "off").returncode == 0  # a missing samples.jsonl is fine


def test_a_samples_file_planted_as_a_link_is_not_followed(tmp_path, dataset):
    out = tmp_path / "out"
    with MarkerModel() as model:
        assert bench(dataset, out, model.server, "--limit", 2).returncode == 0
        target = tmp_path / "elsewhere.txt"
        target.write_text("keep me\n")
        (out / "samples.jsonl").unlink()
        (out / "samples.jsonl").symlink_to(target)
        report = mmp("report", out)
        assert report.returncode == 2 and "samples.jsonl" in report.stderr, report.stderr
        resumed = bench(dataset, out, model.server, "--limit", 2, "--resume")
    assert resumed.returncode == 2, resumed.stderr
    assert target.read_text() == "keep me\n"
