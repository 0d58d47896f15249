"""SQLite response cache: keys, modes, concurrency, corrupt and locked files."""

from __future__ import annotations

import multiprocessing
import sqlite3
import threading

import pytest

from mmp_astar.cache import ResponseCache, request_key
from mmp_astar.errors import CacheError, CacheMiss, InputError

MSGS = [{"role": "user", "content": "Start Point: [1, 1]"}]


def test_key_is_canonical_and_content_sensitive():
    k = request_key("m", MSGS, {"temperature": 0.0, "max_tokens": 10})
    assert len(k) == 64
    assert k == request_key("m", [dict(reversed(list(MSGS[0].items())))], {"max_tokens": 10, "temperature": 0.0})
    assert k == request_key("m", MSGS, {"temperature": 0.0, "max_tokens": 10, "seed": None})
    assert k != request_key("m2", MSGS, {"temperature": 0.0, "max_tokens": 10})
    assert k != request_key("m", MSGS, {"temperature": 0.5, "max_tokens": 10})
    assert k != request_key("m", [{"role": "user", "content": "Start Point: [1, 2]"}],
                            {"temperature": 0.0, "max_tokens": 10})


def test_rw_roundtrip_and_persistence(tmp_path):
    path = tmp_path / "c.sqlite"
    with ResponseCache(path, "rw") as cache:
        assert cache.get("k1") is None
        cache.put("k1", {"choices": [{"message": {"content": "hi"}}]}, model="m")
        hit = cache.get("k1")
        assert hit.response == {"choices": [{"message": {"content": "hi"}}]}
        assert hit.created > 0
        assert len(cache) == 1
    with ResponseCache(path, "replay") as replay:
        assert replay.get("k1").response["choices"][0]["message"]["content"] == "hi"
        with pytest.raises(CacheMiss):
            replay.get("other")
        replay.put("k2", {"x": 1})  # no-op in replay mode
    with ResponseCache(path, "rw") as cache:
        assert cache.get("k2") is None
        # WAL journal
        assert cache._connection().execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_off_mode_touches_nothing(tmp_path):
    path = tmp_path / "never.sqlite"
    cache = ResponseCache(path, "off")
    cache.put("k", {"a": 1})
    assert cache.get("k") is None
    assert not path.exists()


def test_bad_arguments(tmp_path):
    with pytest.raises(InputError):
        ResponseCache(tmp_path / "x", "write")
    with pytest.raises(InputError):
        ResponseCache(None, "rw")
    with pytest.raises(CacheError):
        ResponseCache(tmp_path / "missing.sqlite", "replay")


def test_corrupt_file_is_an_error_and_left_untouched(tmp_path):
    path = tmp_path / "corrupt.sqlite"
    junk = b"this is not a database, just some bytes " * 100
    path.write_bytes(junk)
    with pytest.raises(CacheError) as info:
        ResponseCache(path, "rw")
    assert "left untouched" in str(info.value)
    assert path.read_bytes() == junk


def test_foreign_sqlite_file_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE notes (t TEXT)")
    conn.commit()
    conn.close()
    with pytest.raises(CacheError, match="not an mmp-astar response cache"):
        ResponseCache(path, "rw")
    conn = sqlite3.connect(path)
    assert [r[0] for r in conn.execute("SELECT name FROM sqlite_master")] == ["notes"]
    conn.close()


def test_locked_file_is_a_clear_error(tmp_path):
    path = tmp_path / "locked.sqlite"
    ResponseCache(path, "rw").close()
    holder = sqlite3.connect(path, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")
    try:
        cache = ResponseCache(path, "rw", busy_timeout_s=0.05, lock_retries=1)
        with pytest.raises(CacheError, match="locked"):
            cache.put("k", {"a": 1})
    except CacheError as exc:  # the lock may already bite when opening
        assert "locked" in str(exc)
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    with ResponseCache(path, "rw") as cache:  # usable once released
        cache.put("k", {"a": 1})
        assert cache.get("k").response == {"a": 1}


def test_threads_share_one_cache(tmp_path):
    cache = ResponseCache(tmp_path / "t.sqlite", "rw")
    errors = []

    def work(t):
        try:
            for i in range(40):
                cache.put(f"{t}-{i}", {"t": t, "i": i})
                assert cache.get(f"{t}-{i}").response == {"t": t, "i": i}
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(6)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    assert len(cache) == 240
    cache.close()


def _writer(path, tag, n):
    with ResponseCache(path, "rw", busy_timeout_s=10) as cache:
        for i in range(n):
            cache.put(f"{tag}-{i}", {"tag": tag, "i": i})


def test_processes_share_one_cache(tmp_path):
    path = str(tmp_path / "p.sqlite")
    ResponseCache(path, "rw").close()
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(path, t, 50)) for t in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    with ResponseCache(path, "replay") as cache:
        assert len(cache) == 150
        assert cache.get("2-49").response == {"tag": 2, "i": 49}
