"""What the model said, kept per query: ``OUT/samples.jsonl`` (docs/design.md section 13).

One JSON line per query and model stage that called a model (a stage with an
endpoint; offline stages write none): the model, the endpoint (no
credentials), the prompt variant and the SHA-256 of the prompt as sent, the
raw reply, finish reason, tokens, latency, cached or not, the outcome and
error, what the reply's lists lost and why, the waypoints kept, the VLM's ids
and the query's fallbacks. The lines are built on the worker (``run_task``),
travel back in the ``QueryResult`` as plain JSON dicts, and are appended by
the driver just before the query's rows, flushed and fsync'd like
results.jsonl. A results row and its sample lines join by ``qid``
(:func:`samples_by_qid`).

``--log-samples``: ``on`` (default) the lines; ``off`` none (no file);
``full`` also the prompt text, and the VLM's two images as
``OUT/samples/<safe qid>-vlm-{clean,marked}.png``.

Secrets: replies and error messages come scrubbed from the client; every line
is scrubbed again with the stages' own keys before it leaves the worker; no
header, no key and no URL with credentials is ever part of a line.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import stat
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

from ..errors import InputError, option

SAMPLES_FILE = "samples.jsonl"
SAMPLES_DIR = "samples"
LOG_SAMPLES = ("off", "on", "full")
STAGES = ("llm", "vlm")
IMAGE_KINDS = ("clean", "marked")
_IMAGE_NAME = re.compile(r"[A-Za-z0-9._-]{1,100}-vlm-(clean|marked)\.png")


def check_log_samples(mode: str) -> str:
    if mode not in LOG_SAMPLES:
        raise InputError(f"{option('log_samples', mode, repr(mode))} is not one of {', '.join(LOG_SAMPLES)}")
    return mode


def safe_name(qid: str) -> str:
    """A file name for a query's images: its id with every character outside
    ``[A-Za-z0-9._-]`` as ``_``, no leading dot (so never ``..``), at most 60
    characters, and a short hash of the id so two ids never share a name."""
    text = re.sub(r"[^A-Za-z0-9._-]", "_", qid).lstrip(".")[:60] or "q"
    return f"{text}-{hashlib.sha256(qid.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}"


def _points(points) -> List[List[int]]:
    return [[int(p[0]), int(p[1])] for p in points or ()]


def sample_lines(qid: str, results: Sequence[Any], mode: str = "on", scrub=None) -> Tuple[List[dict], Dict[str, bytes]]:
    """(the sample lines of one query, {file name under OUT/samples: PNG bytes}).

    ``results``: the query's PlanResults (one per method; one guidance serves
    them all, so each stage's call is read from the first result that holds
    it). ``scrub``: a function applied to every line (the stages' keys)."""
    if mode == "off":
        return [], {}
    fallbacks = list(dict.fromkeys(f for r in results for f in r.fallbacks))
    lines: List[dict] = []
    files: Dict[str, bytes] = {}
    for stage in STAGES:
        res = next((r for r in results if stage in r.calls), None)
        if res is None:
            continue
        c = res.calls[stage]
        outcome = c["outcome"] if c["outcome"] != "failed" else f"failed: {c.get('kind', '')}"
        line: Dict[str, Any] = {
            "qid": qid,
            "stage": stage,
            "model": c.get("model"),
            "served_model": c.get("served_model"),  # the id the reply named; None: it named none
            "endpoint": c.get("endpoint") or "",
            "prompt_variant": c.get("prompt_variant"),
            "prompt_sha256": c.get("prompt_sha256"),
            "reply": res.replies.get(stage),
            "finish_reason": c.get("finish_reason"),
            "tokens_in": c.get("prompt_tokens", 0),
            "tokens_out": c.get("completion_tokens", 0),
            "latency_s": c.get("latency_s"),
            "cached": bool(c.get("cached")),
            "outcome": outcome,
            "error": c.get("error", ""),
            "fallbacks": fallbacks,
        }
        if stage == "llm":
            line["waypoints"] = _points(res.llm_waypoints)  # validated: what the search may get
            line["dropped"] = [[list(_points([p])[0]), str(why)] for p, why in res.dropped]
        else:
            candidates = _points(res.llm_waypoints)
            ids = c.get("ids")  # None: the call failed and every candidate was kept
            kept = _points(res.vlm_selected)
            line["candidates"] = candidates
            line["ids_kept"] = None if ids is None else [int(i) for i in ids]
            line["waypoints_kept"] = kept
            chosen = set(ids) if ids is not None else set(range(1, len(candidates) + 1))
            line["waypoints_dropped"] = [p for i, p in enumerate(candidates, 1) if i not in chosen]
        if mode == "full":
            exchange = res.exchanges.get(stage, {})
            line["prompt"] = exchange.get("prompt")
            images = exchange.get("images") or {}
            if images:
                name = safe_name(qid)
                line["images"] = {}
                for kind in IMAGE_KINDS:
                    if kind in images:
                        file = f"{name}-{stage}-{kind}.png"
                        files[file] = bytes(images[kind])
                        line["images"][kind] = f"{SAMPLES_DIR}/{file}"
        # Cut after scrubbing: a key cut in half would no longer be found to scrub.
        lines.append(fit_line(scrub(line) if scrub is not None else line))
    return lines, files


# What a sample line keeps of a reply, as the line spells it (JSON, non-ASCII
# escaped): the client takes replies up to 8 MiB, a line is at most
# LINE_LIMIT (1 MiB) for its readers; the paper's replies are a few kilobytes.
REPLY_KEPT_BYTES = 256 << 10
# Cut, last resort, when a hostile reply's points alone fill a line.
_LISTS = ("dropped", "candidates", "waypoints_dropped", "waypoints_kept", "waypoints", "fallbacks")


def _json_len(value) -> int:
    return len(json.dumps(value, ensure_ascii=True))


def _cut(text: str, limit: int) -> str:
    """The longest start of ``text`` whose JSON string is at most ``limit`` bytes."""
    if _json_len(text) <= limit:
        return text
    lo, hi = 0, min(len(text), limit)  # a character is at least one byte
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if _json_len(text[:mid]) <= limit:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo]


def _cut_text(line: dict, name: str, limit: int) -> dict:
    text = line.get(name)
    if not isinstance(text, str):
        return line
    kept = _cut(text, limit)
    if len(kept) == len(text):
        return line
    # The first cut's length is the reply's own: a second cut keeps it.
    chars = line.get(f"{name}_chars", len(text))
    return {**line, name: kept, f"{name}_truncated": True, f"{name}_chars": chars}


def fit_line(line: dict) -> dict:
    """``line`` as samples.jsonl may hold it: the reply cut to REPLY_KEPT_BYTES
    (``reply_truncated``: true, ``reply_chars``: its whole length), then,
    should the line still be over the readers' LINE_LIMIT, the prompt and the
    reply cut further and, last, the point lists emptied (named in ``lists_cut``)."""
    from .results import LINE_LIMIT, encode_line

    line = _cut_text(line, "reply", REPLY_KEPT_BYTES)
    for name in ("prompt", "reply"):
        for _ in range(3):  # the marks added by a cut take a few bytes more
            excess = len(encode_line(line)) - LINE_LIMIT
            if excess <= 0 or not isinstance(line.get(name), str):
                break
            line = _cut_text(line, name, max(2, _json_len(line[name]) - excess - 64))
    cut = [name for name in _LISTS if line.get(name)]
    while cut and len(encode_line(line)) > LINE_LIMIT:
        name = cut.pop(0)
        line = {**line, name: [], "lists_cut": [*line.get("lists_cut", []), name]}
    return line


def scrubber_of(stages) -> Optional[Any]:
    """A function scrubbing every key the model clients of the stages (llm, vlm) hold."""
    clients: List[Any] = []
    for stage in stages:
        client = getattr(stage, "client", None)
        if callable(getattr(client, "scrub", None)) and client not in clients:
            clients.append(client)
    if not clients:
        return None

    def scrub(value):
        for c in clients:
            value = c.scrub(value)
        return value

    return scrub


# ------------------------------------------------------------------ the folder


SAMPLES_DIR_ROLE = "the folder of the sample images"


def samples_dir(out: Path) -> Path:
    """OUT/samples, made when missing; a link or a non-folder there is refused."""
    from ..files import make_folder

    return make_folder(Path(out) / SAMPLES_DIR, SAMPLES_DIR_ROLE)


def check_samples_dir(out: Path) -> None:
    """Refuse a link or a non-folder at OUT/samples before a run changes
    anything: --force cleans that folder, --log-samples full writes into it."""
    from ..files import check_folder

    check_folder(Path(out) / SAMPLES_DIR, SAMPLES_DIR_ROLE)


def write_files(out: Path, files: Dict[str, bytes]) -> None:
    """A query's sample images under OUT/samples, each written atomically."""
    from ..files import atomic_write_bytes

    if not files:
        return
    folder = samples_dir(out)
    for name, data in files.items():
        if not _IMAGE_NAME.fullmatch(name):  # made by safe_name: never a '/' nor '..'
            raise InputError(f"sample image name {name!r} is not a safe file name")
        atomic_write_bytes(folder / name, data)


def remove_files(out: Path) -> None:
    """--force: the sample images a bench run wrote (nothing else in OUT/samples)."""
    path = Path(out) / SAMPLES_DIR
    try:
        if not stat.S_ISDIR(os.lstat(path).st_mode):
            return
        names = os.listdir(path)
    except OSError:
        return
    for name in names:
        if _IMAGE_NAME.fullmatch(name):
            try:
                os.unlink(path / name)
            except OSError:
                pass
    try:
        os.rmdir(path)
    except OSError:
        pass  # something else is in it: left alone


# ------------------------------------------------------------------ reading


def _text(v) -> bool:
    return v is None or isinstance(v, str)


def _count(v) -> bool:
    return v is None or (isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 1 << 63)


def _number(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _flag(v) -> bool:
    return v is None or isinstance(v, bool)


def _point(p) -> bool:
    return isinstance(p, list) and len(p) == 2 and all(isinstance(c, int) and not isinstance(c, bool) for c in p)


def _point_list(v) -> bool:
    return v is None or (isinstance(v, list) and all(_point(p) for p in v))


def _dropped(v) -> bool:
    return v is None or (
        isinstance(v, list)
        and all(isinstance(d, list) and len(d) == 2 and _point(d[0]) and isinstance(d[1], str) for d in v)
    )


def _ids(v) -> bool:
    return v is None or (isinstance(v, list) and all(isinstance(i, int) and not isinstance(i, bool) for i in v))


def _texts(v) -> bool:
    return v is None or (isinstance(v, list) and all(isinstance(t, str) for t in v))


def _images(v) -> bool:
    return v is None or (isinstance(v, dict) and all(k in IMAGE_KINDS and isinstance(p, str) for k, p in v.items()))


# Every field a reader of samples.jsonl uses (the report, report.html, the
# redrawn searches, the estimate), with what it must hold; a field may be
# absent (lines of earlier versions lack the newer ones).
SAMPLE_FIELDS = {
    "model": (_text, "text"),
    "endpoint": (_text, "text"),
    "prompt_variant": (_text, "text"),
    "prompt_sha256": (_text, "text"),
    "reply": (_text, "text"),
    "finish_reason": (_text, "text"),
    "outcome": (_text, "text"),
    "error": (_text, "text"),
    "prompt": (_text, "text"),
    "tokens_in": (_count, "a count"),
    "tokens_out": (_count, "a count"),
    "reply_chars": (_count, "a count"),
    "prompt_chars": (_count, "a count"),
    "latency_s": (_number, "a number"),
    "cached": (_flag, "true or false"),
    "reply_truncated": (_flag, "true or false"),
    "prompt_truncated": (_flag, "true or false"),
    "fallbacks": (_texts, "a list of text"),
    "lists_cut": (_texts, "a list of text"),
    "waypoints": (_point_list, "a list of [x, y] points"),
    "candidates": (_point_list, "a list of [x, y] points"),
    "waypoints_kept": (_point_list, "a list of [x, y] points"),
    "waypoints_dropped": (_point_list, "a list of [x, y] points"),
    "dropped": (_dropped, "a list of [[x, y], reason]"),
    "ids_kept": (_ids, "a list of integers"),
    "images": (_images, "a map of clean/marked to file names"),
}


def sample_problem(line) -> Optional[str]:
    """Why ``line`` is not a sample line (a JSON object with a string qid, a
    stage llm|vlm, and each field of SAMPLE_FIELDS it has of its type), or None."""
    if not isinstance(line, dict):
        return "a JSON object expected"
    if not isinstance(line.get("qid"), str):
        return "no string 'qid'"
    if line.get("stage") not in STAGES:
        return "'stage' is not llm or vlm"
    for name, (ok, kind) in SAMPLE_FIELDS.items():
        if name in line and not ok(line[name]):
            return f"{name!r} is not {kind}"
    return None


def read_samples(path: Path, qids: Optional[Iterable[str]] = None, skipped: Optional[List[str]] = None) -> List[dict]:
    """The sample lines of ``path`` (a missing file: none), read with the results
    stream's rules (a regular file, no link; size limits; a torn last line
    dropped). ``qids``: only these queries' lines. One line per (qid, stage):
    a later copy is left out.

    A line that is not a sample line (not JSON, over LINE_LIMIT, a field of
    the wrong type) is left out, and said in ``skipped`` ("line 3: why"),
    rather than refused: the lines only show what the models said, the
    reports come from results.jsonl, and a folder written before the writer
    capped its replies must still give its reports."""
    from .results import json_lines

    keep = None if qids is None else set(qids)
    seen = set()
    lines: List[dict] = []
    notes: List[str] = [] if skipped is None else skipped

    def skip(where: str, why: str) -> None:
        notes.append(f"{where.rpartition(': ')[2]}: {why}")

    for where, line in json_lines(Path(path), what="a samples file", item="a sample line", skip=skip):
        if where is None:
            break  # a write cut by a kill
        problem = sample_problem(line)
        if problem is not None:
            skip(where, problem)
            continue
        key = (line["qid"], line["stage"])
        if (keep is not None and line["qid"] not in keep) or key in seen:
            continue
        seen.add(key)
        lines.append(line)
    return lines


def skipped_phrase(skipped: Sequence[str], limit: int = 3) -> str:
    """The lines ``read_samples`` left out, in a phrase ("" for none)."""
    if not skipped:
        return ""
    shown = "; ".join(skipped[:limit]) + ("; ..." if len(skipped) > limit else "")
    if len(skipped) == 1:
        return f"1 line of {SAMPLES_FILE} that is not a sample line ({shown})"
    return f"{len(skipped)} lines of {SAMPLES_FILE} that are not sample lines ({shown})"


def skipped_note(skipped: Sequence[str]) -> str:
    """One sentence for report.md and the console ("" for none)."""
    phrase = skipped_phrase(skipped)
    return f"Left out: {phrase}." if phrase else ""


def samples_by_qid(lines: Iterable[dict]) -> Dict[str, List[dict]]:
    """The sample lines per query id, in file order: how a row of results.jsonl
    finds what the model said for it (``samples_by_qid(lines)[row["qid"]]``)."""
    by: Dict[str, List[dict]] = {}
    for line in lines:
        by.setdefault(line["qid"], []).append(line)
    return by
