"""report.html: one self-contained page beside report.md (docs/design.md section 10.4).

Built from what report.md is built from and nothing else: report.md's own
text (its tables, the Model calls account and the skipped queries, turned
into HTML cell for cell, so the page shows the same numbers), the plots
written beside it, and a per-query view: the worst and the best queries by
operation ratio (``metrics.per_query_ratios`` of the focus method, see
``focus_method``) and every query with a fallback, a failed model call or an
error. At most ``MAX_PICTURES`` of them get a picture (each method's
explored cells, path, waypoints kept and dropped; ``render.comparison_image``
of searches done again by ``redraw``) beside what the model replied
(OUT/samples.jsonl) and what was taken from it; the others are table rows
(at most ``MAX_LISTED``), so a 10^4-query run still makes a page of a few
megabytes.

Self-contained and inert: the style is inline, every picture a ``data:``
URI, there is no script, and a Content-Security-Policy forbids loading
anything else. Every text from a model, a file or a row goes through
``html.escape``: a reply holding ``<script>`` shows as text.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

HTML_FILE = "report.html"
MAX_PICTURES = 24  # queries drawn (each picture is a few tens of kilobytes)
WORST = 8  # of them, the queries with the highest operation ratio of the focus method
BEST = 8  # and the lowest; the rest of the pictures go to queries with a fallback or an error
MAX_LISTED = 1000  # further queries with a fallback or an error, as table rows
MAX_PANELS = 4  # methods drawn per query: astar, the focus method, then the run's order
PANEL_PX = 360  # long side of one method's panel
MAX_PICTURE_WIDTH = 1600  # a wider picture (a large map: one pixel per cell) is scaled down
REPLY_CHARS = 4000  # of a model's reply shown (the whole of it is in samples.jsonl)
PLOT_LIMIT = 16 << 20  # bytes of one plot read back
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em auto; max-width: 1700px; padding: 0 1em; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; margin-top: 1.6em; } h3 { margin-top: 1.2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
code, pre { font-family: ui-monospace, monospace; font-size: 12px; }
pre { white-space: pre-wrap; word-break: break-word; background: #f7f7f7; border: 1px solid #ddd;
      padding: 6px; max-height: 22em; overflow: auto; margin: 0.3em 0; }
img { max-width: 100%; border: 1px solid #ddd; }
figure { display: inline-block; width: 46%; min-width: 360px; margin: 0.5em; vertical-align: top; }
figure img { width: 100%; }
.query { border-top: 2px solid #888; margin-top: 1.5em; }
.stages { display: flex; flex-wrap: wrap; gap: 1em; }
.stage { flex: 1 1 45%; min-width: 320px; }
.why, .note { color: #555; }
ul.drops { margin: 0; padding-left: 1.1em; }
ul.drops .list { font-weight: bold; }
"""


def _e(value) -> str:
    return html.escape(str(value), quote=True)


# ------------------------------------------------------------------ report.md as HTML

_CODE = re.compile(r"`([^`]*)`")
_BAR = re.compile(r"(?<!\\)\|")


def _inline(text: str) -> str:
    """One line of report.md as HTML: escaped, `code` spans as <code>."""
    return _CODE.sub(lambda m: f"<code>{m.group(1)}</code>", _e(text))


def _table(lines: Sequence[str]) -> str:
    rows = []
    for i, line in enumerate(lines):
        cells = [c.strip().replace("\\|", "|") for c in _BAR.split(line.strip())[1:-1]]
        if i == 1 and all(set(c) <= set("-:") for c in cells):
            continue  # the header's separator
        tag = "th" if i == 0 else "td"
        rows.append("<tr>" + "".join(f"<{tag}>{_inline(c)}</{tag}>" for c in cells) + "</tr>")
    return "<table>\n" + "\n".join(rows) + "\n</table>"


def markdown_html(md: str) -> str:
    """report.md's text as HTML: its headings, paragraphs and tables, each cell
    as report.md writes it (report.md is the subset of Markdown reports.py writes)."""
    parts: List[str] = []
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("|"):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            parts.append(_table(lines[i:j]))
            i = j
            continue
        heading = re.match(r"(#{1,4}) (.*)", line)
        if heading:
            level = len(heading.group(1))
            parts.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
        elif line.strip():
            j = i
            while j + 1 < len(lines) and lines[j + 1].strip() and not re.match(r"[|#]", lines[j + 1]):
                j += 1
            parts.append("<p>" + " ".join(_inline(t) for t in lines[i : j + 1]) + "</p>")
            i = j
        i += 1
    return "\n".join(parts)


# ------------------------------------------------------------------ which queries


def focus_method(methods: Sequence[str]) -> Optional[str]:
    """The method whose operation ratio ranks the queries: the run's first
    mmp-astar method, else its first method besides astar, else none."""
    others = [m for m in methods if m != "astar"]
    return next((m for m in others if m.startswith("mmp-astar")), others[0] if others else None)


def _flag(rows: Sequence[dict]) -> Optional[str]:
    """Why a query's rows call for a look: an error, a failed model call, a fallback."""
    for r in rows:
        if r.get("error"):
            return f"error: {r.get('reason') or 'error'}"
    for r in rows:
        for stage in ("llm", "vlm"):
            if str(r.get(f"{stage}_call") or "").startswith("failed"):
                return f"{stage} call {r[f'{stage}_call']}"
    for r in rows:
        if r.get("fallbacks"):
            return "fallback"
    return None


def select_queries(rows: Sequence[dict], ratios: Dict[str, Optional[float]]) -> Tuple[list, list, int]:
    """(queries pictured, queries listed, queries left out), each a list of
    (qid, why). ``ratios``: qid -> the focus method's operation ratio."""
    by_qid: Dict[str, List[dict]] = {}
    for r in rows:
        by_qid.setdefault(r["qid"], []).append(r)
    ranked = sorted((v, q) for q, v in ratios.items() if v is not None)
    chosen: Dict[str, str] = {}
    for v, q in reversed(ranked[-WORST:] if WORST else []):
        chosen.setdefault(q, f"among the {WORST} highest operation ratios ({v:.1f})")
    for v, q in ranked[:BEST]:
        chosen.setdefault(q, f"among the {BEST} lowest operation ratios ({v:.1f})")
    flagged = [(q, why) for q, rs in by_qid.items() if (why := _flag(rs)) is not None]
    pictured = [(q, why) for q, why in chosen.items()]
    listed = []
    for q, why in flagged:
        if q in chosen:
            chosen[q] += f"; {why}"
            continue
        searchable = not any(r.get("error") for r in by_qid[q])
        if searchable and len(pictured) < MAX_PICTURES:
            pictured.append((q, why))
        else:
            listed.append((q, why))
    pictured = [(q, chosen.get(q, why)) for q, why in pictured]
    return pictured, listed[:MAX_LISTED], max(0, len(listed) - MAX_LISTED)


# ------------------------------------------------------------------ one query


def _points(points) -> str:
    pts = [f"({int(p[0])}, {int(p[1])})" for p in points or ()]
    return ", ".join(pts) if pts else "none"


class _Html(str):
    """A table cell's value that is markup already (its parts escaped)."""


_REFUSED_LIST = re.compile(r"^reply list (\d+) refused: (.*)$", re.S)
_REFUSED_UNNUMBERED = "reply list refused: "  # samples.jsonl of runs before the lists were numbered
TAKEN = "taken list"  # the heading of the taken list's drops


def drop_groups(pairs) -> List[Tuple[str, List[str]]]:
    """The dropped entries grouped by the reply list they came from, in
    order: ``(heading, entries)``. A refused list's points share one heading
    (its number and the reason); the taken list's points dropped by the
    checks (blocked, outside, ...) share "taken list", each with its reason.
    Entries of older records without a list number group by their reason
    where they stand one after another."""
    groups: List[Tuple[str, List[str]]] = []
    index: Dict[str, int] = {}
    last = None  # the previous entry's group key
    for p, why in pairs or ():
        point = f"({int(p[0])}, {int(p[1])})"
        why = str(why)
        numbered = _REFUSED_LIST.match(why)
        if numbered:
            n, reason = numbered.groups()
            key, heading, entry = f"list {n}", f"reply list {n}, refused: {reason}", point
        elif why.startswith(_REFUSED_UNNUMBERED):
            heading, entry = f"a reply list, refused: {why[len(_REFUSED_UNNUMBERED) :]}", point
            follows = last is not None and last.startswith("unnumbered ") and groups[index[last]][0] == heading
            key = last if follows and last is not None else f"unnumbered {len(groups)}"
        else:
            key, heading, entry = "taken", TAKEN, f"{point} {why}"
        if key not in index:
            index[key] = len(groups)
            groups.append((heading, []))
        groups[index[key]][1].append(entry)
        last = key
    return groups


def _dropped(pairs) -> _Html:
    groups = drop_groups(pairs)
    if not groups:
        return _Html("none")
    items = "".join(
        f'<li><span class="list">{_e(heading)}</span>: {_e(("; " if heading == TAKEN else ", ").join(entries))}</li>'
        for heading, entries in groups
    )
    return _Html(f'<ul class="drops">{items}</ul>')


def _reply(line: dict) -> str:
    text = line.get("reply")
    if not text:
        return '<p class="note">(no reply)</p>'
    shown = text[:REPLY_CHARS]
    more = len(text) - len(shown)
    tail = f"{more} more characters in samples.jsonl" if more > 0 else ""
    if line.get("reply_truncated"):
        # samples.jsonl keeps the start of a reply over its cap (samples.REPLY_KEPT_BYTES).
        whole = line.get("reply_chars")
        cut = f"the reply was {_e(whole)} characters, samples.jsonl keeps the first {len(text)}"
        tail = f"{tail}; {cut}" if tail else cut
    return f"<pre>{_e(shown)}</pre>" + (f'<p class="note">{tail}</p>' if tail else "")


def _stage_html(stage: str, line: Optional[dict], res) -> str:
    """A model stage's reply beside what was taken from it; an offline stage's
    choice (from the search done again)."""
    label = {"llm": "LLM", "vlm": "VLM"}[stage]
    if line is not None:
        head = (
            f"<h4>{label}: {_e(line.get('model'))}</h4><p>outcome {_e(line.get('outcome'))}"
            f"{' (cached)' if line.get('cached') else ''}, tokens in {_e(line.get('tokens_in'))}, "
            f"out {_e(line.get('tokens_out'))}, finish {_e(line.get('finish_reason'))}</p>"
        )
        if line.get("error"):
            head += f"<p>error: {_e(line['error'])}</p>"
        if stage == "llm":
            taken = [("waypoints taken", _points(line.get("waypoints"))), ("dropped", _dropped(line.get("dropped")))]
        else:
            ids = line.get("ids_kept")
            taken = [
                ("candidates", _points(line.get("candidates"))),
                ("ids kept", "none (the call failed: all kept)" if ids is None else ", ".join(map(str, ids)) or "none"),
                ("waypoints kept", _points(line.get("waypoints_kept"))),
                ("dropped", _points(line.get("waypoints_dropped"))),
            ]
        reply = _reply(line)
    elif res is not None:
        name = res.llm if stage == "llm" else res.vlm
        head = f"<h4>{label}: {_e(name)}</h4>"
        reply = '<p class="note">an offline stage: no reply; its choice from the search done again</p>'
        if stage == "llm":
            taken = [("waypoints taken", _points(res.llm_waypoints)), ("dropped", _dropped(res.dropped))]
        else:
            kept = list(res.vlm_selected or [])
            taken = [
                ("candidates", _points(res.llm_waypoints)),
                ("waypoints kept", _points(kept)),
                ("dropped", _points([p for p in res.llm_waypoints if p not in kept])),
            ]
    else:
        return ""
    table = "".join(f"<tr><th>{_e(k)}</th><td>{v if isinstance(v, _Html) else _e(v)}</td></tr>" for k, v in taken)
    return f'<div class="stage">{head}<h5>reply</h5>{reply}<h5>taken</h5><table>{table}</table></div>'


def drawn_methods(results: Sequence[dict], focus: Optional[str]) -> List[str]:
    """The methods a picture shows: astar, the focus method, then the run's order,
    MAX_PANELS at most, searched ones only (a polyline row counts no operation)."""
    searched = list(dict.fromkeys(r["method"] for r in results if r.get("operations") != ""))
    order = sorted(searched, key=lambda m: (m != "astar", m != focus))  # stable: the run's order after those
    return order[:MAX_PANELS]


def _panels(redrawn, focus: Optional[str], llm_line: Optional[dict] = None):
    """(name, search result, discarded points) for at most MAX_PANELS searched
    methods. ``llm_line``: the LLM's sample line, whose ``dropped`` points a
    replayed stage no longer sees (it hands on the validated ones only)."""
    results = [(m, r) for m, r in zip(redrawn.methods, redrawn.results) if r.search is not None]
    order = sorted(results, key=lambda mr: (mr[0].name != "astar", mr[0].name != focus))
    scene = redrawn.item.scene
    panels = []
    for m, r in order[:MAX_PANELS]:
        dropped = [p for p, _why in (llm_line.get("dropped") or [] if llm_line else r.dropped)]
        if r.vlm_selected is not None:
            dropped += [p for p in r.llm_waypoints if p not in r.vlm_selected]
        inside = [
            (int(p[0]), int(p[1])) for p in dropped if 0 <= int(p[0]) < scene.width and 0 <= int(p[1]) < scene.height
        ]
        panels.append((m.name, r.search, list(dict.fromkeys(inside))))
    return panels


def _picture(redrawn, focus: Optional[str], llm_line: Optional[dict] = None) -> str:
    from PIL import Image

    from ..render import comparison_image, data_url

    item = redrawn.item
    img = comparison_image(item.scene, item.start, item.goal, _panels(redrawn, focus, llm_line), size=PANEL_PX)
    if img.width > MAX_PICTURE_WIDTH:
        height = max(1, round(img.height * MAX_PICTURE_WIDTH / img.width))
        img = img.resize((MAX_PICTURE_WIDTH, height), Image.Resampling.BOX)
    return data_url(img)


def _number(v, fmt: str = "") -> str:
    if isinstance(v, bool) or v is None or v == "":
        return "-" if v in (None, "") else str(v).lower()
    return format(v, fmt) if fmt and isinstance(v, (int, float)) else str(v)


def _query_html(n: int, qid: str, why: str, rows: Sequence[dict], ratios, lines, redrawn, focus) -> str:
    from .metrics import pct as _pct

    head = f'<section class="query" id="query-{n}"><h3>{_e(qid)}</h3><p class="why">{_e(why)}</p>'
    costed = any("cost" in r for r in rows)  # a run with a robot: the path's cost and least clearance
    table = [
        "<table><tr><th>method</th><th>found</th><th>valid</th><th>operations</th><th>storage</th>"
        "<th>length</th>"
        + ("<th>cost</th><th>least clearance</th>" if costed else "")
        + "<th>operation ratio</th><th>waypoints</th><th>fallbacks</th></tr>"
    ]
    for r in rows:
        ratio = ratios.get(r.get("method"), {}).get(qid)
        robot = (
            f"<td>{_e(_number(r.get('cost'), '.2f'))}</td><td>{_e(_number(r.get('clearance'), '.2f'))}</td>"
            if costed
            else ""
        )
        table.append(
            f"<tr><td>{_e(r.get('method'))}</td><td>{_number(r.get('found'))}</td><td>{_number(r.get('valid'))}</td>"
            f"<td>{_e(_number(r.get('operations')))}</td><td>{_e(_number(r.get('storage')))}</td>"
            f"<td>{_e(_number(r.get('length'), '.2f'))}</td>{robot}<td>{_pct(ratio)}</td>"
            f"<td>{_e(_number(r.get('waypoints')))}</td><td>{_e(r.get('fallbacks') or '-')}</td></tr>"
        )
    table.append("</table>")
    by_stage = {s.get("stage"): s for s in lines}
    if isinstance(redrawn, str):
        picture = f'<p class="note">No picture: {_e(redrawn)}</p>'
        guided = None
    else:
        src = _picture(redrawn, focus, by_stage.get("llm"))
        picture = f'<img alt="{_e(qid)}: each method\'s search" src="{src}">'
        guided = next((r for r in redrawn.results if r.vlm_selected is not None), None) or next(
            (r for m, r in zip(redrawn.methods, redrawn.results) if m.kind not in ("astar", "wastar")), None
        )
    stages = "".join(
        _stage_html(stage, by_stage.get(stage), guided)
        for stage in ("llm", "vlm")
        if stage in by_stage or (guided is not None and (stage == "llm" or guided.vlm_selected is not None))
    )
    return head + "".join(table) + picture + (f'<div class="stages">{stages}</div>' if stages else "") + "</section>"


# ------------------------------------------------------------------ the page


def _data_uri_png(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def report_html(
    markdown: str,
    rows: Sequence[dict],
    *,
    samples: Sequence[dict] = (),
    plots: Optional[Dict[str, bytes]] = None,
    run: Optional[dict] = None,
    title: str = "Benchmark",
) -> str:
    """The page: ``markdown`` (report.md's text) as HTML, the ``plots`` ({file
    name: PNG bytes}), and the per-query view of ``rows`` (the results stream's
    rows) with their ``samples`` lines, redrawn from ``run`` (run.json)."""
    from .metrics import per_query_ratios
    from .redraw import redraw
    from .samples import samples_by_qid

    results = [r for r in rows if not r.get("error")]
    methods = list(dict.fromkeys(r["method"] for r in results))
    focus = focus_method(methods)
    per_query = per_query_ratios(results) if results else {}
    ratios = {m: {key[1]: e["ops"] for key, e in by.items()} for m, by in per_query.items()}
    pictured, listed, left = select_queries(rows, ratios.get(focus, {}) if focus else {})
    rows_by_qid: Dict[str, List[dict]] = {}
    for r in rows:
        rows_by_qid.setdefault(r["qid"], []).append(r)
    lines = samples_by_qid(samples)
    drawn = redraw(run or {}, rows_by_qid, lines, [q for q, _ in pictured], drawn_methods(results, focus))

    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{STYLE}</style></head><body>",
        markdown_html(markdown),
    ]
    if plots:
        parts.append("<h2>Plots</h2>")
        for name, data in plots.items():
            img = f'<img alt="{_e(name)}" src="{_data_uri_png(data)}">'
            parts.append(f"<figure>{img}<figcaption>{_e(name)}</figcaption></figure>")
    parts.append("<h2>Queries</h2>")
    parts.append(
        "<p>"
        + _e(
            f"Ranked by the operation ratio of {focus or 'no method'} (method / A* x 100 per query). "
            f"Pictured: the {WORST} highest and the {BEST} lowest ratios, then queries with a fallback, a failed "
            f"model call or an error, {MAX_PICTURES} pictures at most; each method's explored cells (closed dark, "
            "open light), its path, the waypoints it kept (numbered stars) and those dropped (grey stars), from "
            "the search done again at report time with the run's settings and the replies in samples.jsonl."
        )
        + "</p>"
    )
    for n, (qid, why) in enumerate(pictured, 1):
        parts.append(_query_html(n, qid, why, rows_by_qid[qid], ratios, lines.get(qid, []), drawn[qid], focus))
    if listed:
        parts.append("<h3>Other queries with a fallback or an error</h3>")
        parts.append("<table><tr><th>query</th><th>why</th><th>operation ratio</th><th>fallbacks or error</th></tr>")
        from .metrics import pct as _pct

        for qid, why in listed:
            rs = rows_by_qid[qid]
            what = "; ".join(dict.fromkeys(str(r.get("error") or r.get("fallbacks") or "") for r in rs)).strip("; ")
            parts.append(
                f"<tr><td>{_e(qid)}</td><td>{_e(why)}</td><td>{_pct(ratios.get(focus, {}).get(qid) if focus else None)}"
                f"</td><td>{_e(what[:300] or '-')}</td></tr>"
            )
        parts.append("</table>")
        if left:
            parts.append(f'<p class="note">{left} more in results.csv.</p>')
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_html(
    out: Path, markdown: str, rows: Sequence[dict], *, samples: Sequence[dict] = (), plots: Sequence[str] = ()
) -> None:
    """OUT/report.html (atomically), with the plots read back from OUT and the
    run's settings from OUT/run.json (none: the page has no pictures)."""
    from ..errors import InputError
    from ..files import atomic_write_text, read_regular_file
    from .results import read_run

    try:
        run: Optional[dict] = read_run(out)
    except InputError:
        run = None
    images = {}
    for name in plots:
        data = read_regular_file(Path(out) / name, limit=PLOT_LIMIT, what="a plot")
        if data is not None:
            images[name] = data
    title = (run or {}).get("title") or "Benchmark"
    page = report_html(markdown, rows, samples=samples, plots=images, run=run, title=title)
    atomic_write_text(Path(out) / HTML_FILE, page)
