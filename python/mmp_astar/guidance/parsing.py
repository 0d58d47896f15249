"""Turning model replies into waypoints, and checking those waypoints against the map.

Three steps of the MMP-A* model stages (paper, Sec. 3.3-3.4):

* :func:`parse_llm_waypoints` reads the LLM's coarse waypoints from its reply.
  Candidates are the ``[[x, y], ...]`` lists after ``Generated Path:``, the
  RePE ``Selected Point: [x, y]`` lines and any other list of pairs; the last
  one that starts at the query's start or ends at its goal is taken (markers
  first), and a list cut off by the token limit keeps its complete points.
  Lists of triples (barrier lists), lists the prompt itself holds, paths
  between a worked example's start and goal and lists written under a worked
  example's heading (a small model echoing our few-shot prompt) are never
  taken; the refused ones are reported.
* :func:`parse_vlm_selection` (``selection.py``, re-exported here) reads the
  VLM's JSON verdict ``{"selected_waypoints": [ids], "final_reasoning": "..."}``
  (``guiding.guide_query`` applies the ids to the candidates).
* :func:`validate_waypoints` builds the *target list* ``[start, w_1, ..., goal]``
  the search uses: endpoint consistency and feasibility verification of
  Sec. 3.3, plus removal of consecutive duplicates.

Model output that cannot be used raises :class:`~mmp_astar.errors.ModelOutputError`;
the caller applies the failure policy (no usable LLM waypoints -> plain A*,
VLM failure -> keep all LLM waypoints).
"""

from __future__ import annotations

import bisect
import math
import re
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, Optional, Sequence, Tuple

import numpy as np

from ..errors import InputError, ModelOutputError
from ..search import as_point
from .replies import failure_kind_of_reply, template_marker  # noqa: F401  (re-exported)
from .selection import VLMSelection, parse_vlm_selection  # noqa: F401  (re-exported: the VLM's verdict)

Point = Tuple[int, int]

__all__ = [
    "Point",
    "ParsedWaypoints",
    "VLMSelection",
    "ValidatedTargets",
    "round_half_away",
    "parse_llm_waypoints",
    "parse_vlm_selection",
    "failure_kind_of_reply",
    "template_marker",
    "validate_waypoints",
]


# --------------------------------------------------------------------------- LLM


@dataclass(frozen=True)
class ParsedWaypoints:
    """Waypoints read from an LLM reply.

    ``source`` says which rule found them: ``"generated_path"`` (a list after
    ``Generated Path:``), ``"selected_points"`` (RePE lines) or
    ``"last_list"`` (a list of pairs anywhere). ``rounded`` is True when
    some coordinate was a non-integer and was rounded to the nearest cell.
    ``truncated`` is True when the list was cut off (the reply ends inside
    it) and only its complete points were kept. ``rejected`` holds
    ``(points, reason)`` for each candidate list in the reply that was not
    taken for a reason worth reporting (an echo of the prompt, another
    query's path, a path that does not touch this query's start or goal).
    ``rejected_lists``: beside each refused list, its number among the
    reply's lists (1 = the first in the reply); ``taken_list``: the number
    of the list taken.
    """

    points: list
    source: str
    rounded: bool = False
    truncated: bool = False
    rejected: list = field(default_factory=list)
    rejected_lists: list = field(default_factory=list)
    taken_list: Optional[int] = None


def round_half_away(value: float) -> int:
    """Nearest integer, halves away from zero (2.5 -> 3, -2.5 -> -3).

    Used for float coordinates instead of Python's ``round`` (halves to even),
    so that 2.5 and 3.5 both move the same way.
    """
    return int(math.copysign(math.floor(abs(value) + 0.5), value))


_FENCE = re.compile(r"```[A-Za-z0-9_+-]*")
_MARKER = re.compile(r"generated[\s_*-]*path\s*\**\s*[:=]?", re.IGNORECASE)
_SELECTED = re.compile(r"selected[\s_*-]*point\s*\**\s*[:=]?", re.IGNORECASE)
# Where one worked example (or a fresh attempt) begins: RePE's Selected Point
# lines are grouped by these, so an echoed demonstration's points are not
# joined to the answer's.
_SECTION = re.compile(r"start[\s_*-]*point\s*\**\s*[:=]|first\s+iteration", re.IGNORECASE)
# The query heading of a worked example: "Start Point: [x, y]" then "Goal Point: [x, y]",
# in whatever words a model writes it ("**Start:** (7, 7)", "start position is [7, 7]",
# "End point = [10, 10]", JSON keys). A name followed by ":" or "=" is a heading even
# with no point after it; one followed by nothing but a verb is a heading only when
# a point follows at once, so prose ("from the start point to the goal") is none.
_HEAD_NOUN = r"(?:[\s_*-]*(?:point|position|cell|node|location|coordinates?))?"
_HEAD_TAIL = r"""["']?\s*\**\s*(?:[:=]|(?:is|at|-)?\s*\**\s*(?=\[))"""
_START_HEAD = re.compile(r"\b(?:start(?:ing)?|source|origin)" + _HEAD_NOUN + _HEAD_TAIL, re.IGNORECASE)
_GOAL_HEAD = re.compile(r"\b(?:goal|end(?:ing)?|target|destination|finish)" + _HEAD_NOUN + _HEAD_TAIL, re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_MORE_PAIRS = re.compile(r"[\s,]*\[")
_LIST_LEAD = re.compile(r"[ \t\r\n*:=-]*\[")  # what may stand between a marker and its list


def _normalise(text: str) -> str:
    # Code fences carry no meaning for us; parentheses are read as brackets so
    # "[(5, 5), (6, 7)]" and "((5,5),(6,7))" parse like "[[5, 5], [6, 7]]".
    text = _FENCE.sub(" ", text)
    return text.replace("(", "[").replace(")", "]")


def _parse_list(text: str, pos: int) -> tuple[Optional[list], int, bool]:
    """Parse a nested list of numbers starting at ``text[pos] == '['``.

    Returns ``(value, end, cut)``. ``(None, pos, False)`` when the text there
    is not a clean list (an ellipsis, words, unbalanced brackets). When the
    text ends inside the list (a reply cut at the token limit), ``cut`` is
    True and ``value`` holds the outer list's *complete* items only: a pair
    still open at the end, like ``[25, 2``, may be missing digits.
    """
    assert text.startswith("[", pos)  # every caller starts at a "["
    stack: list[list] = []
    i = pos
    n = len(text)
    while i < n:  # the stack holds the open lists; it is never empty inside the loop
        c = text[i]
        if c == "[":
            stack.append([])
            i += 1
        elif c == "]":
            done = stack.pop()
            if not stack:
                return done, i + 1, False
            stack[-1].append(done)
            i += 1
        elif c in ", \t\r\n":
            i += 1
        else:
            m = _NUMBER.match(text, i)
            if not m:
                return None, pos, False
            stack[-1].append(float(m.group()))
            i = m.end()
    return [v for v in stack[0] if isinstance(v, list)], n, True


def _is_pair(item: Any) -> bool:
    return isinstance(item, list) and len(item) == 2 and all(isinstance(v, float) for v in item)


def _pairs_at(text: str, pos: int) -> Optional[tuple[list, int, int, bool]]:
    """The list of (x, y) pairs that starts at the first '[' at or after ``pos``.

    Accepts ``[[x, y], ...]`` and a bare sequence ``[x, y], [x, y], ...``,
    also cut off at the end of the text. Returns ``(pairs, start, end, cut)``,
    or None for anything else, notably lists of triples.
    """
    # Only look a short way past the marker: the list should follow it.
    lead = _LIST_LEAD.match(text, pos)
    if lead is None:
        return None
    start = lead.end() - 1
    value, end, cut = _parse_list(text, start)
    if value is None:
        return None
    if value and all(_is_pair(item) for item in value):
        return value, start, end, cut
    if _is_pair(value) and not cut:
        # A bare sequence of pairs: keep reading ", [x, y]" after this one.
        pairs = [value]
        while True:
            m = _MORE_PAIRS.match(text, end)
            if not m:
                break
            nxt, nend, ncut = _parse_list(text, m.end() - 1)
            if ncut:
                cut = True  # the reply ends inside the next pair
                end = len(text)
                break
            if nxt is None or not _is_pair(nxt):
                break
            pairs.append(nxt)
            end = nend
        return pairs, start, end, cut
    return None


def _to_cells(pairs: Iterable[Sequence[float]]) -> tuple[list, bool]:
    """(cells, whether any coordinate was rounded); pairs with inf or nan are left out."""
    finite = [(x, y) for x, y in pairs if math.isfinite(x) and math.isfinite(y)]
    cells = [(round_half_away(x), round_half_away(y)) for x, y in finite]
    return cells, any(c != p for c, p in zip(cells, finite))


@dataclass
class _Candidate:
    points: list
    source: str
    pos: int
    rounded: bool
    cut: bool


# Rule order when nothing else decides: a marked path beats RePE lines beats a bare list.
_RULE_RANK = {"last_list": 0, "selected_points": 1, "generated_path": 2}


def _candidates(norm: str) -> list:
    """Every list of (x, y) pairs in the (normalised) reply that could be the answer, in reply order."""
    found = []
    spans = []
    # 1. Each "Generated Path:" followed by a (possibly cut off) list of pairs.
    for m in _MARKER.finditer(norm):
        at = _pairs_at(norm, m.end())
        if at is not None:
            pairs, start, end, cut = at
            cells, rounded = _to_cells(pairs)
            spans.append((start, end))
            if cells:
                found.append(_Candidate(cells, "generated_path", start, rounded, cut))

    # 2. RePE "Selected Point: [x, y]" lines, one group per worked example or attempt.
    cuts = [m.start() for m in _SECTION.finditer(norm)]
    groups: dict = {}
    for m in _SELECTED.finditer(norm):
        at = _pairs_at(norm, m.end())
        if at is None:
            continue
        pairs, start, _, cut = at
        if len(pairs) == 1 and not cut:  # one complete pair
            section = bisect.bisect_left(cuts, m.start())
            groups.setdefault(section, []).append((pairs[0], start))
    for items in groups.values():
        cells, rounded = _to_cells([p for p, _ in items])
        if cells:
            found.append(_Candidate(cells, "selected_points", items[-1][1], rounded, False))

    # 3. Lists of at least two pairs anywhere else (left to right; a clean
    #    list of another shape, such as barrier triples, is skipped whole).
    i = norm.find("[")
    k = 0  # spans are in reply order and do not overlap; the scan only moves right
    while i >= 0:
        while k < len(spans) and spans[k][1] <= i:
            k += 1
        if k < len(spans) and spans[k][0] <= i:
            i = norm.find("[", spans[k][1])
            continue
        value, end, cut = _parse_list(norm, i)
        if value is not None and len(value) >= 2 and all(_is_pair(v) for v in value):
            cells, rounded = _to_cells(value)
            if len(cells) >= 2:
                found.append(_Candidate(cells, "last_list", i, rounded, cut))
        if cut:
            break  # everything after i lies inside this unclosed list
        i = norm.find("[", end if value is not None else i + 1)
    found.sort(key=lambda c: c.pos)
    return found


def _headings(norm: str) -> list:
    """``(position, start, goal)`` of each "Start Point: ... Goal Point: ..." heading in the reply.

    ``start``/``goal`` are cells or None where the heading gives no point.
    A reply that echoes the prompt repeats the worked examples under their
    own headings; what follows such a heading answers that example.
    """
    out = []
    starts = list(_START_HEAD.finditer(norm))
    for k, m in enumerate(starts):
        nxt = starts[k + 1].start() if k + 1 < len(starts) else len(norm)
        g_m = _GOAL_HEAD.search(norm, m.end(), nxt)
        out.append((m.start(), _point_at(norm, m.end()), _point_at(norm, g_m.end()) if g_m else None))
    return out


def _point_at(norm: str, pos: int) -> Optional[tuple]:
    """The one (x, y) cell a heading gives at ``pos``, or None (no list, several pairs, inf/nan)."""
    at = _pairs_at(norm, pos)
    cells = _to_cells(at[0])[0] if at is not None and len(at[0]) == 1 else []
    return cells[0] if cells else None


def _as_cells(points: Iterable[Sequence[Any]]) -> list:
    return [tuple(int(v) for v in p) for p in points]


def _prompt_echo(cand: _Candidate, prompt_lists: Sequence[tuple]) -> Optional[str]:
    """Which list of the prompt the candidate repeats (a cut-off echo: a prefix of it), or None."""
    for name, points in prompt_lists:
        if cand.points == points or (cand.cut and cand.points == points[: len(cand.points)]):
            return f"echo of the prompt ({name}{', cut off' if cand.cut else ''})"
    return None


def _describe(points: list, reason: str) -> str:
    shown = ", ".join(f"[{x}, {y}]" for x, y in points[:6]) + (", ..." if len(points) > 6 else "")
    return f"[{shown}] ({reason})"


def parse_llm_waypoints(
    text: str,
    *,
    start: Optional[Sequence[int]] = None,
    goal: Optional[Sequence[int]] = None,
    prompt_lists: Iterable[tuple] = (),
    other_queries: Iterable[tuple] = (),
    finish_reason: Optional[str] = None,
) -> ParsedWaypoints:
    """Read the waypoints of an LLM reply.

    Every list of (x, y) pairs in the reply is a candidate: after
    ``Generated Path:``, a group of RePE ``Selected Point:`` lines, or a
    bare list of at least two pairs. A list cut off by the end of the reply
    counts with its complete points. Candidates are refused when they
    repeat a list the prompt itself holds (``prompt_lists``: ``(name,
    points)``, e.g. a demonstration's path or the barrier lists; a cut-off
    one when it is a prefix of such a list), when their two ends are
    another query's start and goal (``other_queries``: ``(name, start,
    goal)``, e.g. the demonstrations), unless those are this query's, and
    when they stand under a ``Start Point: ... Goal Point: ...`` heading
    that names another query's start or goal and neither of this query's
    (a small model re-writing a worked example with changed numbers).

    Of the rest, the one taken is the last one that starts at ``start`` or
    ends at ``goal``; failing that, the last of any. Between rules, a
    ``Generated Path:`` list beats Selected Point lines beats a bare list,
    and a complete list beats a cut-off one.

    ``finish_reason`` (the endpoint's, e.g. ``"length"``) only makes the
    error message say the reply was cut. Raises ModelOutputError when no
    candidate is left; its message names the first refused lists and its
    ``rejected`` attribute holds them all.
    """
    if not isinstance(text, str) or not text.strip():
        empty = ModelOutputError("the LLM reply is empty")
        empty.kind = failure_kind_of_reply("", finish_reason)
        raise empty
    s = tuple(int(v) for v in start) if start is not None else None
    g = tuple(int(v) for v in goal) if goal is not None else None
    lists = [(str(name), _as_cells(points)) for name, points in prompt_lists]
    # A prompt list that runs from this query's start to its goal (the query
    # is one of the demonstrations) may well be the right answer.
    lists = [(name, points) for name, points in lists if points and (points[0], points[-1]) != (s, g)]
    ends: Dict[Tuple[Tuple[int, ...], Tuple[int, ...]], str] = {}  # (start, goal) -> name
    for name, qs, qg in other_queries:
        key = (tuple(int(v) for v in qs), tuple(int(v) for v in qg))
        if key != (s, g):  # a demonstration with this very query's ends is no other query
            ends.setdefault(key, str(name))

    def other_heading(heading: Optional[tuple], cand: _Candidate) -> Optional[str]:
        """Why a heading makes the candidate under it another problem's, or None.

        A heading names a query by its start or its goal. One that names this
        query's start or goal is this query's; one that names a known other
        query's (a demonstration) is that query's; and, when this query's ends
        are known, one that names neither is a problem the model made up (a
        worked example of its own). A list from this query's start to its goal
        answers this query whatever heading stands above it."""
        if heading is None or heading == (None, None):
            return None
        if (s is not None and heading[0] == s) or (g is not None and heading[1] == g):
            return None
        if s is not None and g is not None and (cand.points[0], cand.points[-1]) == (s, g):
            return None
        for (qs, qg), name in ends.items():
            if heading[0] == qs or heading[1] == qg:
                return f"written under the Start Point / Goal Point of {name}, not this query's"
        if s is None or g is None:
            return None
        named = " / ".join(
            f"{word} [{p[0]}, {p[1]}]" for word, p in (("Start Point", heading[0]), ("Goal Point", heading[1])) if p
        )
        return f"written under {named}, not this query's (a problem the reply made up)"

    norm = _normalise(text)
    headings = _headings(norm)
    heading_at = [where for where, _, _ in headings]
    refused: list = []  # (position in the reply, points, reason)
    kept: list = []
    candidates = _candidates(norm)
    number = {pos: i for i, pos in enumerate(sorted({c.pos for c in candidates}), 1)}  # list number by position
    for cand in candidates:
        reason = _prompt_echo(cand, lists)
        if reason is None and (cand.points[0], cand.points[-1]) in ends:
            reason = f"runs between the start and goal of {ends[(cand.points[0], cand.points[-1])]}, not this query's"
        if reason is None:
            k = bisect.bisect_right(heading_at, cand.pos)  # the heading the candidate stands under
            reason = other_heading(headings[k - 1][1:] if k else None, cand)
        if reason is None:
            kept.append(cand)
        else:
            refused.append((cand.pos, cand.points, reason))

    def touches(c: _Candidate) -> bool:
        return (s is not None and c.points[0] == s) or (g is not None and c.points[-1] == g)

    best = max(kept, key=lambda c: (touches(c), _RULE_RANK[c.source], not c.cut, c.pos), default=None)
    if best is not None and touches(best):
        refused += [
            (c.pos, c.points, "starts not at this query's start and ends not at its goal")
            for c in kept
            if not touches(c)
        ]
    refused.sort(key=lambda r: r[0])  # positions are distinct
    rejected = [(points, reason) for _, points, reason in refused]
    rejected_lists = [number[pos] for pos, _, _ in refused]

    if best is None:
        msg = "no waypoint list [[x, y], ...] found in the LLM reply"
        if rejected:
            shown = "; ".join(_describe(p, why) for p, why in rejected[:3])
            more = f"; and {len(rejected) - 3} more" if len(rejected) > 3 else ""
            msg = f"no usable waypoint list in the LLM reply: refused {shown}{more}"
        if finish_reason == "length":
            msg += " (the reply was cut at the token limit)"
        err = ModelOutputError(msg)
        err.rejected = rejected  # the whole list; the message shows the first few
        err.rejected_lists = rejected_lists
        err.kind = failure_kind_of_reply(text, finish_reason, refused_lists=bool(rejected))
        raise err
    return ParsedWaypoints(best.points, best.source, best.rounded, best.cut, rejected, rejected_lists, number[best.pos])


# --------------------------------------------------------------------- validation


@dataclass(frozen=True)
class ValidatedTargets:
    """The target list for the search and what validation changed.

    ``targets`` is ``[start, w_1, ..., w_n, goal]``; ``waypoints`` the inner
    part. ``dropped`` holds ``(point, reason)`` with reason ``"outside"``,
    ``"blocked"`` or ``"endpoint"`` (a copy of start or goal inside the
    list); ``snapped`` holds ``(original, cell)``; ``added_start`` /
    ``added_goal`` say whether the endpoints had to be added.
    """

    targets: list
    waypoints: list
    dropped: list = field(default_factory=list)
    snapped: list = field(default_factory=list)
    added_start: bool = False
    added_goal: bool = False


def _nearest_free(occ: np.ndarray, p: Point, radius: int) -> Optional[Point]:
    """The free cell nearest to p (Euclidean) within Chebyshev radius, ties by smaller x then y."""
    h, w = occ.shape
    x, y = p
    free = [
        ((cx - x) ** 2 + (cy - y) ** 2, cx, cy)
        for cx in range(max(0, x - radius), min(w - 1, x + radius) + 1)
        for cy in range(max(0, y - radius), min(h - 1, y + radius) + 1)
        if not occ[cy, cx]
    ]
    if not free:
        return None
    _, cx, cy = min(free)
    return cx, cy


def validate_waypoints(
    points: Iterable[Any],
    occupancy: np.ndarray,
    start: Any,
    goal: Any,
    *,
    snap_radius: int = 0,
) -> ValidatedTargets:
    """Build the target list ``[start, waypoints..., goal]`` from model waypoints.

    ``occupancy`` is a bool array indexed [y, x], True = blocked. Waypoints
    outside the map or on blocked cells are dropped, or, when
    ``snap_radius > 0``, moved to the nearest free cell within that
    Chebyshev radius (default 0: the paper drops them). Start and goal are
    put at the ends when missing and removed from the inside; consecutive
    duplicates are removed. Raises InputError when start or goal is outside
    the map or blocked.
    """
    occ = np.asarray(occupancy, dtype=bool)  # pragma: no mutate (any dtype reads alike: only truth is used)
    if occ.ndim != 2:
        raise InputError(f"occupancy must be a 2-D array, got shape {occ.shape}")
    if snap_radius < 0:
        raise InputError(f"snap_radius must be >= 0, got {snap_radius}")
    h, w = occ.shape
    s = as_point(start, "start")
    g = as_point(goal, "goal")
    for name, (x, y) in (("start", s), ("goal", g)):
        if not (0 <= x < w and 0 <= y < h):
            raise InputError(f"{name} ({x}, {y}) is outside the {w} x {h} map")
        if occ[y, x]:
            raise InputError(f"{name} ({x}, {y}) is on a blocked cell")

    pts = [as_point(p, "waypoint") for p in points]
    added_start = not pts or pts[0] != s
    added_goal = not pts or pts[-1] != g
    inner = pts[(0 if added_start else 1) : (len(pts) if added_goal else len(pts) - 1)]

    dropped: list = []
    snapped: list = []
    kept: list = []
    for p in inner:
        x, y = p
        if p == s or p == g:
            dropped.append((p, "endpoint"))
            continue
        inside = 0 <= x < w and 0 <= y < h
        if inside and not occ[y, x]:
            kept.append(p)
            continue
        cell = _nearest_free(occ, p, snap_radius)  # radius 0: the cell itself, which is not free
        if cell is None or cell == s or cell == g:
            dropped.append((p, "blocked" if inside else "outside"))
        else:
            snapped.append((p, cell))
            kept.append(cell)

    targets = [s]
    for p in kept + [g]:
        if p != targets[-1]:
            targets.append(p)
    return ValidatedTargets(targets, targets[1:-1], dropped, snapped, added_start, added_goal)
