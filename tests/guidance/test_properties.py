"""Property tests (hypothesis): the reply parsers, waypoint validation, the
barrier-text extraction and the VLM renderer never raise anything but our
typed errors on arbitrary input, refuse in one line and only what their
rules refuse, and validated waypoints keep their invariants. (Round-trip
and small-grid properties live in test_parsing.py and test_prompts.py;
these are the hostile-input ones.)"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmp_astar import render
from mmp_astar.errors import InputError, ModelOutputError
from mmp_astar.guidance.parsing import parse_llm_waypoints, parse_vlm_selection, validate_waypoints
from mmp_astar.guidance.prompts import barrier_text, extract_runs
from mmp_astar.maps import Scene

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Text that looks like model output: brackets, numbers, markers, JSON keys.
TOKENS = st.sampled_from(
    [
        "[",
        "]",
        "(",
        ")",
        "{",
        "}",
        ",",
        " ",
        "\n",
        ":",
        '"',
        "-",
        ".",
        "e",
        "1",
        "23",
        "-4",
        "0.5",
        "1e400",
        "nan",
        "inf",
        "99999999999999999999",
        "Generated Path:",
        "Selected Point:",
        '"selected_waypoints"',
        "selected-waypoints",
        '"final_reasoning"',
        "```json",
        "```",
        "true",
        "null",
        "...",
        "\u00e9",
        "\ud7ff",
        "\x00",
    ]
)
MODEL_TEXT = st.one_of(
    st.text(max_size=300),
    st.lists(TOKENS, max_size=80).map("".join),
)
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=5)
        | st.dictionaries(
            st.sampled_from(["selected_waypoints", "Selected Waypoints", "final_reasoning", "result", "x"]),
            inner,
            max_size=4,
        )
    ),
    max_leaves=20,
)
# Anything a caller might pass as a point.
JUNK_POINT = st.one_of(
    st.tuples(st.integers(-5, 20), st.integers(-5, 20)),
    st.tuples(st.integers(), st.integers()),
    st.tuples(st.floats(), st.floats()),
    st.lists(st.integers(-3, 12), max_size=3),
    st.none(),
    st.text(max_size=3),
    st.booleans(),
    st.just({}),
    st.just((True, 1)),
)


@FAST
@given(MODEL_TEXT)
def test_llm_parser_only_typed_errors(text):
    try:
        parsed = parse_llm_waypoints(text)
    except ModelOutputError as exc:
        # The refusal a run reports (rows, console): one line saying what is missing.
        assert str(exc).strip() and "\n" not in str(exc), repr(str(exc))
        return
    assert parsed.points and parsed.source in ("generated_path", "selected_points", "last_list")
    for p in parsed.points:
        assert len(p) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in p)


@FAST
@given(
    st.one_of(
        MODEL_TEXT,
        JSON_VALUES.map(json.dumps),
        st.tuples(st.text(max_size=40), JSON_VALUES.map(json.dumps)).map(" ".join),
    ),
    st.integers(0, 12),
)
def test_vlm_parser_only_typed_errors(text, n):
    try:
        sel = parse_vlm_selection(text, n)
    except ModelOutputError as exc:
        assert str(exc).strip() and "\n" not in str(exc), repr(str(exc))
        return
    assert len(set(sel.ids)) == len(sel.ids)
    assert all(isinstance(i, int) and not isinstance(i, bool) and 1 <= i <= n for i in sel.ids)
    assert sel.reasoning is None or isinstance(sel.reasoning, str)


def test_vlm_parser_huge_integer_is_ignored_not_a_crash():
    # Regression: int() of a 5000-digit id raised a plain ValueError.
    sel = parse_vlm_selection("selected_waypoints: [" + "1" * 5000 + ", 2]", 3)
    assert sel.ids == [2] and len(sel.ignored) == 1


@st.composite
def grids(draw, max_side=12):
    w = draw(st.integers(1, max_side))
    h = draw(st.integers(1, max_side))
    bits = draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))
    return np.array(bits, dtype=bool).reshape(h, w)


def as_cell(p):
    """(x, y) of a point as the docs define one (search.as_point: two integers,
    or floats with a whole value, never a bool), else None; written again here."""
    if not isinstance(p, (tuple, list)) or len(p) != 2:
        return None
    out = []
    for v in p:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return None
        if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
            return None
        out.append(int(v))
    return tuple(out)


def refusal_reasons(occ, points, start, goal):
    """What validate_waypoints must refuse the call for (its docstring: start
    or goal not a point, outside the map or blocked; a waypoint that is not a
    point); empty when nothing."""
    h, w = occ.shape
    reasons = []
    for name, p in (("start", start), ("goal", goal)):
        cell = as_cell(p)
        if cell is None:
            reasons.append(f"{name} must be an (x, y) pair of integers")
        elif not (0 <= cell[0] < w and 0 <= cell[1] < h):
            reasons.append(f"{name} ({cell[0]}, {cell[1]}) is outside")
        elif occ[cell[1], cell[0]]:
            reasons.append(f"{name} ({cell[0]}, {cell[1]}) is on a blocked cell")
    if any(as_cell(p) is None for p in points):
        reasons.append("waypoint must be an (x, y) pair of integers")
    return reasons


@FAST
@given(grids(), st.lists(JUNK_POINT, max_size=12), JUNK_POINT, JUNK_POINT, st.integers(0, 3))
def test_validate_waypoints_invariants_or_input_error(occ, points, start, goal, radius):
    reasons = refusal_reasons(occ, points, start, goal)
    try:
        v = validate_waypoints(points, occ, start, goal, snap_radius=radius)
    except InputError as exc:
        # A refusal only where the rules call for one, naming one thing wrong.
        assert any(r in str(exc) for r in reasons), f"refused {start!r}, {goal!r}, {points!r}: {exc}"
        return
    assert reasons == [], f"accepted what must be refused: {reasons}"
    h, w = occ.shape
    s, g = v.targets[0], v.targets[-1]
    assert s == (int(start[0]), int(start[1])) and g == (int(goal[0]), int(goal[1]))
    for x, y in v.targets:
        assert isinstance(x, int) and isinstance(y, int)
        assert 0 <= x < w and 0 <= y < h and not occ[y, x]
    assert v.waypoints == v.targets[1:-1]
    assert all(a != b for a, b in zip(v.targets, v.targets[1:]))
    assert s not in v.waypoints and g not in v.waypoints


def test_validate_waypoints_infinite_coordinate_is_input_error():
    # Regression: int(inf) raised OverflowError.
    occ = np.zeros((4, 4), dtype=bool)
    for bad in ((math.inf, 1), (1, -math.inf)):
        try:
            validate_waypoints([bad], occ, (0, 0), (3, 3))
        except InputError:
            pass
        else:
            raise AssertionError("expected InputError")


ARRAYS = st.one_of(
    grids(),
    st.integers(0, 4).flatmap(lambda n: st.just(np.zeros((n, 0), dtype=bool))),
    st.just(np.zeros((0, 3), dtype=bool)),
    st.lists(st.booleans(), max_size=5).map(np.array),  # 1-D
    st.just(np.zeros((2, 2, 2), dtype=bool)),  # 3-D
    st.just(np.array(True)),  # 0-D
    grids().map(lambda a: a.astype(np.float64) * np.nan),  # NaN = truthy
    grids().map(lambda a: a.astype(np.int64) * -7),
)


@FAST
@given(ARRAYS, st.booleans(), st.one_of(st.none(), st.integers(-5, 200)))
def test_extract_runs_and_barrier_text_cover_or_input_error(occ, border, budget):
    try:
        hr, vr = extract_runs(occ, include_border=border)
    except InputError:
        assert np.asarray(occ).ndim != 2
        return
    blocked = np.asarray(occ, dtype=bool)
    cover = np.zeros_like(blocked)
    for y, a, b in hr:
        assert a <= b and blocked[y, a : b + 1].all()
        cover[y, a : b + 1] = True
    for x, a, b in vr:
        assert a <= b and blocked[a : b + 1, x].all()
        cover[a : b + 1, x] = True
    expect = blocked.copy()
    if not border and expect.size:
        expect[0, :] = expect[-1, :] = False
        expect[:, 0] = expect[:, -1] = False
    assert (cover == expect).all()
    scene = SimpleNamespace(
        occupancy=occ, barrier_source="occupancy", horizontal_barriers=[], vertical_barriers=[], irregular_obstacles=[]
    )
    try:
        bt = barrier_text(scene, token_budget=budget, include_border=border)
    except InputError:
        assert budget is not None and budget < 0
        return
    assert isinstance(bt.horizontal_text, str) and isinstance(bt.vertical_text, str)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grids(max_side=10),
    JUNK_POINT,
    JUNK_POINT,
    st.lists(JUNK_POINT, max_size=5),
    st.booleans(),
    st.sampled_from([32, 64, 97]),
)
def test_vlm_images_only_input_errors(occ, start, goal, cands, ticks, size):
    scene = Scene.from_array(occ)

    def on_map(p):  # an (x, y) pair of integers inside the map: nothing to refuse
        ok = isinstance(p, (tuple, list)) and len(p) == 2 and all(type(v) is int for v in p)
        return ok and 0 <= p[0] < occ.shape[1] and 0 <= p[1] < occ.shape[0]

    try:
        clean, marked = render.vlm_images(scene, start, goal, cands, size=size, ticks=ticks)
    except InputError as exc:
        assert not all(map(on_map, [start, goal, *cands])), f"refused points on the map: {exc}"
        return
    assert clean.size == marked.size and max(clean.size) == size
    assert clean.mode == marked.mode == "RGB"


def test_vlm_images_rejects_junk_points_with_input_error():
    # Regression: {} (KeyError) and (inf, 0) (OverflowError) escaped untyped.
    scene = Scene.from_array(np.zeros((4, 4), dtype=bool))
    for bad in ({}, (math.inf, 0), (0, math.nan), None, "x"):
        # The one line names the point that is wrong and shows it as given.
        with pytest.raises(InputError, match=r"^render: start must be an \(x, y\) pair of integers, got ") as caught:
            render.vlm_images(scene, bad, (3, 3), size=32)
        assert str(caught.value).endswith(repr(bad))
