"""Hostile replies end to end: the `mmp` command against
a fake model server on 127.0.0.1 that sends deeply nested JSON, lone
surrogates, bodies that echo the key (whole, split, near the excerpt's cut),
or nothing at all. Each must end in the failure policy's fallback (or a
one-line error for a bad option), never in a crash, a leak or an overrun."""

from __future__ import annotations

import csv
import json
import sqlite3
import time
from pathlib import Path

import pytest

from mmp_astar.errors import EndpointTimeout
from mmp_astar.guidance.client import ChatClient, ClientSettings

from canary import CANARY, KEY_ENV, assert_no_canary, run_cli_with_canary
from model_server import FakeModelServer, Reply, chat_reply, has_images
from repo_paths import DEMO
from run_helpers import endpoint_flags

GOOD_LLM = "Generated Path: [[4, 55], [24, 50], [64, 10], [95, 4]]"
GOOD_VLM = '{"selected_waypoints": [1, 2], "final_reasoning": "clear"}'
DEEP = b"[" * 100_000


def llm_args(server, tmp: Path, *extra):
    return [
        "plan",
        "--map",
        DEMO,
        "--method",
        "llm-astar",
        *endpoint_flags(server.base_url, "custom:fake-llm", key_env=KEY_ENV),
        "--cache",
        tmp / "responses.sqlite",
        "--json",
        *extra,
    ]


def fragments(key: str, n: int = 8):
    return {key[i : i + n] for i in range(len(key) - n + 1)}


def assert_no_fragment(proc, folder: Path) -> None:
    """No 8-character piece of the key anywhere (streams and files)."""
    assert_no_canary(proc, folder)
    blobs = [proc.stdout, proc.stderr] + [p.read_bytes() for p in folder.rglob("*") if p.is_file()]
    for frag in fragments(CANARY):
        for blob in blobs:
            assert frag.encode() not in blob, f"key fragment {frag!r} leaked"


# ------------------------------------------------------------------ item 4: crashes


def test_deeply_nested_200_body_falls_back_to_astar(tmp_path):
    with FakeModelServer([Reply(200, DEEP)]) as server:
        proc = run_cli_with_canary(llm_args(server, tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    doc = json.loads(proc.stdout)
    assert doc["found"] and doc["waypoints"] == [doc["start"], doc["goal"]]
    assert any("llm failed (EndpointError" in f and "nested too deeply" in f for f in doc["fallbacks"])


def test_deeply_nested_vlm_reply_is_a_vlm_fallback(tmp_path):
    def answer(request):
        if has_images(request):
            return chat_reply('{"final": ' + "[" * 100_000)
        return chat_reply(GOOD_LLM)

    with FakeModelServer(responder=answer) as server:
        proc = run_cli_with_canary(
            [
                "plan",
                "--map",
                DEMO,
                *endpoint_flags(server.base_url, "custom:l", "custom:v"),
                "--vlm-size",
                "64",
                "--json",
            ],
            cwd=tmp_path,
        )
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    doc = json.loads(proc.stdout)
    assert any(f.startswith("vlm failed (ModelOutputError") for f in doc["fallbacks"]), doc["fallbacks"]
    assert doc["vlm_selected"] == doc["llm_waypoints"]  # policy: keep every LLM waypoint


def test_lone_surrogate_in_a_reply_is_cached_and_planned(tmp_path):
    # json.dumps writes the lone surrogate as the escape \ud800: valid JSON, not valid UTF-8 text.
    with FakeModelServer([chat_reply(GOOD_LLM + " \ud800 done")]) as server:
        proc = run_cli_with_canary(llm_args(server, tmp_path), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr.decode(errors="replace")
        again = run_cli_with_canary(llm_args(server, tmp_path), cwd=tmp_path)  # from the cache
        assert len(server.chat_requests) == 1
    for p in (proc, again):
        doc = json.loads(p.stdout)
        assert doc["fallbacks"] == [] and doc["llm_waypoints"] == [[24, 50], [64, 10]]
        assert "\ufffd done" in doc["replies"]["llm"]
    rows = sqlite3.connect(tmp_path / "responses.sqlite").execute("select count(*) from responses").fetchone()
    assert rows == (1,)


def test_bench_survives_hostile_replies(tmp_path):
    """One such reply aborted the whole bench run."""
    from mmp_astar.bench import generate as datasets

    datasets.generate("complexity", 1, 0, tmp_path / "ds")
    script = [Reply(200, DEEP), chat_reply(GOOD_LLM + " \ud800")]
    with FakeModelServer(script, responder=lambda r: chat_reply("Generated Path: [[10, 10], [20, 20]]")) as server:
        proc = run_cli_with_canary(
            [
                "bench",
                "--dataset",
                tmp_path / "ds",
                "--methods",
                "astar,llm-astar",
                *endpoint_flags(server.base_url, "custom:l", key_env=KEY_ENV),
                "--limit",
                "3",
                "--out",
                tmp_path / "out",
            ],
            cwd=tmp_path,
            timeout=120,
        )
    # Every row is written; one failed call in three is over the default share, so the run says so.
    err = proc.stderr.decode(errors="replace")
    assert proc.returncode == 1, err
    assert "mmp bench: error: the llm stage failed on 1 of 3 queries (33.3 %" in err.splitlines()[-1]
    with open(tmp_path / "out" / "results.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "llm-astar"]
    assert len(rows) == 3
    assert sum("nested too deeply" in r["fallbacks"] for r in rows) == 1


# ------------------------------------------------------------------ items 5, 6: leaks


def test_key_near_the_excerpt_cut_does_not_leak(tmp_path):
    """The error body was cut at 300 bytes before scrubbing: a key starting at
    byte 292 reached `fallbacks` as 'sk-canar'."""
    body = b"x" * 292 + CANARY.encode() + b" and more"
    with FakeModelServer([Reply(400, body)]) as server:
        proc = run_cli_with_canary(llm_args(server, tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    doc = json.loads(proc.stdout)
    assert any("HTTP 400" in f for f in doc["fallbacks"])
    assert_no_fragment(proc, tmp_path)


@pytest.mark.parametrize("status", [400, 503])
def test_key_split_by_whitespace_does_not_leak(tmp_path, status):
    split = CANARY[:13] + "\n   " + CANARY[13:27] + " " + CANARY[27:]
    reply = Reply(status, {"error": {"message": f"invalid key {split}"}})
    with FakeModelServer(responder=lambda r: reply) as server:
        proc = run_cli_with_canary(llm_args(server, tmp_path, "--timeout", "3"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    doc = json.loads(proc.stdout)
    assert any(f"HTTP {status}" in f for f in doc["fallbacks"]), doc["fallbacks"]
    if status == 503:
        assert b"retry" in proc.stderr  # the retry warnings were printed, and scrubbed
    assert_no_fragment(proc, tmp_path)


def test_200_reply_echoing_the_key_is_scrubbed_before_shown_or_stored(tmp_path):
    def echo(request):
        return chat_reply(GOOD_LLM + f" (you sent {request.headers.get('Authorization')})")

    with FakeModelServer(responder=echo) as server:
        proc = run_cli_with_canary(llm_args(server, tmp_path), cwd=tmp_path)
        sent = [r.headers.get("Authorization") for r in server.chat_requests]
    assert proc.returncode == 0 and sent == [f"Bearer {CANARY}"]
    doc = json.loads(proc.stdout)
    assert doc["llm_waypoints"] == [[24, 50], [64, 10]] and "<redacted>" in doc["replies"]["llm"]
    assert_no_fragment(proc, tmp_path)


# ------------------------------------------------------------------ item 7: deadline, one guidance


def test_silent_server_cannot_overrun_the_whole_call_budget():
    """Tries were bounded one by one, the budget only before a wait: two tries
    of 2 s against a 3 s budget took 4 s."""
    settings = ClientSettings(
        connect_timeout_s=2.0,
        read_timeout_s=2.0,
        total_timeout_s=2.0,
        max_retries=5,
        backoff_base_s=0.01,
        backoff_max_s=0.01,
        max_retry_time_s=3.0,
    )
    with FakeModelServer(responder=lambda r: Reply(200, b"{}", delay_s=30)) as server:
        client = ChatClient(base_url=server.base_url, model="m", settings=settings)
        t0 = time.monotonic()
        with pytest.raises(EndpointTimeout):
            client.complete("hello")
        elapsed = time.monotonic() - t0
    assert elapsed < 3.6, elapsed


def test_plan_timeout_flag_bounds_a_silent_server(tmp_path):
    with FakeModelServer(responder=lambda r: Reply(200, b"{}", delay_s=60)) as server:
        t0 = time.monotonic()
        proc = run_cli_with_canary(llm_args(server, tmp_path, "--timeout", "1.5"), cwd=tmp_path)
        elapsed = time.monotonic() - t0
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert any("EndpointTimeout" in f for f in json.loads(proc.stdout)["fallbacks"])
    assert elapsed < 1.5 + 8, elapsed  # 8 s: interpreter start and the search, on a loaded 2-core box


def test_compare_makes_one_llm_call_for_all_methods(tmp_path):
    def answer(request):
        return chat_reply(GOOD_VLM if has_images(request) else GOOD_LLM)

    with FakeModelServer(responder=answer) as server:
        proc = run_cli_with_canary(
            [
                "plan",
                "--map",
                DEMO,
                "--compare",
                *endpoint_flags(server.base_url, "custom:l", "custom:v"),
                "--vlm-size",
                "64",
                "--json",
            ],
            cwd=tmp_path,
        )
        kinds = [has_images(r) for r in server.chat_requests]
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    assert sorted(kinds) == [False, True]  # one LLM call, one VLM call
    doc = json.loads(proc.stdout)
    llm = doc["baselines"]["llm-astar"]
    assert llm["waypoints"] == [doc["start"], *doc["llm_waypoints"], doc["goal"]]
    assert doc["waypoints"] == [doc["start"], *doc["vlm_selected"], doc["goal"]]
    assert llm["vlm_selected"] is None and "vlm" not in llm["replies"]


# ------------------------------------------------------------------ item 8: options before any call


@pytest.mark.parametrize(
    "flag, value",
    [("--vlm-size", "0"), ("--vlm-size", "100000"), ("--timeout", "0"), ("--timeout", "nan"), ("--timeout", "-1")],
)
@pytest.mark.parametrize("command", ["plan", "bench"])
def test_bad_model_options_are_refused_before_any_call(tmp_path, command, flag, value):
    with FakeModelServer(responder=lambda r: chat_reply(GOOD_LLM)) as server:
        common = [*endpoint_flags(server.base_url, "custom:l", "custom:v"), flag, value]
        if command == "plan":
            args = ["plan", "--map", DEMO, *common]
        else:
            args = ["bench", "--dataset", DEMO, "--out", tmp_path / "out", *common]
        proc = run_cli_with_canary(args, cwd=tmp_path)
        calls = len(server.chat_requests)
    assert proc.returncode == 2, proc.stderr.decode(errors="replace")
    assert flag.encode() in proc.stderr and proc.stderr.count(b"\n") == 1
    assert calls == 0
