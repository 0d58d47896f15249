"""SQLite response cache: keys, modes, concurrency, corrupt and locked files."""

from __future__ import annotations

import multiprocessing
import os
import sqlite3
import threading

import pytest

from mmp_astar.errors import CacheError, CacheMiss, InputError
from mmp_astar.guidance.cache import ResponseCache, endpoint_identity, request_key

MSGS = [{"role": "user", "content": "Start Point: [1, 1]"}]


URL = "http://127.0.0.1:8000/v1"


def test_key_is_canonical_and_content_sensitive():
    k = request_key("m", MSGS, {"temperature": 0.0, "max_tokens": 10}, base_url=URL)
    assert len(k) == 64
    assert k == request_key(
        "m", [dict(reversed(list(MSGS[0].items())))], {"max_tokens": 10, "temperature": 0.0}, base_url=URL
    )
    assert k == request_key("m", MSGS, {"temperature": 0.0, "max_tokens": 10, "seed": None}, base_url=URL)
    assert k != request_key("m2", MSGS, {"temperature": 0.0, "max_tokens": 10}, base_url=URL)
    assert k != request_key("m", MSGS, {"temperature": 0.5, "max_tokens": 10}, base_url=URL)
    assert k != request_key(
        "m", [{"role": "user", "content": "Start Point: [1, 2]"}], {"temperature": 0.0, "max_tokens": 10}, base_url=URL
    )


def test_key_names_the_endpoint_by_its_normalised_base_url():
    def key(url):
        return request_key("m", MSGS, {"temperature": 0.0}, base_url=url)

    # One endpoint, several spellings: scheme and host case, default port, trailing slash.
    same = ["http://127.0.0.1:8000/v1", "HTTP://127.0.0.1:8000/v1/", "http://127.0.0.1:8000/v1//"]
    assert len({key(u) for u in same}) == 1
    assert key("https://API.example.com/v1") == key("https://api.example.com:443/v1")
    assert key("http://Example.com/v1") == key("http://example.com:80/v1/")
    # Another endpoint is another key: host, port, scheme, path (path case kept).
    others = [
        "http://127.0.0.1:8000/v1",
        "http://127.0.0.2:8000/v1",
        "http://127.0.0.1:8001/v1",
        "https://127.0.0.1:8000/v1",
        "http://127.0.0.1:8000/v2",
        "http://127.0.0.1:8000/V1",
        "http://[::1]:8000/v1",
    ]
    assert len({key(u) for u in others}) == len(others)
    # Never part of the identity: credentials, query, fragment (a secret may hide there).
    assert endpoint_identity("http://user:sk-secret@Host:8000/v1/?key=sk-secret#frag") == "http://host:8000/v1"
    assert endpoint_identity("http://[::1]:8000/v1") == "http://[::1]:8000/v1"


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


def _schema_1_file(path):
    """A cache as the previous version wrote it (its schema, its key scheme)."""
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE mmp_cache_meta (name TEXT PRIMARY KEY, value TEXT)")
    conn.execute("INSERT INTO mmp_cache_meta VALUES ('schema', '1')")
    conn.execute(
        "CREATE TABLE responses (key TEXT PRIMARY KEY, model TEXT, response TEXT NOT NULL, created REAL NOT NULL)"
    )
    conn.execute("INSERT INTO responses VALUES ('k', 'm', '{\"choices\": []}', 1.0)")
    conn.commit()
    conn.close()


@pytest.mark.parametrize("mode", ["rw", "replay"])
def test_a_cache_of_the_old_key_scheme_is_refused_in_one_line(tmp_path, mode):
    path = tmp_path / "old.sqlite"
    _schema_1_file(path)
    before = path.read_bytes()
    with pytest.raises(CacheError) as err:
        ResponseCache(path, mode)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    assert "older" in msg and "did not include the endpoint" in msg
    assert path.read_bytes() == before  # left as it was


def test_a_new_cache_has_the_new_schema(tmp_path):
    ResponseCache(tmp_path / "n.sqlite", "rw").close()
    conn = sqlite3.connect(tmp_path / "n.sqlite")
    assert conn.execute("SELECT value FROM mmp_cache_meta WHERE name='schema'").fetchone() == ("2",)
    conn.close()


# (file name, the file an unquoted SQLite URI opened instead)
@pytest.mark.parametrize(
    "name, decoy", [("c#o.sqlite", "c"), ("c?o.sqlite", "c"), ("c%41.sqlite", "cA.sqlite"), ("100%.sqlite", None)]
)
def test_replay_opens_the_exact_file_whatever_its_name(tmp_path, name, decoy):
    with ResponseCache(tmp_path / name, "rw") as cache:
        cache.put("k", {"from": "the named file"})
    if decoy is not None:
        with ResponseCache(tmp_path / decoy, "rw") as other:
            other.put("k", {"from": "another file"})
    with ResponseCache(tmp_path / name, "replay") as replay:
        assert replay.get("k").response == {"from": "the named file"}
        assert len(replay) == 1


def test_a_full_cache_reports_disk_full_not_the_failed_rollback(tmp_path):
    # max_page_count makes SQLite itself answer SQLITE_FULL, which rolls the
    # transaction back on its own; a second ROLLBACK hid the error.
    with ResponseCache(tmp_path / "full.sqlite", "rw") as cache:
        cache.put("small", {"a": 1})
        conn = cache._connection()
        pages = conn.execute("PRAGMA page_count").fetchone()[0]
        conn.execute(f"PRAGMA max_page_count = {pages}")
        with pytest.raises(CacheError) as err:
            cache.put("big", {"a": "x" * 50_000})
        assert "database or disk is full" in str(err.value) and "rollback" not in str(err.value)
        assert not conn.in_transaction
        assert cache.get("small").response == {"a": 1} and cache.get("big") is None
        cache.put("small2", {"b": 2})  # still usable for what fits
        assert cache.get("small2").response == {"b": 2}


@pytest.mark.parametrize("mode", ["rw", "replay"])
def test_a_cache_path_that_is_not_a_regular_file_is_refused(tmp_path, mode):
    for path in ("/dev/null", str(tmp_path)):
        with pytest.raises(InputError) as err:
            ResponseCache(path, mode)
        assert str(err.value).startswith(f"cache path {path} is not a regular file")
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_a_cached_row_nested_too_deeply_is_a_cache_error(tmp_path):
    import sqlite3

    from mmp_astar.errors import CacheError
    from mmp_astar.guidance.cache import ResponseCache

    path = tmp_path / "c.sqlite"
    ResponseCache(str(path)).close()
    with sqlite3.connect(path) as conn:
        conn.execute("INSERT INTO responses VALUES ('k', 'm', ?, 0)", ("[" * 100_000 + "]" * 100_000,))
    cache = ResponseCache(str(path))
    with pytest.raises(CacheError) as err:
        cache.get("k")
    cache.close()
    assert str(err.value) == f"cache {path} row k... is JSON nested too deeply"


def test_in_mode_is_the_same_file_in_another_mode(tmp_path):
    path = str(tmp_path / "c.sqlite")
    with ResponseCache(path, mode="rw") as cache:
        assert cache.in_mode("rw") is cache
        cache.put("k1", {"a": 1}, model="m")
        replay = cache.in_mode("replay")
        try:
            assert (replay.path, replay.mode) == (path, "replay")
            assert replay.get("k1").response == {"a": 1}
            with pytest.raises(CacheMiss):
                replay.get("k2")
            replay.put("k2", {"b": 2})  # read-only: ignored
        finally:
            replay.close()
        assert cache.get("k2") is None
