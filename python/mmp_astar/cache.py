"""SQLite response cache for the model stages.

Benchmarks call the same models with the same prompts many times; the cache
makes such runs resumable and reproducible offline. The key is the SHA-256 of
the canonical JSON of the endpoint-independent request content (model,
messages, sampling parameters): the base URL, headers and API key are not part
of it, so the same request to a mirror hits the same row, and no secret can
end up in the file. The value is the endpoint's response JSON and the time it
was stored.

Modes: ``"off"`` (no file is touched), ``"rw"`` (read and write) and
``"replay"`` (read only; a miss raises :class:`~mmp_astar.errors.CacheMiss`,
so no request goes to the network).

Concurrency: one SQLite connection per thread, WAL journal, one short
``BEGIN IMMEDIATE`` transaction per write, and a busy timeout so that several
threads and processes can share one file. A file that is not a cache (corrupt,
or another program's database) raises :class:`~mmp_astar.errors.CacheError`
and is never modified; a file that stays locked past the busy timeout and the
retries raises CacheError too.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .errors import CacheError, CacheMiss, InputError

__all__ = ["CACHE_MODES", "CachedResponse", "ResponseCache", "request_key"]

CACHE_MODES = ("off", "rw", "replay")
_SCHEMA_VERSION = "1"


def request_key(model: str, messages: Any, params: Mapping[str, Any]) -> str:
    """SHA-256 hex digest of the canonical JSON of (model, messages, params).

    Canonical: sorted keys, no insignificant whitespace, UTF-8. ``params`` holds
    the sampling settings and response format; parameters set to None are
    left out, so "not given" and "None" hash alike.
    """
    content = {
        "model": model,
        "messages": messages,
        "params": {k: v for k, v in params.items() if v is not None},
    }
    blob = json.dumps(content, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CachedResponse:
    """A stored response: the endpoint's JSON body and when it was stored (Unix time)."""

    response: Any
    created: float


def _is_locked(exc: sqlite3.OperationalError) -> bool:
    msg = str(exc).lower()
    return "locked" in msg or "busy" in msg


class ResponseCache:
    """A response cache in one SQLite file, shared by threads and processes.

    >>> cache = ResponseCache("runs/cache.sqlite", mode="rw")   # doctest: +SKIP
    >>> key = request_key(model, messages, params)              # doctest: +SKIP
    >>> hit = cache.get(key)        # None on a miss in "rw" mode
    >>> cache.put(key, response_json, model=model)
    """

    def __init__(
        self,
        path: "str | os.PathLike[str] | None",
        mode: str = "rw",
        *,
        busy_timeout_s: float = 5.0,
        lock_retries: int = 3,
    ) -> None:
        if mode not in CACHE_MODES:
            raise InputError(f"cache mode must be one of {', '.join(CACHE_MODES)}; got {mode!r}")
        if busy_timeout_s < 0 or lock_retries < 0:
            raise InputError("busy_timeout_s and lock_retries must be >= 0")
        if mode != "off" and path is None:
            raise InputError(f"cache mode {mode!r} needs a file path")
        self.mode = mode
        self.path = None if path is None else os.fspath(path)
        self._busy_timeout_s = float(busy_timeout_s)
        self._lock_retries = int(lock_retries)
        self._local = threading.local()
        self._all_lock = threading.Lock()
        self._all: list[sqlite3.Connection] = []
        self._closed = False
        if mode == "replay" and not os.path.exists(self.path):
            raise CacheError(f"replay cache {self.path} does not exist")
        if mode != "off":
            self._connection()  # open now so a bad file is reported up front

    def __repr__(self) -> str:
        return f"ResponseCache(path={self.path!r}, mode={self.mode!r})"

    # -- connections -----------------------------------------------------

    def _connection(self) -> sqlite3.Connection:
        if self._closed:
            raise CacheError(f"cache {self.path} is closed")
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            return conn
        try:
            if self.mode == "replay":
                uri = "file:" + os.path.abspath(self.path) + "?mode=ro"
                conn = sqlite3.connect(
                    uri, uri=True, timeout=self._busy_timeout_s,
                    isolation_level=None, check_same_thread=False,
                )
            else:
                conn = sqlite3.connect(
                    self.path, timeout=self._busy_timeout_s,
                    isolation_level=None, check_same_thread=False,
                )
        except sqlite3.Error as exc:
            raise CacheError(f"cannot open cache {self.path}: {exc}") from None
        try:
            conn.execute(f"PRAGMA busy_timeout = {int(self._busy_timeout_s * 1000)}")
            self._check_or_create(conn)
        except CacheError:
            conn.close()
            raise
        except sqlite3.OperationalError as exc:
            conn.close()
            if _is_locked(exc):
                raise CacheError(f"cache {self.path} is locked by another process: {exc}") from None
            raise CacheError(f"cache {self.path} cannot be used: {exc}") from None
        except sqlite3.DatabaseError as exc:
            conn.close()
            raise CacheError(
                f"cache {self.path} is not a readable SQLite file ({exc}); it is left untouched: "
                "move it aside or choose another cache path"
            ) from None
        self._local.conn = conn
        with self._all_lock:
            self._all.append(conn)
        return conn

    def _check_or_create(self, conn: sqlite3.Connection) -> None:
        # Reading the schema fails on a corrupt file before anything is written.
        tables = {row[0] for row in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if tables and "mmp_cache_meta" not in tables:
            raise CacheError(
                f"{self.path} is an SQLite file but not an mmp-astar response cache; "
                "it is left untouched: choose another cache path"
            )
        if "mmp_cache_meta" in tables:
            row = conn.execute("SELECT value FROM mmp_cache_meta WHERE name='schema'").fetchone()
            if row is None or row[0] != _SCHEMA_VERSION:
                raise CacheError(
                    f"cache {self.path} has schema {row[0] if row else 'unknown'!s}, "
                    f"this version reads schema {_SCHEMA_VERSION}"
                )
            if self.mode != "replay":
                conn.execute("PRAGMA journal_mode=WAL")
            return
        if self.mode == "replay":
            raise CacheError(f"replay cache {self.path} is empty (not an mmp-astar cache)")
        conn.execute("PRAGMA journal_mode=WAL")
        self._write(conn, self._create_schema)

    @staticmethod
    def _create_schema(conn: sqlite3.Connection) -> None:
        conn.execute("CREATE TABLE IF NOT EXISTS mmp_cache_meta (name TEXT PRIMARY KEY, value TEXT)")
        conn.execute("INSERT OR IGNORE INTO mmp_cache_meta VALUES ('schema', ?)", (_SCHEMA_VERSION,))
        conn.execute(
            "CREATE TABLE IF NOT EXISTS responses ("
            " key TEXT PRIMARY KEY, model TEXT, response TEXT NOT NULL, created REAL NOT NULL)"
        )

    def _write(self, conn: sqlite3.Connection, body) -> None:
        """Run ``body(conn)`` in one IMMEDIATE transaction, retrying while the file is locked."""
        for attempt in range(self._lock_retries + 1):
            try:
                conn.execute("BEGIN IMMEDIATE")
            except sqlite3.OperationalError as exc:
                if _is_locked(exc) and attempt < self._lock_retries:
                    time.sleep(0.05 * (attempt + 1))
                    continue
                if _is_locked(exc):
                    raise CacheError(
                        f"cache {self.path} stayed locked for {self._lock_retries + 1} tries of "
                        f"{self._busy_timeout_s:g} s; another process holds it"
                    ) from None
                raise CacheError(f"cache {self.path} write failed: {exc}") from None
            try:
                body(conn)
                conn.execute("COMMIT")
                return
            except sqlite3.Error as exc:
                conn.execute("ROLLBACK")
                raise CacheError(f"cache {self.path} write failed: {exc}") from None

    # -- public API ------------------------------------------------------

    def get(self, key: str) -> Optional[CachedResponse]:
        """The stored response for ``key``; None on a miss ("rw", "off"), CacheMiss in "replay"."""
        if self.mode == "off":
            return None
        conn = self._connection()
        try:
            row = conn.execute("SELECT response, created FROM responses WHERE key = ?", (key,)).fetchone()
        except sqlite3.OperationalError as exc:
            if _is_locked(exc):
                raise CacheError(f"cache {self.path} is locked: {exc}") from None
            raise CacheError(f"cache {self.path} read failed: {exc}") from None
        except sqlite3.DatabaseError as exc:
            raise CacheError(f"cache {self.path} is corrupt: {exc}") from None
        if row is None:
            if self.mode == "replay":
                raise CacheMiss(f"request {key[:16]}... is not in replay cache {self.path}")
            return None
        try:
            return CachedResponse(json.loads(row[0]), float(row[1]))
        except ValueError:
            raise CacheError(f"cache {self.path} row {key[:16]}... is not valid JSON") from None

    def put(self, key: str, response: Any, *, model: Optional[str] = None) -> None:
        """Store ``response`` (JSON-serialisable) under ``key``; a no-op unless mode is "rw"."""
        if self.mode != "rw":
            return
        blob = json.dumps(response, sort_keys=True, ensure_ascii=False)
        conn = self._connection()
        self._write(
            conn,
            lambda c: c.execute(
                "INSERT OR REPLACE INTO responses (key, model, response, created) VALUES (?, ?, ?, ?)",
                (key, model, blob, time.time()),
            ),
        )

    def __len__(self) -> int:
        if self.mode == "off":
            return 0
        return int(self._connection().execute("SELECT COUNT(*) FROM responses").fetchone()[0])

    def close(self) -> None:
        """Close every thread's connection. Call once, when no thread uses the cache any more."""
        self._closed = True
        with self._all_lock:
            conns, self._all = self._all, []
        for conn in conns:
            try:
                conn.close()
            except sqlite3.Error:
                pass

    def __enter__(self) -> "ResponseCache":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
