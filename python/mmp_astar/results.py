"""The results stream of a benchmark run: ``OUT/results.jsonl`` and ``OUT/run.json``
(SPEC section 13). Every report is built from this one stream.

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

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional

from .errors import InputError
from .files import atomic_write_text, fsync_dir

RESULTS_FILE = "results.jsonl"
RUN_FILE = "run.json"
RUN_VERSION = 1

# Reasons of rows that say a query cannot be planned at all: a property of
# the dataset, so a resumed run does not try them again. Every other error
# (a replay miss, a worker that kept dying) is tried again on --resume.
INPUT_REASONS = ("start blocked", "goal blocked", "start outside the map", "goal outside the map",
                 "malformed file", "unreadable file")


def is_final(row: dict) -> bool:
    """True when the row ends its query for good (a result, or an input problem)."""
    return not row.get("error") or row.get("reason") in INPUT_REASONS


@dataclass
class StreamState:
    """What results.jsonl holds: complete queries' rows, in file order."""

    rows: List[dict] = field(default_factory=list)
    done: Dict[str, List[dict]] = field(default_factory=dict)   # qid -> its rows
    torn: bool = False            # the last line was cut by a kill


def read_stream(path: Path, rows_per_query: Optional[int] = None) -> StreamState:
    """Rows of every complete query in ``path`` (missing file: nothing).

    A query is complete when it has an error row, or ``rows_per_query`` rows
    (when given). An incomplete trailing query or a torn last line is left out.
    """
    state = StreamState()
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return state
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    by_qid: Dict[str, List[dict]] = {}
    offset = 0
    for number, line in enumerate(data.split(b"\n"), 1):
        end = offset + len(line) + 1
        if end > len(data):             # no newline: a write cut by a kill
            state.torn = bool(line.strip())
            break
        offset = end
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            qid = row["qid"]
        except (ValueError, KeyError, TypeError):
            raise InputError(f"{path}: line {number} is not a result row") from None
        by_qid.setdefault(qid, []).append(row)
    for qid, rows in by_qid.items():
        complete = any(r.get("error") for r in rows) or rows_per_query is None or len(rows) >= rows_per_query
        if complete:
            state.done[qid] = rows
            state.rows.extend(rows)
    return state


class ResultsWriter:
    """Appends the rows of finished queries to results.jsonl, durably."""

    def __init__(self, path: Path, keep: Iterable[dict] = ()):
        """Open for appending. ``keep``: rows a resumed run carries over; the
        file is rewritten to hold exactly them first (dropping a torn line or
        an incomplete query), atomically."""
        self.path = Path(path)
        keep = list(keep)
        if keep or self.path.exists():
            atomic_write_text(self.path, "".join(_line(r) for r in keep))
        self._fh = open(self.path, "ab")
        fsync_dir(self.path.parent)

    def write_query(self, rows: Iterable[dict]) -> None:
        """All rows of one query in one write; on disk before this returns."""
        data = "".join(_line(r) for r in rows).encode("utf-8")
        self._fh.write(data)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _line(row: dict) -> str:
    return json.dumps(row, sort_keys=True, ensure_ascii=True, allow_nan=False) + "\n"


# ------------------------------------------------------------------ run.json


def write_run(out: Path, settings: dict, info: dict) -> None:
    doc = {"version": RUN_VERSION, "settings": settings, **info}
    atomic_write_text(out / RUN_FILE, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def read_run(out: Path) -> dict:
    path = out / RUN_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{out}: no {RUN_FILE} here, so there is no run to resume or report") from None
    except (OSError, ValueError, UnicodeDecodeError):
        raise InputError(f"{path}: not a readable run file") from None
    if not isinstance(doc, dict) or doc.get("version") != RUN_VERSION or not isinstance(doc.get("settings"), dict):
        raise InputError(f"{path}: not a run file of this version (version {RUN_VERSION} expected)")
    return doc


def settings_difference(before: dict, now: dict) -> Optional[str]:
    """None when equal, else a short phrase naming the first setting that differs."""
    for key in sorted(set(before) | set(now)):
        if before.get(key) != now.get(key):
            return f"{key} was {_show(before.get(key))}, now {_show(now.get(key))}"
    return None


def _show(value) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."
