"""Prompt rendering for the LLM and VLM stages (paper, appendix).

The templates are text files (Python ``str.format``): ``llm_standard.txt``
(5-shot), ``llm_cot.txt`` (3-shot chain of thought), ``llm_repe.txt`` (3-shot
recursive path evaluation) and ``vlm_filter.txt`` (waypoint filtering from two
images). They are looked up in a ``prompts`` folder beside this module (the
installed wheel) and then in the repository's top-level ``prompts/``.

LLM placeholders: ``{start}``, ``{goal}``, ``{horizontal_barriers}``,
``{vertical_barriers}``, ``{size_line}`` (empty unless the map size is asked
for; the reference prompts never state it), ``{width}``, ``{height}``. VLM
placeholders: ``{num_waypoints}``, ``{goal_id}``.

The barrier text is built by :func:`barrier_text` from a scene:

* barrier-format maps: their ``[y, x_start, x_end]`` / ``[x, y_start, y_end]``
  lists, plus each irregular obstacle's skeleton (one horizontal and one
  vertical segment through its centroid: constant tokens per obstacle);
* occupancy-only maps (images, ``.map`` files, arrays): axis-aligned runs of
  blocked cells extracted from the grid (:func:`extract_runs`).

With a token budget, runs are merged (parallel neighbours with the same span
become one) and then the shortest are dropped until the text fits; the result
says what was merged and dropped.
"""

from __future__ import annotations

import json
import re
import string
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterable, Optional, Sequence, Set

import numpy as np

from ..errors import InputError, TemplateError

__all__ = [
    "LLM_VARIANTS",
    "prompts_dir",
    "load_template",
    "BarrierText",
    "barrier_text",
    "extract_runs",
    "estimate_tokens",
    "format_point",
    "format_barriers",
    "Demonstration",
    "demonstrations",
    "LLMPrompt",
    "render_llm_prompt",
    "render_vlm_prompt",
]

#: Prompt variant -> template file.
LLM_VARIANTS = {"standard": "llm_standard.txt", "cot": "llm_cot.txt", "repe": "llm_repe.txt"}
VLM_TEMPLATE = "vlm_filter.txt"

_LLM_FIELDS = {"start", "goal", "horizontal_barriers", "vertical_barriers", "size_line", "width", "height"}
_VLM_FIELDS = {"num_waypoints", "goal_id"}


def prompts_dir() -> Path:
    """The folder holding the templates: beside the module when installed, else the repo's ``prompts/``."""
    package = Path(__file__).resolve().parents[1]  # mmp_astar/ (the wheel installs prompts/ there)
    installed, repo = package / "prompts", package.parents[1] / "prompts"
    for candidate in (installed, repo):
        if (candidate / LLM_VARIANTS["standard"]).is_file():
            return candidate
    raise TemplateError(f"prompt templates not found (looked in {installed} and {repo}); reinstall the package")


def _template_fields(text: str) -> set:
    try:
        return {name for _, name, _, _ in string.Formatter().parse(text) if name is not None}
    except ValueError as exc:
        raise TemplateError(f"malformed template: {exc}") from None


def load_template(name: str) -> str:
    """The text of a template: ``"standard"``, ``"cot"``, ``"repe"`` or ``"vlm"``."""
    if name == "vlm":
        filename, allowed = VLM_TEMPLATE, _VLM_FIELDS
    elif name in LLM_VARIANTS:
        filename, allowed = LLM_VARIANTS[name], _LLM_FIELDS
    else:
        raise InputError(f"unknown prompt variant {name!r}: choose {', '.join(LLM_VARIANTS)}")
    path = prompts_dir() / filename
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TemplateError(f"cannot read prompt template {path}: {exc}") from None
    unknown = _template_fields(text) - allowed
    if unknown:
        raise TemplateError(f"template {path} has unknown placeholders {sorted(unknown)}")
    return text


# ----------------------------------------------------------------- barrier text


def format_point(p: Sequence[int]) -> str:
    """``[x, y]`` as the prompts write points."""
    return f"[{int(p[0])}, {int(p[1])}]"


def format_barriers(barriers: Iterable[Sequence[int]]) -> str:
    """``[[a, b, c], ...]`` as the prompts write barrier lists."""
    return json.dumps([[int(v) for v in b] for b in barriers], separators=(", ", ": "))


_TOKEN = re.compile(r"\d{1,3}|[^\s\d]")


def estimate_tokens(text: str) -> int:
    """A tokenizer-free estimate: one token per group of up to 3 digits and per other symbol.

    Barrier text is mostly numbers and punctuation, where common BPE
    tokenizers behave about like this; the estimate errs on the high side.
    """
    return len(_TOKEN.findall(text))


@dataclass(frozen=True)
class BarrierText:
    """The barrier lists given to the LLM and what it took to make them.

    ``horizontal`` holds ``[y, x_start, x_end]``, ``vertical`` ``[x, y_start, y_end]``
    (inclusive ends). ``source`` is ``"barriers"`` or ``"occupancy"``.
    ``merged`` lists ``(kept_run, [absorbed runs])``; ``dropped`` the runs
    left out to meet the budget; ``uncovered_cells`` counts blocked cells
    (border excluded) that no listed run covers; ``notes`` says it in words.
    """

    horizontal: list
    vertical: list
    source: str
    tokens: int
    merged: list = field(default_factory=list)
    dropped: list = field(default_factory=list)
    uncovered_cells: int = 0
    notes: list = field(default_factory=list)

    @property
    def horizontal_text(self) -> str:
        return format_barriers(self.horizontal)

    @property
    def vertical_text(self) -> str:
        return format_barriers(self.vertical)

    @property
    def lossy(self) -> bool:
        return bool(self.merged or self.dropped)


def _runs_1d(line: np.ndarray) -> list:
    """Inclusive (start, end) of each run of True values in a 1-D bool array."""
    padded = np.concatenate(([False], line, [False])).astype(np.int8)
    d = np.diff(padded)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def extract_runs(occupancy: np.ndarray, *, include_border: bool = False) -> tuple:
    """Cover the blocked cells of a grid with axis-aligned runs.

    Returns ``(horizontal, vertical)`` as ``[y, x_start, x_end]`` and
    ``[x, y_start, y_end]`` lists. Every maximal horizontal and vertical run
    is a candidate; a greedy set cover keeps the longest runs first and skips
    a run whose cells are all covered already, so a thick wall is listed
    along its long side. A single blocked cell becomes a horizontal run of
    length 1. Unless ``include_border``, cells on the outermost rows and
    columns are left out (the barrier formats never list the border).
    """
    occ = np.asarray(occupancy, dtype=bool)
    if occ.ndim != 2:
        raise InputError(f"occupancy must be a 2-D array, got shape {occ.shape}")
    h, w = occ.shape
    work = occ.copy()
    if not include_border and h > 0 and w > 0:
        work[0, :] = work[-1, :] = False
        work[:, 0] = work[:, -1] = False

    candidates = []  # (length, orientation order, line, a, b); "h" before "v" on ties
    for y in range(h):
        for a, b in _runs_1d(work[y, :]):
            candidates.append((b - a + 1, 0, y, a, b))
    for x in range(w):
        for a, b in _runs_1d(work[:, x]):
            if b > a:  # a single cell is already a horizontal candidate
                candidates.append((b - a + 1, 1, x, a, b))
    candidates.sort(key=lambda c: (-c[0], c[1], c[2], c[3]))

    covered = np.zeros_like(work)
    horizontal, vertical = [], []
    for _, orient, line, a, b in candidates:
        cells = covered[line, a : b + 1] if orient == 0 else covered[a : b + 1, line]
        if cells.all():
            continue
        if orient == 0:
            covered[line, a : b + 1] = True
            horizontal.append([line, a, b])
        else:
            covered[a : b + 1, line] = True
            vertical.append([line, a, b])
    horizontal.sort()
    vertical.sort()
    return horizontal, vertical


def _text_tokens(horizontal: list, vertical: list) -> int:
    return estimate_tokens(format_barriers(horizontal)) + estimate_tokens(format_barriers(vertical))


def _merge_parallel(runs: list) -> tuple:
    """Merge bands of runs on consecutive lines with the same span into one run on the band's middle line."""
    by_span: dict = {}
    for line, a, b in runs:
        by_span.setdefault((a, b), []).append(line)
    out, merged = [], []
    for (a, b), lines in by_span.items():
        lines.sort()
        band = [lines[0]]
        for ln in lines[1:] + [None]:
            if ln is not None and ln == band[-1] + 1:
                band.append(ln)
                continue
            mid = band[(len(band) - 1) // 2]
            out.append([mid, a, b])
            if len(band) > 1:
                merged.append(([mid, a, b], [[line, a, b] for line in band if line != mid]))
            if ln is not None:
                band = [ln]
    out.sort()
    return out, merged


def _covered_count(shape: tuple, horizontal: list, vertical: list, blocked: np.ndarray) -> int:
    cov = np.zeros(shape, dtype=bool)
    h, w = shape
    for y, a, b in horizontal:
        if 0 <= y < h:
            cov[y, max(a, 0) : min(b, w - 1) + 1] = True
    for x, a, b in vertical:
        if 0 <= x < w:
            cov[max(a, 0) : min(b, h - 1) + 1, x] = True
    return int((blocked & ~cov).sum())


def barrier_text(scene: Any, *, token_budget: Optional[int] = None, include_border: bool = False) -> BarrierText:
    """The barrier lists of a scene for the LLM prompt.

    ``scene`` needs ``occupancy`` ([y, x] bool), ``horizontal_barriers``,
    ``vertical_barriers``, ``irregular_obstacles`` (objects with
    ``skeleton_horizontal``/``skeleton_vertical``) and ``barrier_source``
    (``"barriers"`` or ``"occupancy"``). ``token_budget`` bounds
    :func:`estimate_tokens` of the two lists together (None: no bound).
    """
    occ = np.asarray(scene.occupancy, dtype=bool)
    source = getattr(scene, "barrier_source", "barriers")
    notes: list = []
    if source == "occupancy":
        horizontal, vertical = extract_runs(occ, include_border=include_border)
        notes.append(
            f"barriers extracted from the occupancy grid as {len(horizontal)} horizontal "
            f"and {len(vertical)} vertical runs"
        )
    elif source == "barriers":
        horizontal = [[int(v) for v in b] for b in (scene.horizontal_barriers or [])]
        vertical = [[int(v) for v in b] for b in (scene.vertical_barriers or [])]
    else:
        raise InputError(f"scene.barrier_source must be 'barriers' or 'occupancy', got {source!r}")

    skeletons = 0
    for ob in getattr(scene, "irregular_obstacles", None) or []:
        horizontal.append([int(v) for v in ob.skeleton_horizontal])
        vertical.append([int(v) for v in ob.skeleton_vertical])
        skeletons += 1
    if skeletons:
        notes.append(f"{skeletons} irregular obstacle(s) given by their skeleton segments")

    merged: list = []
    dropped: list = []
    if token_budget is not None:
        if token_budget < 0:
            raise InputError(f"token_budget must be >= 0, got {token_budget}")
        if _text_tokens(horizontal, vertical) > token_budget:
            horizontal, mh = _merge_parallel(horizontal)
            vertical, mv = _merge_parallel(vertical)
            merged = [("horizontal", k, a) for k, a in mh] + [("vertical", k, a) for k, a in mv]
        if _text_tokens(horizontal, vertical) > token_budget:
            # Drop the shortest runs first (ties: the later one in the list).
            pool = [(b[2] - b[1], 0, i) for i, b in enumerate(horizontal)]
            pool += [(b[2] - b[1], 1, i) for i, b in enumerate(vertical)]
            pool.sort(key=lambda t: (t[0], -t[1], -t[2]))
            gone: Dict[int, Set[int]] = {0: set(), 1: set()}
            tokens = _text_tokens(horizontal, vertical)
            for _, orient, i in pool:
                if tokens <= token_budget:
                    break
                run = (horizontal if orient == 0 else vertical)[i]
                tokens -= estimate_tokens(format_barriers([run])) - 1  # "[" "]" of the outer list stay
                gone[orient].add(i)
                dropped.append(("horizontal" if orient == 0 else "vertical", run))
            horizontal = [b for i, b in enumerate(horizontal) if i not in gone[0]]
            vertical = [b for i, b in enumerate(vertical) if i not in gone[1]]
            # The running count is off by a comma at most; settle it exactly.
            while _text_tokens(horizontal, vertical) > token_budget and (horizontal or vertical):
                pick = min(
                    [(b[2] - b[1], 0, b) for b in horizontal] + [(b[2] - b[1], 1, b) for b in vertical],
                    key=lambda t: (t[0], -t[1]),
                )
                (horizontal if pick[1] == 0 else vertical).remove(pick[2])
                dropped.append(("horizontal" if pick[1] == 0 else "vertical", pick[2]))
        if merged:
            notes.append(
                f"{sum(len(a) for _, _, a in merged)} run(s) merged into parallel neighbours to meet the token budget"
            )
        if dropped:
            notes.append(f"{len(dropped)} shortest run(s) dropped to meet the token budget of {token_budget}")

    blocked = occ.copy()
    if blocked.size and not include_border:
        blocked[0, :] = blocked[-1, :] = False
        blocked[:, 0] = blocked[:, -1] = False
    uncovered = _covered_count(occ.shape, horizontal, vertical, blocked) if blocked.size else 0
    if uncovered and (source == "occupancy" or merged or dropped):
        notes.append(f"{uncovered} blocked cell(s) are not described by any listed run")
    return BarrierText(
        horizontal, vertical, source, _text_tokens(horizontal, vertical), merged, dropped, uncovered, notes
    )


# -------------------------------------------------------------- demonstrations


@dataclass(frozen=True)
class Demonstration:
    """One worked example of an LLM template: its query, barrier lists and answer.

    ``path`` is the example's ``Generated Path`` (start and goal included);
    ``selected`` its RePE ``Selected Point`` values in order (empty for the
    other variants). Points are ``(x, y)`` tuples, barriers ``[a, b, c]`` lists.
    """

    start: tuple
    goal: tuple
    horizontal: list
    vertical: list
    path: list
    selected: list = field(default_factory=list)


_DEMO_FIELDS = {
    "start": re.compile(r"^Start Point: (\[.*\])$", re.M),
    "goal": re.compile(r"^Goal Point: (\[.*\])$", re.M),
    "horizontal": re.compile(r"^Horizontal Barriers: (\[.*\])$", re.M),
    "vertical": re.compile(r"^Vertical Barriers: (\[.*\])$", re.M),
    "path": re.compile(r"^Generated Path: (\[.*\])$", re.M),
}
_DEMO_SELECTED = re.compile(r"^Selected Point: (\[.*\])$", re.M)


def demonstrations(variant: str) -> tuple:
    """The worked examples of the ``variant`` template, read from the template file.

    A block (text between blank lines) is an example when it states a start,
    a goal, both barrier lists and a generated path as numbers; the query
    block with its placeholders is not. Reading them from the file keeps
    them right when someone edits a template.
    """
    return _demonstrations_in(load_template(variant), variant)


def _demonstrations_in(template: str, variant: str) -> tuple:
    out = []
    for block in re.split(r"\n\s*\n", template):
        values: Dict[str, Any] = {}  # decoded JSON, None where a field is missing or bad
        for name, rx in _DEMO_FIELDS.items():
            m = rx.search(block)
            try:
                values[name] = json.loads(m.group(1)) if m else None
            except ValueError:
                values[name] = None
        if any(v is None for v in values.values()):
            continue
        try:
            selected = [tuple(int(v) for v in json.loads(m.group(1))) for m in _DEMO_SELECTED.finditer(block)]
            out.append(
                Demonstration(
                    tuple(int(v) for v in values["start"]),
                    tuple(int(v) for v in values["goal"]),
                    [[int(v) for v in b] for b in values["horizontal"]],
                    [[int(v) for v in b] for b in values["vertical"]],
                    [tuple(int(v) for v in p) for p in values["path"]],
                    selected,
                )
            )
        except (TypeError, ValueError):
            raise TemplateError(
                f"template {variant!r} has a worked example that is not numbers: {block.splitlines()[0]!r}"
            ) from None
    return tuple(out)


# -------------------------------------------------------------------- rendering


@dataclass(frozen=True)
class LLMPrompt:
    """A rendered LLM prompt, the barrier text that went into it and its worked examples.

    :attr:`prompt_lists` and :attr:`other_queries` say what of the prompt a
    model may echo back, for :func:`mmp_astar.parsing.parse_llm_waypoints`.
    """

    text: str
    variant: str
    barriers: BarrierText
    demonstrations: tuple = ()

    @property
    def prompt_lists(self) -> list:
        """``(name, points)`` for every list of points in the prompt: each example's
        path, RePE selected points and barrier lists, and this query's barrier lists."""
        out = []
        for i, d in enumerate(self.demonstrations, 1):
            out.append((f"demonstration {i} path", list(d.path)))
            if d.selected:
                out.append((f"demonstration {i} selected points", list(d.selected)))
            out.append((f"demonstration {i} horizontal barriers", d.horizontal))
            out.append((f"demonstration {i} vertical barriers", d.vertical))
        out.append(("the horizontal barriers", self.barriers.horizontal))
        out.append(("the vertical barriers", self.barriers.vertical))
        return [(name, points) for name, points in out if points]

    @property
    def other_queries(self) -> list:
        """``(name, start, goal)`` of each worked example: queries other than the one asked."""
        return [(f"demonstration {i}", d.start, d.goal) for i, d in enumerate(self.demonstrations, 1)]


def render_llm_prompt(
    variant: str,
    scene: Any,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    include_size: bool = False,
) -> LLMPrompt:
    """Fill the ``variant`` template (``standard``, ``cot``, ``repe``) for one query.

    ``include_size`` adds a "Map Size" line before the query (off by default,
    like the reference prompts).
    """
    template = load_template(variant)
    bt = barrier_text(scene)
    width, height = int(scene.width), int(scene.height)
    size_line = (
        f"Map Size: {width} x {height} (x from 0 to {width - 1}, y from 0 to {height - 1})\n" if include_size else ""
    )
    text = template.format(
        start=format_point(start),
        goal=format_point(goal),
        horizontal_barriers=bt.horizontal_text,
        vertical_barriers=bt.vertical_text,
        size_line=size_line,
        width=width,
        height=height,
    )
    return LLMPrompt(text, variant, bt, _demonstrations_in(template, variant))


# Said after the template's first line when the pictures show a robot's
# inflated zone (render.vlm_images); without one the prompt is the template's
# alone, as before (the response cache knows a prompt by its text).
ROBOT_ZONE_SENTENCE = (
    "Hatched grey cells are free on the map but too close to an obstacle for this robot's size: it cannot "
    "enter them, so treat them as obstacles too."
)


def render_vlm_prompt(num_waypoints: int, *, robot_zone: bool = False) -> str:
    """The VLM waypoint-filtering prompt for ``num_waypoints`` numbered
    candidates (goal is id N+1); ``robot_zone``: the pictures show the
    robot's inflated zone hatched, which the prompt then says."""
    if isinstance(num_waypoints, bool) or not isinstance(num_waypoints, int) or num_waypoints < 0:
        raise InputError(f"num_waypoints must be an integer >= 0, got {num_waypoints!r}")
    text = load_template("vlm").format(num_waypoints=num_waypoints, goal_id=num_waypoints + 1)
    if robot_zone:
        first, rest = text.split("\n", 1)
        text = f"{first} {ROBOT_ZONE_SENTENCE}\n{rest}"
    return text
