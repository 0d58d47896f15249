"""The response cache on awkward media, through the real `mmp plan` command
(a cache that cannot be written never fails a query): a full disk (a tiny tmpfs), a path that is not a
file (/dev/null, a folder), read-only media (a read-only bind mount, or an
immutable folder). Tests run as root, which ignores permission bits, so the
read-only cases use mounts or `chattr +i`; where neither works the test is
skipped saying why."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
from pathlib import Path

import pytest

import run_helpers
from model_server import FakeModelServer, chat_reply
from repo_paths import REPO
from run_helpers import llm_plan_args

DEMO = REPO / "examples" / "demo_scene.json"
REPLY = "Generated Path: [[14, 12], [40, 10]]"


def mmp(*args, timeout=60):
    """Without the developer's MMP_CONFIG (run_helpers.mmp: in this process)."""
    env = {k: v for k, v in os.environ.items() if k != "MMP_CONFIG"}
    return run_helpers.mmp(*args, timeout=timeout, env=env)


def plan(url, cache, llm="custom:m"):
    return mmp(*llm_plan_args(DEMO, url, cache, llm=llm))


def _run(*cmd):
    return subprocess.run(list(cmd), capture_output=True, text=True)


def _writable(folder: Path) -> bool:
    probe = folder / ".probe"
    try:
        probe.write_text("x")
    except OSError:
        return False
    probe.unlink()
    return True


@contextlib.contextmanager
def read_only_view(folder: Path):
    """``folder`` as read-only media, even for root: a read-only bind mount
    (yields the mount point) or, failing that, ``chattr +i`` (yields ``folder``)."""
    view = folder.with_name(folder.name + "-ro")
    view.mkdir()
    if _run("mount", "--bind", str(folder), str(view)).returncode == 0:
        try:
            if _run("mount", "-o", "remount,ro,bind", str(view)).returncode == 0 and not _writable(view):
                yield view
                return
        finally:
            _run("umount", str(view))
    view.rmdir()
    if _run("chattr", "+i", str(folder)).returncode == 0:
        try:
            if not _writable(folder):
                yield folder
                return
        finally:
            _run("chattr", "-i", str(folder))
    pytest.skip("no read-only medium as this user: neither a read-only bind mount nor chattr +i works here")


@contextlib.contextmanager
def tiny_disk(folder: Path, size="1m"):
    folder.mkdir()
    done = _run("mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder))
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs to make a full disk: {done.stderr.strip()}")
    try:
        yield folder
    finally:
        _run("umount", "-l", str(folder))


def fill(folder: Path) -> None:
    """Write into ``folder`` until the file system says it is full."""
    with open(folder / "filler", "wb", buffering=0) as fh:
        while True:
            try:
                fh.write(b"\0" * 4096)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC, exc
                return


# ----------------------------------------------------------------- item 18: read-only media


def test_replay_from_a_cache_on_read_only_media(tmp_path):
    folder = tmp_path / "media"
    folder.mkdir()
    with FakeModelServer(responder=lambda r: chat_reply(REPLY)) as server:
        first = plan(server.base_url, folder / "cache.sqlite")
        url = server.base_url
    assert first.returncode == 0, first.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["cache.sqlite"]  # no -wal or -shm left beside it
    with read_only_view(folder) as media:
        again = plan(url, media / "cache.sqlite", llm="replay:custom:m")
        # Before: "unable to open database file" (WAL needs a -shm file it cannot create).
        assert again.returncode == 0, again.stderr
        assert json.loads(again.stdout)["waypoints"] == json.loads(first.stdout)["waypoints"]
        assert sorted(p.name for p in media.iterdir()) == ["cache.sqlite"]
        # A request it never recorded is still a miss, named as one.
        miss = mmp(
            *llm_plan_args(
                DEMO, url, media / "cache.sqlite", llm="replay:custom:m", query=("5,5", "90,50"), json_out=False
            )
        )
        assert miss.returncode == 1 and "is not in replay cache" in miss.stderr, miss.stderr


# ----------------------------------------------------------------- item 17: a full disk, a path that is no file


def test_a_full_disk_keeps_the_paid_reply_and_warns_in_one_line(tmp_path):
    with tiny_disk(tmp_path / "disk") as disk:

        def reply_once_the_disk_is_full(request):
            fill(disk)  # mmp has opened its cache by now; storing this reply must fail
            return chat_reply(REPLY)

        with FakeModelServer(responder=reply_once_the_disk_is_full) as server:
            proc = plan(server.base_url, disk / "cache.sqlite")
            asked = len(server.chat_requests)
    # Before: exit 1, "cannot rollback - no transaction is active", and no plan.
    assert proc.returncode == 0, proc.stderr
    assert asked == 1 and json.loads(proc.stdout)["waypoints"][1:-1] == [[14, 12], [40, 10]]  # the reply's
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "could not store the reply" in lines[0] and "database or disk is full" in lines[0]
    assert str(disk / "cache.sqlite") in lines[0] and "rollback" not in lines[0]


@pytest.mark.parametrize("where", ["/dev/null", "folder"])
def test_a_cache_path_that_is_not_a_file_is_refused_before_any_request(tmp_path, where):
    path = "/dev/null" if where == "/dev/null" else str(tmp_path)
    with FakeModelServer(responder=lambda r: chat_reply(REPLY)) as server:
        proc = plan(server.base_url, path)
        assert server.requests == []  # nothing paid for
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"mmp: error: cache path {path} is not a regular file"), proc.stderr


def test_read_only_media_with_an_unmerged_log_is_refused_not_half_read(tmp_path):
    """immutable=1 reads the main file only; replies still in a -wal beside it
    would be silent misses, so that case is one line naming the log."""
    import shutil
    import sqlite3

    from mmp_astar.errors import CacheError
    from mmp_astar.guidance.cache import ResponseCache

    live, folder = tmp_path / "live", tmp_path / "media"
    live.mkdir()
    folder.mkdir()
    ResponseCache(live / "cache.sqlite", "rw").close()
    writer = sqlite3.connect(live / "cache.sqlite", isolation_level=None)
    writer.execute("PRAGMA wal_autocheckpoint = 0")  # the row stays in the -wal while this is open
    writer.execute("INSERT INTO responses VALUES ('k', 'm', '{}', 1.0)")
    try:
        for name in ("cache.sqlite", "cache.sqlite-wal"):  # copied mid-run, without the -shm
            shutil.copy(live / name, folder / name)
    finally:
        writer.close()
    assert (folder / "cache.sqlite-wal").stat().st_size > 0
    with read_only_view(folder) as media:
        with pytest.raises(CacheError) as err:
            ResponseCache(media / "cache.sqlite", "replay")
    assert str(err.value) == (
        f"replay cache {media / 'cache.sqlite'} is on read-only media with an unmerged "
        f"write-ahead log ({media / 'cache.sqlite-wal'}): copy both files to writable "
        "media and replay from there"
    )
