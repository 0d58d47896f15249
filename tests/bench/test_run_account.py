"""A run's account of a small model's replies (docs/design.md sections 10.5, 13):
the fallbacks counted by query, the served model beside the one named, the
kind of each failed reply, and the refused lists kept with their reasons.
Real `mmp` processes against a loopback server whose replies are crafted as
a real small model's were: its own worked example, the prompt's examples
copied, a raw chat-template marker, a plain refusal, a reply cut at the
token limit."""

import json
import re
import threading

import pytest

from mmp_astar.cli.main import select_query
from mmp_astar.guidance.client import ChatClient
from mmp_astar.guidance.llm import ModelLLM
from mmp_astar.guidance.planner import Planner

from model_server import FakeModelServer, chat_reply
from repo_paths import REPO
from run_helpers import endpoint_flags, mmp, rows_of

SERVED = "gemma-3-270m-it-Q4_K_M.gguf"  # what the server says answered
LISTED = "gemma-3-270m-it"  # what it lists at /v1/models
MADE_UP = (
    "Start Point: [997, 3]\nGoal Point: [996, 4]\nHorizontal Barriers: [[8, 1, 9]]\n"
    "Generated Path: [[997, 3], [10, 10], [996, 4]]\n"
)


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """Five queries, one per complexity level."""
    return complexity_set(per_level=1, seed=11)


def prompt_of(req) -> str:
    return req.json["messages"][-1]["content"]


def copied_examples(req):
    """Every worked example's path of the prompt, copied (as the real model did)."""
    lists = re.findall(r"Generated Path: (\[\[.*?\]\])", prompt_of(req))
    assert len(lists) >= 4  # the standard prompt's demonstrations
    return chat_reply("\n".join(f"Generated Path: {p}" for p in lists), model=SERVED)


def bench(dataset, out, server, *extra):
    return mmp(
        "bench",
        "--dataset",
        dataset,
        "--methods",
        "astar,llm-astar,mmp-astar",
        *endpoint_flags(server.base_url, "custom:requested-name"),
        "--vlm",
        "clearance",
        "--max-failed-calls",
        "1",
        "--out",
        out,
        *extra,
    )


def test_copied_examples_count_one_fallback_a_query(tmp_path, dataset):
    out = tmp_path / "out"
    with FakeModelServer(responder=copied_examples) as server:
        proc = bench(dataset, out, server)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    calls = summary["model_calls"]
    # Each query fell back once, for one reason: the counts never pass the five queries,
    # though each refusal's message names several lists joined by "; ".
    for method in ("llm-astar", "mmp-astar"):
        assert calls["fallbacks"][method] == {"llm failed (echo refused)": 5}
        assert calls["fallback_queries"][method] == 5
        assert summary[method]["overall"]["fallbacks"] == 5
        assert all(summary[method][g]["fallbacks"] == 1 for g in summary[method] if g != "overall")
    assert summary["astar"]["overall"]["fallbacks"] == 0
    assert calls["stages"]["llm"]["failed_by"] == {"echo refused": 5}
    assert calls["stages"]["llm"]["first_error"].count("; ") >= 3  # the whole fallback, not its first piece
    md = (out / "report.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| llm-astar |"))
    assert "| 0/5 | 5/5 |" in row  # failures, then fallbacks
    assert "**Flag: llm-astar fell back on 5 of its 5 queries (100.0 %)" in md
    assert "**Flag: mmp-astar fell back on 5 of its 5 queries (100.0 %)" in md
    assert "Flag: astar" not in md
    assert "| llm-astar | 5 | llm failed (echo refused) 5 |" in md
    header = proc.stdout.splitlines()[1]
    assert header.split()[-2:] == ["fell", "back"]
    assert re.search(r"^llm-astar .* 0 +5$", proc.stdout, re.M)
    assert "mmp: flag: llm-astar fell back on 5 of its 5 queries" in proc.stderr
    # The refused lists, with their reasons, are what the query dropped.
    lines = [json.loads(x) for x in (out / "samples.jsonl").read_text().splitlines()]
    assert len(lines) == 5
    for line in lines:
        assert line["outcome"] == "failed: echo refused"
        reasons = {why for _, why in line["dropped"]}
        assert "reply list 1 refused: echo of the prompt (demonstration 1 path)" in reasons  # numbered in reply order


class Crafted:
    """Five LLM replies, one of each kind, in the order the calls come; each
    names SERVED as its model whatever the request asked."""

    def __init__(self):
        self.lock = threading.Lock()
        self.n = 0

    def __call__(self, req):
        with self.lock:
            self.n += 1
            n = self.n
        prompt = prompt_of(req)
        (sx, sy), (gx, gy) = (
            tuple(map(int, p)) for p in re.findall(r"(?:Start|Goal) Point: \[(\d+), (\d+)\]", prompt)[-2:]
        )
        text, finish = {
            1: (MADE_UP, "stop"),
            2: ("[/INST] Start Point: [6, 6]\nGoal Point: [44, 24]\n", "stop"),
            3: ("I'm sorry, but I can't help with that.", "stop"),
            4: ("Generated Path:\n" + "なります\n" * 40, "length"),
            5: (f"Generated Path: [[{sx}, {sy}], [{gx}, {gy}]]", "stop"),
        }[n]
        return chat_reply(text, model=SERVED, finish_reason=finish)


def test_each_kind_of_reply_and_the_served_model_are_recorded(tmp_path, dataset):
    out = tmp_path / "out"
    with FakeModelServer(responder=Crafted(), models=[LISTED]) as server:
        proc = bench(dataset, out, server, "--workers", "1")
        listings = [r for r in server.requests if r.method == "GET"]
        url = server.base_url
        rebuilt = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert [r.path for r in listings] == ["/v1/models"]  # one listing for the one model stage
    kinds = {"echo refused", "template echo", "refused", "no list (cut at token limit)"}
    lines = [json.loads(x) for x in (out / "samples.jsonl").read_text().splitlines()]
    assert sorted(s["outcome"] for s in lines) == sorted(["answered", *(f"failed: {k}" for k in kinds)])
    assert {(s["model"], s["served_model"]) for s in lines} == {("custom:requested-name", SERVED)}
    made_up = next(s for s in lines if s["reply"] == MADE_UP)
    assert made_up["outcome"] == "failed: echo refused"
    reason = "reply list 1 refused: written under Start Point [997, 3] / Goal Point [996, 4], not this query's"
    assert [p for p, why in made_up["dropped"] if why.startswith(reason)] == [[997, 3], [10, 10], [996, 4]]
    calls = json.loads((out / "summary.json").read_text())["model_calls"]
    llm = calls["stages"]["llm"]
    assert llm["failed_by"] == dict.fromkeys(kinds, 1) and llm["answered"] == 1
    assert llm["served_models"] == {SERVED: 5}
    assert calls["models"]["llm"]["requested"] == "requested-name"
    assert calls["models"]["llm"]["listed"] == [LISTED]
    run = json.loads((out / "run.json").read_text())
    assert run["models"]["llm"]["served"] == {SERVED: 5} and run["models"]["llm"]["listed"] == [LISTED]
    assert run["models"]["vlm"] == {"spec": "clearance", "kind": "offline stand-in (no model)"}
    assert {r["llm_served_model"] for r in rows_of(out) if r["method"] != "astar"} == {SERVED}
    md = (out / "report.md").read_text()
    head = md.split("## Overall")[0]
    assert (
        f"LLM stage: `custom:requested-name` at {url}; answered by `{SERVED}` (5 queries) (not the model "
        f"requested); the server lists `{LISTED}` at /models"
    ) in head
    assert "VLM stage: `clearance`: offline stand-in (no model)" in head
    hint = "the server likely applies no chat template, or the wrong one"
    assert hint in md and "--chat_format" in md
    assert hint in proc.stderr and "--chat_format" in proc.stderr
    assert "model calls, llm: 5 queries, 1 answered, 0 cached, 4 failed" in proc.stdout
    assert f"served by {SERVED} 5" in proc.stdout
    # mmp report rebuilds the same header from run.json and the rows.
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert (out / "report.md").read_text().split("## Overall")[0].split("Machine:")[0] == head.split("Machine:")[0]


def test_a_server_without_a_models_route_only_leaves_the_listing_unknown(tmp_path, dataset):
    out = tmp_path / "out"
    with FakeModelServer(responder=copied_examples) as server:  # GET /v1/models: 404
        assert bench(dataset, out, server, "--limit", 1).returncode == 0
    rec = json.loads((out / "run.json").read_text())["models"]["llm"]
    assert rec["listed"] is None and "HTTP 404" in rec["listing"]
    assert rec["served"] == {SERVED: 1}


def test_a_plan_keeps_the_refused_lists_of_a_failed_reply():
    scene, start, goal, _ = select_query(str(REPO / "examples" / "demo_scene.json"), None, 0, None, None)
    with FakeModelServer(responder=lambda req: chat_reply(MADE_UP, model=SERVED)) as server:
        with ChatClient(base_url=server.base_url, model="requested-name") as client:
            res = Planner(method="llm-astar", llm=ModelLLM(client)).plan(scene, start, goal)
    doc = res.to_dict()
    why = "reply list 1 refused: written under Start Point [997, 3] / Goal Point [996, 4], not this query's"
    assert [p for p, w in doc["dropped_waypoints"] if w.startswith(why)] == [[997, 3], [10, 10], [996, 4]]
    assert doc["fallbacks"][0].startswith("llm failed (ModelOutputError: ")
    assert doc["calls"]["llm"]["kind"] == "echo refused"
    assert doc["calls"]["llm"]["served_model"] == SERVED


def test_odd_model_ids_and_a_hand_edited_record_stay_one_line(tmp_path, dataset):
    out = tmp_path / "out"
    odd = "evil`model\n| x |\x00" + "y" * 500

    def reply(req):
        return chat_reply(MADE_UP, model=odd)

    with FakeModelServer(responder=reply, models=["a`b", 7, None]) as server:
        assert bench(dataset, out, server, "--limit", 1).returncode == 0
    run = json.loads((out / "run.json").read_text())
    [served] = run["models"]["llm"]["served"]
    assert len(served) == 200 and "\n" not in served and "\x00" not in served  # printable, bounded
    assert run["models"]["llm"]["listed"] == ["a`b"]  # ids that are not text are left out
    head = (out / "report.md").read_text().split("## Overall")[0]
    line = next(x for x in head.splitlines() if x.startswith("LLM stage:"))
    assert line.count("`") % 2 == 0 and "`a'b`" in line
    # A run.json edited by hand: the record's odd fields are left out, the report is still made.
    run["models"] = {"llm": {"spec": 5, "served": "x", "listed": 3, "kind": ["model"]}, "vlm": "clearance", "x": {}}
    (out / "run.json").write_text(json.dumps(run))
    rebuilt = mmp("report", out)
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert "LLM stage: `?` at ?; answered by" in (out / "report.md").read_text()


def test_a_long_listing_says_only_whether_the_requested_model_is_there():
    from mmp_astar.bench.served import header_lines

    rec = {"spec": "openai:gpt-4o", "kind": "model", "requested": "gpt-4o", "endpoint": "https://api.openai.com/v1"}
    rec.update(listed=["babbage-002", "dall-e-3", "gpt-4o", "tts-1"], listed_count=120, lists_requested=True)
    rec.update(served={"gpt-4o-2024-08-06": 3})
    [line] = header_lines({"llm": rec})
    assert line == (
        "LLM stage: `openai:gpt-4o` at https://api.openai.com/v1; answered by `gpt-4o-2024-08-06` (3 queries) "
        "(not the model requested); the server lists 120 models at /models, the one requested among them"
    )
    [line] = header_lines({"llm": {**rec, "lists_requested": False, "served": {}}})
    assert line.endswith(
        "answered by no reply named a model; the server lists 120 models at /models, not the one requested"
    )


def test_the_listing_is_bounded_by_its_timeout():
    import socket
    import time

    with socket.socket() as silent:  # accepts connections (the backlog), never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        url = f"http://127.0.0.1:{silent.getsockname()[1]}/v1"
        with ChatClient(base_url=url, model="m") as client:
            t0 = time.monotonic()
            listed, why = client.served_models(timeout_s=0.5)
            took = time.monotonic() - t0
    assert listed is None and ("timeout" in why or "deadline" in why), why
    assert took < 3.0
