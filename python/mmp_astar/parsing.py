"""Turning model replies into waypoints, and checking those waypoints against the map.

Three steps of the MMP-A* model stages (paper, Sec. 3.3-3.4):

* :func:`parse_llm_waypoints` reads the LLM's coarse waypoints from its reply:
  the last ``[[x, y], ...]`` list after ``Generated Path:``; failing that the
  RePE ``Selected Point: [x, y]`` lines; failing that the last list of pairs
  anywhere in the reply. Lists of triples (a weak model echoing the barrier
  lists back) are never taken as waypoints.
* :func:`parse_vlm_selection` reads the VLM's JSON verdict
  ``{"selected_waypoints": [ids], "final_reasoning": "..."}`` and
  :func:`select_waypoints` applies it to the candidates.
* :func:`validate_waypoints` builds the *target list* ``[start, w_1, ..., goal]``
  the search uses: endpoint consistency and feasibility verification of
  Sec. 3.3, plus removal of consecutive duplicates.

Model output that cannot be used raises :class:`~mmp_astar.errors.ModelOutputError`;
the caller applies the failure policy (no usable LLM waypoints -> plain A*,
VLM failure -> keep all LLM waypoints).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional, Sequence, Tuple

import numpy as np

from .errors import InputError, ModelOutputError

Point = Tuple[int, int]

__all__ = [
    "Point",
    "ParsedWaypoints",
    "VLMSelection",
    "ValidatedTargets",
    "round_half_away",
    "parse_llm_waypoints",
    "parse_vlm_selection",
    "select_waypoints",
    "validate_waypoints",
]


# --------------------------------------------------------------------------- LLM


@dataclass(frozen=True)
class ParsedWaypoints:
    """Waypoints read from an LLM reply.

    ``source`` says which rule found them: ``"generated_path"`` (the list after
    the last usable ``Generated Path:``), ``"selected_points"`` (RePE lines) or
    ``"last_list"`` (the last list of pairs anywhere). ``rounded`` is True when
    some coordinate was a non-integer and was rounded to the nearest cell.
    """

    points: list
    source: str
    rounded: bool = False


def round_half_away(value: float) -> int:
    """Nearest integer, halves away from zero (2.5 -> 3, -2.5 -> -3).

    Used for float coordinates instead of Python's ``round`` (halves to even),
    so that 2.5 and 3.5 both move the same way.
    """
    return int(math.copysign(math.floor(abs(value) + 0.5), value))


_FENCE = re.compile(r"```[A-Za-z0-9_+-]*")
_MARKER = re.compile(r"generated[\s_*-]*path\s*\**\s*[:=]?", re.IGNORECASE)
_SELECTED = re.compile(r"selected[\s_*-]*point\s*\**\s*[:=]?", re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _normalise(text: str) -> str:
    # Code fences carry no meaning for us; parentheses are read as brackets so
    # "[(5, 5), (6, 7)]" and "((5,5),(6,7))" parse like "[[5, 5], [6, 7]]".
    text = _FENCE.sub(" ", text)
    return text.replace("(", "[").replace(")", "]")


def _parse_list(text: str, pos: int) -> tuple[Optional[list], int]:
    """Parse a nested list of numbers starting at ``text[pos] == '['``.

    Returns (value, end) or (None, pos) when the text there is not a clean
    list (an ellipsis, words, unbalanced brackets).
    """
    stack: list[list] = []
    i = pos
    n = len(text)
    while i < n:
        c = text[i]
        if c == "[":
            stack.append([])
            i += 1
        elif c == "]":
            if not stack:
                return None, pos
            done = stack.pop()
            if not stack:
                return done, i + 1
            stack[-1].append(done)
            i += 1
        elif c in ", \t\r\n":
            i += 1
        else:
            m = _NUMBER.match(text, i)
            if not m or not stack:
                return None, pos
            stack[-1].append(float(m.group()))
            i = m.end()
    return None, pos


def _is_pair(item: Any) -> bool:
    return isinstance(item, list) and len(item) == 2 and all(isinstance(v, float) for v in item)


def _pairs_at(text: str, pos: int) -> Optional[list]:
    """The list of (x, y) pairs that starts at the first '[' at or after ``pos``.

    Accepts ``[[x, y], ...]`` and a bare sequence ``[x, y], [x, y], ...``.
    Returns None for anything else, notably lists of triples.
    """
    start = text.find("[", pos)
    if start < 0:
        return None
    # Only look a short way past the marker: the list should follow it.
    if text[pos:start].strip(" \t\r\n*:=-") != "":
        return None
    value, end = _parse_list(text, start)
    if value is None:
        return None
    if value and all(_is_pair(item) for item in value):
        return value
    if _is_pair(value):
        # A bare sequence of pairs: keep reading ", [x, y]" after this one.
        pairs = [value]
        while True:
            m = re.compile(r"[\s,]*\[").match(text, end)
            if not m:
                break
            nxt, nend = _parse_list(text, m.end() - 1)
            if not _is_pair(nxt):
                break
            pairs.append(nxt)
            end = nend
        return pairs
    return None


def _to_cells(pairs: Iterable[Sequence[float]]) -> tuple[list, bool]:
    cells = []
    rounded = False
    for x, y in pairs:
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        cx, cy = round_half_away(x), round_half_away(y)
        rounded = rounded or cx != x or cy != y
        cells.append((cx, cy))
    return cells, rounded


def parse_llm_waypoints(text: str) -> ParsedWaypoints:
    """Read the waypoints of an LLM reply.

    Raises ModelOutputError when no list of (x, y) pairs can be found.
    """
    if not isinstance(text, str) or not text.strip():
        raise ModelOutputError("the LLM reply is empty")
    norm = _normalise(text)

    # 1. The last "Generated Path:" followed by a clean list of pairs. Earlier
    #    markers are tried when the last one is unusable (e.g. the model
    #    repeating the format line "[[x1, y1], [x2, y2], ...]").
    for m in reversed(list(_MARKER.finditer(norm))):
        pairs = _pairs_at(norm, m.end())
        if pairs:
            cells, rounded = _to_cells(pairs)
            if cells:
                return ParsedWaypoints(cells, "generated_path", rounded)

    # 2. RePE "Selected Point: [x, y]" lines, in order.
    selected = []
    for m in _SELECTED.finditer(norm):
        pairs = _pairs_at(norm, m.end())
        if pairs and len(pairs) == 1:
            selected.append(pairs[0])
    if selected:
        cells, rounded = _to_cells(selected)
        if cells:
            return ParsedWaypoints(cells, "selected_points", rounded)

    # 3. The last list of at least two pairs anywhere in the reply.
    for pos in reversed([i for i, c in enumerate(norm) if c == "["]):
        if pos > 0 and norm[pos - 1] == "[":
            continue  # inner bracket of a nested list; its outer one is tried too
        value, _ = _parse_list(norm, pos)
        if value and len(value) >= 2 and all(_is_pair(v) for v in value):
            cells, rounded = _to_cells(value)
            if cells:
                return ParsedWaypoints(cells, "last_list", rounded)

    raise ModelOutputError("no waypoint list [[x, y], ...] found in the LLM reply")


# --------------------------------------------------------------------------- VLM


@dataclass(frozen=True)
class VLMSelection:
    """The VLM's verdict: waypoint ids to keep (1-based, model's order, no duplicates).

    ``ignored`` lists the entries that were dropped (not an integer, outside
    1..N, or repeated); ``reasoning`` is the model's ``final_reasoning`` text.
    """

    ids: list
    reasoning: Optional[str] = None
    ignored: list = field(default_factory=list)


def _key_norm(key: str) -> str:
    return re.sub(r"[\s_-]+", "_", key.strip().lower())


def _json_objects(text: str) -> list:
    """Every JSON object that can be decoded starting at some '{' in ``text``."""
    decoder = json.JSONDecoder()
    found = []
    i = text.find("{")
    while i >= 0:
        try:
            obj, end = decoder.raw_decode(text, i)
        except (ValueError, RecursionError):  # RecursionError: "{"a": [[[[..." nested 100 000 deep
            i = text.find("{", i + 1)
            continue
        if isinstance(obj, dict):
            found.append(obj)
        i = text.find("{", end)
    return found


def _find_selection(obj: Any) -> Optional[tuple[Any, Any]]:
    if not isinstance(obj, dict):
        return None
    keys = {_key_norm(k): k for k in obj if isinstance(k, str)}
    if "selected_waypoints" in keys:
        reasoning = obj.get(keys["final_reasoning"]) if "final_reasoning" in keys else None
        return obj[keys["selected_waypoints"]], reasoning
    for value in obj.values():  # one level of nesting, e.g. {"result": {...}}
        if isinstance(value, dict):
            inner = _find_selection(value)
            if inner is not None:
                return inner
    return None


_LOOSE = re.compile(r"""["']?selected[\s_-]*waypoints["']?\s*:\s*\[([^\]]*)\]""", re.IGNORECASE)


def parse_vlm_selection(text: str, num_waypoints: int) -> VLMSelection:
    """Read the VLM's selected waypoint ids from its reply.

    Accepts a JSON object alone, in a code fence, or wrapped in prose; the keys
    ``selected_waypoints`` and ``selected-waypoints`` (any case). When no JSON
    object decodes (e.g. a truncated reply) the id list after the key is
    still read. Ids must be integers in 1..num_waypoints; others are ignored
    and reported. Raises ModelOutputError when no selection is present.
    """
    if num_waypoints < 0:
        raise InputError(f"num_waypoints must be >= 0, got {num_waypoints}")
    if not isinstance(text, str) or not text.strip():
        raise ModelOutputError("the VLM reply is empty")
    clean = _FENCE.sub(" ", text)

    raw_ids: Any = None
    reasoning: Any = None
    for obj in reversed(_json_objects(clean)):
        hit = _find_selection(obj)
        if hit is not None:
            raw_ids, reasoning = hit
            break
    else:
        m = None
        for m in _LOOSE.finditer(clean):
            pass
        if m is None:
            raise ModelOutputError("no selected_waypoints found in the VLM reply")
        raw_ids = [tok.strip() for tok in m.group(1).split(",") if tok.strip()]
        # At most 18 digits: int() refuses strings over 4300 digits with a
        # plain ValueError (found by tests/test_properties.py); longer ones
        # are kept as text and reported as ignored like any other non-id.
        raw_ids = [int(t) if re.fullmatch(r"[-+]?\d{1,18}", t) else t for t in raw_ids]

    if isinstance(raw_ids, int) and not isinstance(raw_ids, bool):
        raw_ids = [raw_ids]
    if not isinstance(raw_ids, list):
        raise ModelOutputError(
            f"selected_waypoints must be a list of integers, got {type(raw_ids).__name__}"
        )

    ids: list = []
    ignored: list = []
    for item in raw_ids:
        # bool is an int subclass; true/false are not ids.
        if isinstance(item, int) and not isinstance(item, bool) and 1 <= item <= num_waypoints:
            if item in ids:
                ignored.append(item)
            else:
                ids.append(item)
        else:
            ignored.append(item)
    return VLMSelection(ids, reasoning if isinstance(reasoning, str) else None, ignored)


def select_waypoints(candidates: Sequence[Point], selection: VLMSelection) -> list:
    """The candidate waypoints the VLM kept, in the order it gave their ids."""
    return [tuple(candidates[i - 1]) for i in selection.ids if 1 <= i <= len(candidates)]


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

    @property
    def usable(self) -> bool:
        """True when at least one waypoint survived (otherwise the caller runs plain A*)."""
        return bool(self.waypoints)


def _as_point(p: Any, what: str) -> Point:
    try:
        x, y = p
        if isinstance(x, bool) or isinstance(y, bool) or int(x) != x or int(y) != y:
            raise ValueError
        return int(x), int(y)
    except (TypeError, ValueError, OverflowError):  # OverflowError: int(inf)
        raise InputError(f"{what} must be an (x, y) pair of integers, got {p!r}") from None


def _nearest_free(occ: np.ndarray, p: Point, radius: int) -> Optional[Point]:
    """The free cell nearest to p (Euclidean) within Chebyshev radius, ties by smaller x then y."""
    h, w = occ.shape
    x, y = p
    x0, x1 = max(0, x - radius), min(w - 1, x + radius)
    y0, y1 = max(0, y - radius), min(h - 1, y + radius)
    if x0 > x1 or y0 > y1:
        return None
    best = None
    for cx in range(x0, x1 + 1):
        for cy in range(y0, y1 + 1):
            if not occ[cy, cx]:
                key = ((cx - x) ** 2 + (cy - y) ** 2, cx, cy)
                if best is None or key < best:
                    best = key
    return None if best is None else (best[1], best[2])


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
    occ = np.asarray(occupancy, dtype=bool)
    if occ.ndim != 2:
        raise InputError(f"occupancy must be a 2-D array, got shape {occ.shape}")
    if snap_radius < 0:
        raise InputError(f"snap_radius must be >= 0, got {snap_radius}")
    h, w = occ.shape
    s = _as_point(start, "start")
    g = _as_point(goal, "goal")
    for name, (x, y) in (("start", s), ("goal", g)):
        if not (0 <= x < w and 0 <= y < h):
            raise InputError(f"{name} ({x}, {y}) is outside the {w} x {h} map")
        if occ[y, x]:
            raise InputError(f"{name} ({x}, {y}) is on a blocked cell")

    pts = [_as_point(p, "waypoint") for p in points]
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
        cell = _nearest_free(occ, p, snap_radius) if snap_radius > 0 else None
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
