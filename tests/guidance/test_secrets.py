"""Secrets canary: the CLI, run end to end against a loopback fake model
server with a canary API key in the variable named by --api-key-env, never
writes the key anywhere: stdout, stderr (tracebacks with --debug included),
log records, the response cache (sqlite file, -wal and -shm), result files and
pictures. Each command is also run on failure paths (the server refusing the
key or erroring and echoing it back, bad input), where leaks usually happen.

To cover another subcommand (gen, bench), add a case that calls
``run_cli_with_canary(...)`` and then ``assert_no_canary(...)``: see
``test_plan_*`` below for the pattern."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from canary import CANARY, KEY_ENV, assert_no_canary, run_cli_with_canary
from model_server import FakeModelServer, Reply, chat_reply, has_images
from repo_paths import DEMO
from run_helpers import endpoint_flags


def answer_llm_and_vlm(request) -> Reply:
    if has_images(request):
        return chat_reply('{"selected_waypoints": [1, 2], "final_reasoning": "clear corridor"}')
    return chat_reply("Generated Path: [[4, 55], [24, 50], [64, 10], [95, 4]]")


def echo_key_401(request) -> Reply:
    # A hostile server: refuses and echoes the Authorization header back.
    return Reply(401, {"error": {"message": f"bad key {request.headers.get('Authorization')}"}})

    # the variable's name may appear; its value never


def plan_args(server, tmp: Path, *extra):
    return [
        "plan",
        "--map",
        DEMO,
        "--method",
        "mmp-astar",
        *endpoint_flags(server.base_url, "custom:fake-llm", "custom:fake-vlm", key_env=KEY_ENV),
        "--cache",
        tmp / "responses.sqlite",
        "--vlm-size",
        "128",
        *extra,
    ]


def plan_once_against(responder, tmp: Path, debug: bool):
    """``mmp plan`` (plan_args, --json) against a server answering with
    ``responder``, which must have been asked once, with the key; the plan exits 0."""
    with FakeModelServer(responder=responder) as server:
        proc = run_cli_with_canary(plan_args(server, tmp, "--json"), cwd=tmp, debug=debug)
        assert [r.headers.get("Authorization") for r in server.chat_requests] == [f"Bearer {CANARY}"]
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    return proc


# Once in a real process too: what the interpreter itself prints, and a
# handler set up at import, reach the streams checked.
@pytest.mark.parametrize(("debug", "process"), [(False, False), (True, False), (True, True)])
def test_plan_success_leaks_no_key(tmp_path, debug, process):
    with FakeModelServer(responder=answer_llm_and_vlm) as server:
        args = plan_args(server, tmp_path, "--json", "--out-image", tmp_path / "plan.png")
        proc = run_cli_with_canary(args, cwd=tmp_path, debug=debug, process=process)
        sent = [r.headers.get("Authorization") for r in server.chat_requests]
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert sent and all(a == f"Bearer {CANARY}" for a in sent)  # the key was really used
    doc = json.loads(proc.stdout)
    assert doc["found"] is True
    (tmp_path / "result.json").write_bytes(proc.stdout)  # the result file a user would keep
    assert (tmp_path / "responses.sqlite").exists() and (tmp_path / "plan.png").exists()
    assert_no_canary(proc, tmp_path)


@pytest.mark.parametrize("debug", [False, True])
def test_plan_refused_key_echoed_back_leaks_nothing(tmp_path, debug):
    # The failure policy: a refused key is an LLM failure -> plain A*, named in fallbacks.
    proc = plan_once_against(echo_key_401, tmp_path, debug)
    doc = json.loads(proc.stdout)
    assert doc["waypoints"] == [doc["start"], doc["goal"]]
    [fallback] = doc["fallbacks"]
    assert fallback.startswith("llm failed (AuthError") and "HTTP 401" in fallback and KEY_ENV in fallback
    assert_no_canary(proc, tmp_path)


def echo_key_400(request) -> Reply:
    # Not retryable (a server that is gone is retried with backoff for ~13 s,
    # too slow here): the error text carries the key back.
    return Reply(400, {"error": {"message": f"unsupported; you sent {request.headers.get('Authorization')}"}})


@pytest.mark.parametrize("debug", [False, True])
def test_plan_error_body_echoing_key_leaks_nothing(tmp_path, debug):
    proc = plan_once_against(echo_key_400, tmp_path, debug)
    [fallback] = json.loads(proc.stdout)["fallbacks"]
    assert "HTTP 400" in fallback and "<redacted>" in fallback  # the failure is reported ...
    assert_no_canary(proc, tmp_path)  # ... without the key


@pytest.mark.parametrize("debug", [False, True])
def test_plan_bad_input_with_key_set_leaks_nothing(tmp_path, debug):
    with FakeModelServer(responder=answer_llm_and_vlm) as server:
        proc = run_cli_with_canary(plan_args(server, tmp_path, "--start", "999,999"), cwd=tmp_path, debug=debug)
    assert proc.returncode == 2
    assert_no_canary(proc, tmp_path)


def bench_demo_with_canary(tmp: Path, methods: str, *flags, debug: bool):
    """``mmp bench --methods METHODS FLAGS`` of a dataset of one query (the demo
    scene, as TMP/data/level_1/query_1.json) into TMP/bench, the canary set."""
    level = tmp / "data" / "level_1"
    level.mkdir(parents=True)
    (level / "query_1.json").write_text(DEMO.read_text())
    args = ["bench", "--dataset", tmp / "data", "--methods", methods, *flags, "--out", tmp / "bench"]
    return run_cli_with_canary(args, cwd=tmp, debug=debug)


@pytest.mark.parametrize("debug", [False, True])
def test_bench_leaks_no_key(tmp_path, debug):
    out = tmp_path / "bench"
    with FakeModelServer(responder=answer_llm_and_vlm) as server:
        model = endpoint_flags(server.base_url, "custom:fake-llm", "custom:fake-vlm", key_env=KEY_ENV)
        proc = bench_demo_with_canary(
            tmp_path, "astar,llm-astar,mmp-astar,llm-vlm-only", *model, "--vlm-size", "128", debug=debug
        )
        # The key did reach the server (so the test would notice a leak of a used key).
        assert any(r.headers.get("Authorization") == f"Bearer {CANARY}" for r in server.chat_requests)
    assert proc.returncode == 0, proc.stderr
    assert (out / "results.csv").exists() and (out / "responses.sqlite").exists()
    assert_no_canary(proc, tmp_path)


def test_bench_refused_key_echoed_back_leaks_nothing(tmp_path):
    """bench writes fallbacks to results.csv and report.md: a refusal that
    echoes the key must reach neither. (render and gen never read a key, so
    a canary test of them could not fail.)"""
    out = tmp_path / "bench"
    with FakeModelServer(responder=echo_key_401) as server:
        model = endpoint_flags(server.base_url, "custom:fake-llm", key_env=KEY_ENV)
        proc = bench_demo_with_canary(tmp_path, "astar,llm-astar", *model, debug=True)
        assert [r.headers.get("Authorization") for r in server.chat_requests] == [f"Bearer {CANARY}"]
    # A refused key fails every call: the run writes its rows, then exits 1 saying so (without the key).
    assert proc.returncode == 1, proc.stderr
    assert "the llm stage failed on 1 of 1 queries" in proc.stderr.decode(errors="replace")
    results = (out / "results.csv").read_text()
    assert "AuthError" in results and "HTTP 401" in results
    assert_no_canary(proc, tmp_path)
