"""Cache safety under load, crashes and corruption (beyond test_cache.py):
four processes writing at once lose no row; a writer killed with SIGKILL
mid-run leaves a database that opens and holds every committed row; a cache
file corrupted in ways SQLite only notices later (truncated, a damaged page)
is reported as CacheError and never overwritten."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3
import time

import pytest

from mmp_astar.errors import CacheError
from mmp_astar.guidance.cache import ResponseCache

ctx = multiprocessing.get_context("fork")


def _burst_writer(path, tag, n, go):
    go.wait(10)  # all four start together
    with ResponseCache(path, "rw", busy_timeout_s=10, lock_retries=10) as cache:
        for i in range(n):
            cache.put(f"{tag}-{i}", {"tag": tag, "i": i, "pad": "x" * (i % 7) * 100})
            if i % 10 == 0:
                cache.put("shared", {"last": tag})  # every process also hits one key
            assert cache.get(f"{tag}-{i}").response["i"] == i


def test_four_processes_writing_at_once_lose_no_row(tmp_path):
    path = str(tmp_path / "four.sqlite")
    ResponseCache(path, "rw").close()
    go = ctx.Event()
    n = 120
    procs = [ctx.Process(target=_burst_writer, args=(path, t, n, go)) for t in range(4)]
    for p in procs:
        p.start()
    go.set()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    with ResponseCache(path, "replay") as cache:
        assert len(cache) == 4 * n + 1
        for t in range(4):
            for i in range(n):
                assert cache.get(f"{t}-{i}").response == {"tag": t, "i": i, "pad": "x" * (i % 7) * 100}
        assert cache.get("shared").response["last"] in range(4)
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()


def _endless_writer(path, fd):
    # Reports each key on the pipe only after put() returned (= committed).
    with ResponseCache(path, "rw", busy_timeout_s=10) as cache:
        i = 0
        while True:
            cache.put(f"k-{i}", {"i": i, "blob": "y" * 2000})
            os.write(fd, f"{i}\n".encode())
            i += 1


@pytest.mark.parametrize("wait_rows", [1, 40, 300])
def test_sigkill_mid_run_keeps_every_committed_row(tmp_path, wait_rows):
    path = str(tmp_path / "killed.sqlite")
    r, w = os.pipe()
    proc = ctx.Process(target=_endless_writer, args=(path, w))
    proc.start()
    os.close(w)
    acked = []
    buf = b""
    deadline = time.monotonic() + 30
    while len(acked) < wait_rows and time.monotonic() < deadline:
        buf += os.read(r, 4096)
        *lines, buf = buf.split(b"\n")
        acked += [int(x) for x in lines]
    os.kill(proc.pid, signal.SIGKILL)  # mid-transaction, most likely
    proc.join(10)
    # whatever was already in the pipe was committed too
    os.set_blocking(r, False)
    try:
        while True:
            chunk = os.read(r, 4096)
            if not chunk:
                break
            buf += chunk
    except BlockingIOError:
        pass
    os.close(r)
    acked += [int(x) for x in buf.split(b"\n") if x.strip()]
    assert proc.exitcode == -signal.SIGKILL
    assert len(acked) >= wait_rows

    # the -wal left behind is recovered on open; every acknowledged row is there
    with ResponseCache(path, "rw") as cache:
        assert len(cache) >= len(acked)
        for i in acked:
            assert cache.get(f"k-{i}").response == {"i": i, "blob": "y" * 2000}
        cache.put("after", {"ok": True})  # and it is writable again
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()


def _filled_cache(path, n=200):
    with ResponseCache(path, "rw") as cache:
        for i in range(n):
            cache.put(f"key-{i:04d}", {"i": i, "text": "z" * 500})
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")  # everything in the main file
    conn.close()
    for suffix in ("-wal", "-shm"):
        if os.path.exists(path + suffix):
            os.remove(path + suffix)


def _use(path, mode):
    """Open the cache and touch every row, as a run would."""
    with ResponseCache(path, mode) as cache:
        for i in range(200):
            cache.get(f"key-{i:04d}")
        if mode == "rw":
            cache.put("new", {"x": 1})
        len(cache)


@pytest.mark.parametrize("damage", ["truncate_half", "zero_page", "garbage_page", "bad_header"])
@pytest.mark.parametrize("mode", ["rw", "replay"])
def test_corrupt_cache_is_reported_not_overwritten(tmp_path, damage, mode):
    path = str(tmp_path / "c.sqlite")
    _filled_cache(path)
    data = bytearray(open(path, "rb").read())
    page = 4096
    assert len(data) > 8 * page
    if damage == "truncate_half":
        data = data[: len(data) // 2 + 100]
    elif damage == "zero_page":
        data[2 * page : 5 * page] = bytes(3 * page)
    elif damage == "garbage_page":
        data[page : 3 * page] = (b"\xde\xad\xbe\xef" * page)[: 2 * page]
    else:
        data[:16] = b"SQLite format 2\x00"
    open(path, "wb").write(bytes(data))
    with pytest.raises(CacheError) as info:
        _use(path, mode)
    assert path in str(info.value)
    assert open(path, "rb").read() == bytes(data)  # reported, never overwritten
