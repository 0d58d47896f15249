"""The results stream of a benchmark run: ``OUT/results.jsonl`` and ``OUT/run.json``
(docs/design.md section 13). Every report is built from this one stream.

- ``results.jsonl``: one JSON object per row, one row per (query, method), or
  one row with an ``error`` for a query that could not be run. All rows of a
  query are appended in one write, flushed and fsync'd before the next query
  is written, so a run killed at any moment keeps every finished query; a
  torn last line (the kill landed inside a write) is dropped on reading.
- ``run.json``: the run's settings. ``--resume`` continues a run only when
  the settings that shape its rows are identical; the others (executor,
  workers, concurrency, cache path) may change between sessions.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence

from ..errors import InputError, MMPError
from ..files import (
    _open_no_link,
    atomic_write_text,
    fsync_dir,
    open_append,
    open_regular,
    read_regular_file,
)

RESULTS_FILE = "results.jsonl"
RUN_FILE = "run.json"
LOCK_FILE = ".mmp.lock"
RUN_VERSION = 1

# A row is a few hundred bytes: 1 GiB is millions of rows, far more than a
# run on one machine makes, and well inside the memory the rows take once read.
STREAM_LIMIT = 1 << 30
LINE_LIMIT = 1 << 20  # one row; an error message is cut at 500 characters
RUN_FILE_LIMIT = 64 << 20  # settings plus the dataset's query ids

# Reasons of rows that say a query cannot be planned at all: a property of
# the dataset, so a resumed run does not try them again. Every other error
# (a replay miss, a worker that kept dying) is tried again on --resume.
INPUT_REASONS = (
    "start blocked",
    "goal blocked",
    "start outside the map",
    "goal outside the map",
    "malformed file",
    "unreadable file",
    # The robot's size is a setting of the run: the same robot, the same zone.
    "start in the inflated zone",
    "goal in the inflated zone",
)


def is_final(row: dict) -> bool:
    """True when the row ends its query for good (a result, or an input problem)."""
    return not row.get("error") or row.get("reason") in INPUT_REASONS


# ------------------------------------------------------------------ the folder lock


class OutLock:
    """An exclusive lock on a run's folder for one command (bench, its
    --resume, report), so that two commands never write one results stream.

    ``flock`` on ``OUT/.mmp.lock``: the kernel releases it when the holder
    ends, however it ends, so a killed run leaves no lock to clear by hand
    (the file stays; an unheld file is no lock). The file holds the holder's
    pid for the refusal message."""

    def __init__(self, out: Path, command: str):
        self.path = Path(out) / LOCK_FILE
        for _ in range(8):
            fd = self._open(out)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _holder(fd)
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                    raise InUse(_in_use(out, holder)) from None
                raise InputError(f"{out}: cannot lock the folder ({exc.strerror})") from None
            # The lock is the file at the name now: one removed or replaced
            # between our open and our flock (a failed run cleaning up) locks nothing.
            try:
                same = os.path.samestat(os.fstat(fd), os.lstat(self.path))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        else:
            raise InputError(f"{out}: the lock file keeps changing; another program is using the folder")
        try:  # who holds it, for the refusal message only: a full disk must not stop the command here
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}, mmp {command}\n".encode("ascii", "replace"), 0)
        except OSError:
            pass
        self._fd: Optional[int] = fd

    @classmethod
    def unless_held(cls, out: Path, command: str) -> "Optional[OutLock]":
        """The lock, or None when another command holds it."""
        try:
            return cls(out, command)
        except InUse:
            return None

    def _open(self, out: Path) -> int:
        try:
            return _open_no_link(self.path, os.O_RDWR | os.O_CREAT, "the run's lock file")
        except OSError as exc:
            raise InputError(f"{out}: cannot lock the folder ({exc.strerror})") from None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the last descriptor releases the flock
            self._fd = None

    def __enter__(self) -> "OutLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


@contextlib.contextmanager
def reports_lock(out: Path):
    """Held by a command from reading the streams for the reports to the
    last report file written: ``mmp report`` during a run, and the run's own
    reports at its end. Whichever writes last has read last, so reports made
    during a run never replace the run's final ones. ``flock`` on the folder
    itself (no file to leave behind); waits, as a report takes seconds."""
    try:
        fd = os.open(str(out), os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise InputError(f"{out}: cannot lock the folder ({exc.strerror})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


class InUse(InputError):
    """The folder's lock is held by another command (the message names it)."""


def _in_use(out: Path, holder: str) -> str:
    return f"{out}: in use by another mmp command ({holder}); wait for it to end or use another --out"


def lock_holder(out: Path) -> Optional[str]:
    """Who holds ``out``'s lock ("pid 12, mmp bench"), or None when no one
    does. Makes nothing: a refusal may ask before the folder is ours."""
    try:
        fd = os.open(str(Path(out) / LOCK_FILE), os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None  # no lock file (or a link: no lock of ours)
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # shared: asking never blocks a holder
        except OSError as exc:
            return _holder(fd) if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN) else None
        return None
    finally:
        os.close(fd)  # releases the shared lock


def refuse_in_use(out: Path) -> None:
    """InputError "in use" when another command holds ``out``'s lock: said
    before any refusal of what the folder holds, which that command may be
    writing at this moment."""
    holder = lock_holder(out)
    if holder is not None:
        raise InUse(_in_use(out, holder))


def _holder(fd: int) -> str:
    """Who holds the lock, as its holder wrote it ("pid 12, mmp bench"); a file
    some other program wrote or locked names no one."""
    import re

    text = os.pread(fd, 100, 0).decode("ascii", "replace").strip()
    return text if re.fullmatch(r"pid \d+, mmp [a-z -]{1,30}", text) else "another process"


# ------------------------------------------------------------------ rows


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number a row may hold")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e999 reads as inf
        raise ValueError(f"{text} is not a finite number")
    return value


_NUM = (int, float)
_COUNT_LIMIT = 1 << 63
# Field -> (types, required in a result row). Every row needs qid, index,
# group, query and method; an error row also error and reason.
_RESULT_FIELDS = {
    "map": (str, False),
    "alpha": (_NUM, False),
    "compat": (str, False),
    "mode": (str, False),  # the search mode; rows of earlier runs lack it (reference)
    "decay": (str, False),
    "guide_operations": (int, True),
    "guide_build_operations": (int, False),
    "model_ms": (_NUM, True),
    "guide_ms": (_NUM, False),  # the offline guide's wall time; rows of earlier runs lack it
    "fallbacks": (str, False),
    "found": (bool, True),
    "valid": (bool, True),
    "length": ((*_NUM, str), True),
    "operations": ((int, str), True),
    "storage": ((int, str), True),
    "expansions": ((int, str), False),
    "waypoints": (int, False),
    "search_ms": (_NUM, True),
    # Added with the corridor method; rows of earlier runs lack them.
    "rekeys": ((int, str), False),
    "corridor_fallback": (bool, False),
    # A MovingAI .scen's optimal length ("" for queries without one) and the A*
    # row's comparison with it ("match", "mismatch"; "" when not compared).
    "reference_length": ((*_NUM, str), False),
    "reference_check": (str, False),
    # A run with a robot (bench.robot): the path's travel cost and least
    # clearance ("" for no path; a clearance null on a map without obstacles).
    "cost": ((*_NUM, str), False),
    "clearance": ((*_NUM, str, type(None)), False),
}


def _type_ok(value, types) -> bool:
    if isinstance(value, bool):  # JSON true is not a count
        return types is bool or (isinstance(types, tuple) and bool in types)
    if not isinstance(value, types):
        return False
    if isinstance(value, str):
        return types is str or value == ""  # a number field holds a number or "" (not measured)
    if isinstance(value, (int, float)):
        return 0 <= value < _COUNT_LIMIT or (types is _NUM and abs(value) < _COUNT_LIMIT)
    return True


def check_row(row, where: str) -> dict:
    """``row`` when it has the fields and types of a result or error row, else
    InputError naming ``where`` (file and line) and the field."""
    if not isinstance(row, dict):
        raise InputError(f"{where}: not a result row (a JSON object expected)")

    def need(name, types):
        if name not in row:
            raise InputError(f"{where}: not a result row (no {name!r})")
        if not _type_ok(row[name], types):
            raise InputError(f"{where}: not a result row ({name!r} is {json.dumps(row[name])[:40]})")

    for name in ("qid", "group", "query"):
        need(name, str)
    need("index", int)
    if row.get("error"):
        need("error", str)
        need("reason", str)
        if row.get("method") is not None:
            need("method", str)
        return row
    need("method", str)
    for name, (types, required) in _RESULT_FIELDS.items():
        if required or name in row:
            need(name, types)
    return row


@dataclass
class StreamState:
    """What results.jsonl holds: complete queries' rows, in file order."""

    rows: List[dict] = field(default_factory=list)
    done: Dict[str, List[dict]] = field(default_factory=dict)  # qid -> its rows
    torn: bool = False  # the last line was cut by a kill
    dropped: Dict[str, int] = field(default_factory=dict)  # why -> rows left out

    def notes(self) -> List[str]:
        """One phrase per kind of row left out, for report.md and the console."""
        return [f"{n} {why}" for why, n in self.dropped.items() if n]


def left_out_note(notes: Sequence[str], where: str) -> str:
    """One sentence for what a reader left out (``StreamState.notes``) of ``where``."""
    return f"Left out of {where}: {', '.join(notes)}." if notes else ""


class _Overlong:
    """A line over LINE_LIMIT, read past in bounded pieces (``_lines``)."""


_OVERLONG = _Overlong()


def _lines(path: Path, what: str = "a results stream", item: str = "a result row", long_ok: bool = False):
    """(number, bytes) of each complete line, then (number, None) for a torn
    last line; reads a regular file only, at most STREAM_LIMIT bytes. A line
    over LINE_LIMIT is an InputError, or with ``long_ok`` (number, _OVERLONG),
    read past without holding more than LINE_LIMIT bytes of it."""
    fh = open_regular(path, limit=STREAM_LIMIT, what=what)
    if fh is None:
        return
    with fh:
        number, total = 0, 0

        def read() -> bytes:
            nonlocal total
            piece = fh.readline(LINE_LIMIT + 1)
            total += len(piece)
            if total > STREAM_LIMIT:
                raise InputError(f"{path}: over the {STREAM_LIMIT} bytes {what} may hold")
            return piece

        while True:
            line = read()
            if not line:
                return
            number += 1
            if len(line) > LINE_LIMIT:
                if not long_ok:
                    raise InputError(f"{path}: line {number} is over {LINE_LIMIT} bytes, not {item}")
                while line and not line.endswith(b"\n"):
                    line = read()
                if not line:  # the file ends inside it: a write cut by a kill
                    yield number, None
                    return
                yield number, _OVERLONG
                continue
            if not line.endswith(b"\n"):  # no newline: a write cut by a kill
                yield number, None if line.strip() else b""
                return
            yield number, line


def json_lines(path: Path, what: str = "a results stream", item: str = "a result row", skip=None):
    """(where, object) for each complete line of a JSON-lines file, then
    (None, None) if its last line was torn by a kill; ``where`` names the
    file and line. A line that is not UTF-8 JSON, holds NaN, Infinity or
    1e999, is nested too deeply or is over LINE_LIMIT is an InputError; with
    ``skip`` (a function of where and why) it is passed to it and left out."""

    def bad(where: str, why: str) -> None:
        if skip is None:
            raise InputError(f"{where} is not {item}: {why}")
        skip(where, why)

    for number, line in _lines(Path(path), what=what, item=item, long_ok=skip is not None):
        if line is None:
            yield None, None
            return
        where = f"{path}: line {number}"
        if isinstance(line, _Overlong):
            bad(where, f"over {LINE_LIMIT} bytes")
            continue
        if not line.strip():
            continue
        try:
            # Decoded here, never by json.loads: given bytes it guesses UTF-16
            # or UTF-32 from NUL bytes, and names a codec no writer used.
            obj = json.loads(line.decode("utf-8"), parse_constant=_refuse_constant, parse_float=_finite_float)
        except RecursionError:
            bad(where, "nested too deeply")
            continue
        except ValueError as exc:  # UnicodeDecodeError included
            bad(where, f"not UTF-8 JSON ({str(exc).splitlines()[0][:80]})")
            continue
        yield where, obj


def read_stream(
    path: Path, methods: Optional[Sequence[str]] = None, qids: Optional[Sequence[str]] = None
) -> StreamState:
    """Rows of every complete query in ``path`` (missing file: nothing).

    ``methods``: the run's method names; a query is complete when it has an
    error row or a row of every one of them (without ``methods``, every query
    is). ``qids``: the run's queries. A row of a method or query not in the
    run, and a second row for one (query, method), are left out and counted
    in ``dropped``; an incomplete query and a torn last line are left out.
    A line that is not a result row is an InputError naming it.
    """
    state = StreamState()
    known_q = None if qids is None else set(qids)
    known_m = None if methods is None else set(methods)
    dropped = {"duplicate rows": 0, "rows of queries not in the dataset": 0, "rows of methods not in the run": 0}
    by_qid: Dict[str, Dict[Optional[str], dict]] = {}
    for where, row in json_lines(Path(path)):
        if where is None:
            state.torn = True
            break
        check_row(row, where)
        if known_q is not None and row["qid"] not in known_q:
            dropped["rows of queries not in the dataset"] += 1
            continue
        if known_m is not None and row["method"] is not None and row["method"] not in known_m:
            dropped["rows of methods not in the run"] += 1
            continue
        rows = by_qid.setdefault(row["qid"], {})
        if row["method"] in rows:
            dropped["duplicate rows"] += 1
            continue
        rows[row["method"]] = row
    for qid, rows in by_qid.items():
        results = [r for m, r in rows.items() if m is not None and not r.get("error")]
        errors = [r for r in rows.values() if r.get("error")]
        if known_m is None or {r["method"] for r in results} == known_m:
            chosen = results if results else errors[:1]
            dropped["duplicate rows"] += len(rows) - len(chosen)  # an error row beside a whole result
        elif errors:
            chosen = errors[:1]
            dropped["duplicate rows"] += len(rows) - 1
        else:
            continue
        state.done[qid] = chosen
        state.rows.extend(chosen)
    state.dropped = {k: v for k, v in dropped.items() if v}
    return state


class ResultsWriter:
    """Appends the rows of finished queries to results.jsonl, durably."""

    def __init__(self, path: Path, keep: Iterable[dict] = (), what: str = "the results stream"):
        """Open for appending. ``keep``: rows a resumed run carries over; the
        file is rewritten to hold exactly them first (dropping a torn line, an
        incomplete query or rows left out on reading), atomically. ``what``:
        the file in messages (samples.jsonl is written the same way)."""
        self.path = Path(path)
        keep = list(keep)
        if keep or os.path.lexists(self.path):  # lexists: a dangling link is replaced, not followed
            atomic_write_text(self.path, "".join(encode_line(r) for r in keep))
        self._fh = open_append(self.path, what=what)
        fsync_dir(self.path.parent)

    def write_query(self, rows: Iterable[dict]) -> None:
        """All rows of one query in one write; on disk before this returns."""
        data = "".join(encode_line(r) for r in rows).encode("utf-8")
        try:
            self._fh.write(data)
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            raise MMPError(
                f"{self.path}: cannot write ({exc.strerror or exc}); every query before this one "
                "is kept: make room, then run the same command with --resume"
            ) from None

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:
            pass  # the failed write was reported; what is on disk is read back on --resume


def encode_line(row: dict) -> str:
    """One line of results.jsonl or samples.jsonl, as the writer writes it."""
    return json.dumps(row, sort_keys=True, ensure_ascii=True, allow_nan=False) + "\n"


# ------------------------------------------------------------------ run.json


def write_run(out: Path, settings: dict, info: dict) -> None:
    doc = {"version": RUN_VERSION, "settings": settings, **info}
    atomic_write_text(out / RUN_FILE, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n")


# Fields of run.json the readers use, and their types.
_RUN_FIELDS = {"methods": int, "title": str, "command": str, "qids": list, "executor": str}


def read_run(out: Path) -> dict:
    """run.json of ``out``, checked: a regular file of this version whose
    fields have the types the readers expect."""
    path = Path(out) / RUN_FILE
    data = read_regular_file(path, limit=RUN_FILE_LIMIT, what="a run file")
    if data is None:
        raise InputError(f"{out}: no {RUN_FILE} here, so there is no run to resume or report")
    try:
        doc = json.loads(data.decode("utf-8"), parse_constant=_refuse_constant, parse_float=_finite_float)
    except (ValueError, UnicodeDecodeError, RecursionError):
        raise InputError(f"{path}: not a readable run file") from None
    if not isinstance(doc, dict) or doc.get("version") != RUN_VERSION or not isinstance(doc.get("settings"), dict):
        raise InputError(f"{path}: not a run file of this version (version {RUN_VERSION} expected)")
    for name, kind in _RUN_FIELDS.items():
        if name in doc and (not isinstance(doc[name], kind) or isinstance(doc[name], bool)):
            raise InputError(f"{path}: {name!r} is not a{'n' if kind is int else ''} {kind.__name__}")
    settings = doc["settings"]
    methods = settings.get("methods")
    if methods is not None and not (isinstance(methods, list) and methods and all(isinstance(m, str) for m in methods)):
        raise InputError(f"{path}: settings 'methods' is not a list of method names")
    if "qids" in doc and not all(isinstance(q, str) for q in doc["qids"]):
        raise InputError(f"{path}: 'qids' is not a list of query ids")
    queries = settings.get("queries")
    if queries is not None and (not isinstance(queries, int) or isinstance(queries, bool) or queries < 0):
        raise InputError(f"{path}: settings 'queries' is not a count")
    return doc


def settings_difference(before: dict, now: dict) -> Optional[str]:
    """None when equal, else a short phrase naming the first setting that differs."""
    for key in sorted(set(before) | set(now)):
        was, is_ = before.get(key), now.get(key)
        if was != is_:
            if isinstance(was, dict) and isinstance(is_, dict):  # the robot's settings: name the one that differs
                sub = next(k for k in sorted(set(was) | set(is_)) if was.get(k) != is_.get(k))
                return f"{key} {sub} was {_show(was.get(sub))}, now {_show(is_.get(sub))}"
            return f"{key} was {_show(was)}, now {_show(is_)}"
    return None


def _show(value) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."
