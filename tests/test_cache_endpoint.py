"""The response cache as the client uses it: replies are keyed by
endpoint as well as request, a reply the cache cannot store is still used,
and a damaged cached reply is blamed on the cache, not on the server. Real
SQLite files and real HTTP servers on loopback."""

from __future__ import annotations

import json
import logging
import sqlite3

import pytest

from mmp_astar.errors import CacheMiss, EndpointError
from mmp_astar.guidance.cache import ResponseCache
from mmp_astar.guidance.client import ChatClient, ClientSettings
from mmp_astar.guidance.factories import Endpoint, make_llm_stage
from mmp_astar.guidance.stage_config import StageConfig

from model_server import FakeModelServer, chat_reply

FAST = ClientSettings(connect_timeout_s=2.0, read_timeout_s=2.0, max_retries=0)
START, GOAL = (2, 2), (17, 9)


def client(url, cache, model="m"):
    return ChatClient(base_url=url, model=model, settings=FAST, cache=cache)


# ----------------------------------------------------------------- item 13: the endpoint is in the key


def test_one_model_name_on_two_servers_is_two_cache_entries(tmp_path):
    path = tmp_path / "c.sqlite"
    with (
        FakeModelServer(responder=lambda r: chat_reply("from the 4-bit server")) as q4,
        FakeModelServer(responder=lambda r: chat_reply("from the 16-bit server")) as f16,
        ResponseCache(path, "rw") as cache,
    ):
        assert client(q4.base_url, cache).complete("q").text == "from the 4-bit server"
        other = client(f16.base_url, cache).complete("q")
        # Before: the 4-bit server's reply, from the cache, and f16 was never asked.
        assert (other.text, other.cached, len(f16.chat_requests)) == ("from the 16-bit server", False, 1)
        assert len(cache) == 2
        # Each is answered from its own entry, once more under another spelling of its URL.
        again = client(f16.base_url.replace("http://", "HTTP://") + "/", cache).complete("q")
        assert (again.text, again.cached) == ("from the 16-bit server", True)
        assert (len(q4.chat_requests), len(f16.chat_requests)) == (1, 1)
        q4_url, f16_url = q4.base_url, f16.base_url
    # Replay by the spec it names: the recorded base URL picks the server's replies.
    for url, text in ((q4_url, "from the 4-bit server"), (f16_url, "from the 16-bit server")):
        stage = make_llm_stage(StageConfig("replay:custom:m", "llm", base_url=url, cache=str(path)))
        assert stage.client.complete("q").text == text
    with pytest.raises(CacheMiss):
        make_llm_stage(
            StageConfig("replay:custom:m", "llm", base_url="http://127.0.0.1:9/v1", cache=str(path))
        ).client.complete("q")


def test_replay_of_a_preset_provider_builds_the_live_key(tmp_path, wall_scene):
    """replay:vllm:m with the base URL the live vllm:m used hits; with the
    preset's own URL (another server) it misses rather than answer wrongly."""
    path = str(tmp_path / "c.sqlite")
    with FakeModelServer(responder=lambda r: chat_reply("[[5, 10], [12, 2]]")) as server:
        live = make_llm_stage(StageConfig("vllm:m", "llm", base_url=server.base_url, cache=path))
        first = live.propose(wall_scene, START, GOAL)
        url = server.base_url
    replayed = make_llm_stage(StageConfig("replay:vllm:m", "llm", base_url=url, cache=path)).propose(
        wall_scene, START, GOAL
    )
    assert replayed.waypoints == first.waypoints and replayed.usage["cached"] is True
    with pytest.raises(CacheMiss):  # the preset's URL, http://127.0.0.1:8000/v1: not where it was recorded
        make_llm_stage(StageConfig("replay:vllm:m", "llm", cache=path)).propose(wall_scene, START, GOAL)


def test_driver_and_worker_build_the_same_keys(tmp_path, wall_scene):
    """Dask: the driver's prefetch (bench.tasks.PrefetchCache over the file) finds
    exactly the keys a worker's live run (bench.tasks.TaskCache) recorded."""
    from mmp_astar.bench.tasks import PrefetchCache, TaskCache

    path = str(tmp_path / "c.sqlite")
    with FakeModelServer(responder=lambda r: chat_reply("[[5, 10], [12, 2]]")) as server:
        task = TaskCache()
        task.bind({})
        make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url), Endpoint(cache=task)).propose(
            wall_scene, START, GOAL
        )
        url = server.base_url
    with ResponseCache(path, "rw") as cache:
        for key, response, model in task.new:
            cache.put(key, response, model=model)
        recorder = PrefetchCache(cache)
        make_llm_stage(StageConfig("replay:custom:m", "llm", base_url=url), Endpoint(cache=recorder)).propose(
            wall_scene, START, GOAL
        )
        assert set(recorder.hits) == {key for key, _, _ in task.new} and len(recorder.hits) == 1


# ----------------------------------------------------------------- item 17: a reply the cache cannot store


def test_a_reply_the_cache_cannot_store_is_used_and_said_so(tmp_path, caplog):
    with (
        FakeModelServer(responder=lambda r: chat_reply("Generated Path: [[1, 1], [2, 2]]" + " " * 20000)) as server,
        ResponseCache(tmp_path / "full.sqlite", "rw") as cache,
    ):
        conn = cache._connection()
        # A real SQLITE_FULL: SQLite may not grow the file past its present size.
        conn.execute(f"PRAGMA max_page_count = {conn.execute('PRAGMA page_count').fetchone()[0]}")
        with caplog.at_level(logging.WARNING, logger="mmp_astar.guidance.client"):
            result = client(server.base_url, cache).complete("q")
        assert result.text.startswith("Generated Path: [[1, 1], [2, 2]]") and not result.cached
        assert len(server.chat_requests) == 1 and len(cache) == 0
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "\n" not in warnings[0], warnings
    assert "could not store the reply" in warnings[0] and "database or disk is full" in warnings[0]
    assert "rollback" not in warnings[0]


# ----------------------------------------------------------------- item 22: a damaged cached reply


@pytest.mark.parametrize(
    "damage, problem",
    [
        ({"result": "ok"}, "has no choices[0].message"),
        ({"choices": []}, "has no choices[0].message"),
        ({"choices": [{"message": {"content": 42}}]}, "has non-text content"),
    ],
)
@pytest.mark.parametrize("mode", ["rw", "replay"])
def test_a_damaged_cached_reply_names_the_cache_entry_not_the_server(tmp_path, damage, problem, mode):
    path = tmp_path / "c.sqlite"
    with FakeModelServer(responder=lambda r: chat_reply("Generated Path: [[1, 1]]")) as server:
        with ResponseCache(path, "rw") as cache:
            client(server.base_url, cache).complete("q")
        conn = sqlite3.connect(path)
        (key,) = conn.execute("SELECT key FROM responses").fetchone()
        conn.execute("UPDATE responses SET response = ?", (json.dumps(damage),))
        conn.commit()
        conn.close()
        with ResponseCache(path, mode) as cache:
            with pytest.raises(EndpointError) as err:
                client(server.base_url, cache).complete("q")
        assert len(server.chat_requests) == 1  # the cache answered; the server was not asked again
        msg = str(err.value)
    assert msg == (
        f"cached reply {key[:16]}... in {path} {problem} (the cache entry is damaged; delete it or use another cache)"
    )
    assert "127.0.0.1" not in msg
