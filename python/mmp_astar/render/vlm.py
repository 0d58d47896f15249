"""The two images the VLM sees (paper Sec. 3.4 and the appendix prompt; docs/design.md section 7).

* ``clean``: black walls, irregular obstacles as a red fill of their true
  shape with a dashed dark-red contour, white free space, start as a blue
  square, goal as a green square.
* ``waypoints``: the same plus a blue polyline start -> candidates -> goal and
  a yellow, black-outlined star with its number 1..N at each candidate.

A scene whose grid carries a robot's travel costs (``robot.costed_scene``)
shows the cells they block though the map leaves them free, the robot's
inflated zone, hatched grey in both images, with a legend line under the map
saying what the hatching means (``ROBOT_ZONE_LABEL``); the VLM's prompt says
it too (``guidance.prompts.render_vlm_prompt``). The LLM's text stays on the
map's own cells.

``mark_blocked`` (for people, `mmp render`): a candidate on a blocked cell is
crossed out in red, and a legend line under the map says what the cross
means. The pipeline never asks for it: what the VLM sees stays the paper's.
"""

from __future__ import annotations

from typing import Iterable, Tuple

import numpy as np
from PIL import Image, ImageDraw

from . import layout as _layout  # the font via the module: one seam (a test swaps in old Pillow's)
from .draw import (
    _canvas_from_cells,
    _cell_colors,
    _draw_irregular,
    _draw_square,
    _draw_star,
    _draw_ticks,
    robot_zone,
)
from .layout import (
    _REF,
    _ROUTE_W,
    _TICK_PX,
    DISCARDED,
    GOAL,
    ROBOT_ZONE,
    ROUTE,
    START,
    PixelLayout,
    _check_cell,
    _scene_dims,
    _text_box,
    _tick_step,
)
from .legend import _draw_legend, _legend_lines, _line_h, _spacing, legend_font

BLOCKED_LABEL = "candidate on a blocked cell (the planner drops it)"
ROBOT_ZONE_LABEL = "hatched: too close to an obstacle for the robot, which cannot enter it"


def _tick_margins(w: int, h: int, size: int) -> Tuple[int, int, int, int]:
    unit = size / _REF
    font = _layout._font(max(8, int(round(_TICK_PX * unit))))
    d = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    x0, y0, x1, y1 = _text_box(d, str(max(w, h) - 1), font)
    pad = max(3, int(round(4 * unit)))
    # Right/bottom pads keep the last x label from running off the canvas.
    return (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad, pad + (x1 - x0) // 2, pad)


def vlm_layout(scene, *, size: int = 768, ticks: bool = False, legend: int = 0) -> PixelLayout:
    """The layout :func:`vlm_images` uses for ``scene``; ``legend``: room for
    that many legend lines under the map (True: one, the blocked mark's)."""
    w, h = _scene_dims(scene)
    left, top, right, bottom = _tick_margins(w, h, size) if ticks else (0, 0, 0, 0)
    if legend:
        bottom += int(legend) * _line_h(size) + _spacing(size)[2]
    return PixelLayout(w, h, size, margins=(left, top, right, bottom))


def _legend(size: int, zone: bool, blocked: bool) -> list:
    """The legend lines under the VLM's images (``_legend_lines``): the
    robot's zone, and the blocked mark's (``mark_blocked``)."""
    items = ([("hatch", ROBOT_ZONE, ROBOT_ZONE_LABEL)] if zone else []) + (
        [("blocked", DISCARDED, BLOCKED_LABEL)] if blocked else []
    )
    if not items:
        return []
    font, (sw, gap, pad) = legend_font(size), _spacing(size)
    return _legend_lines(items, "", font, sw, gap, size - 2 * pad, ImageDraw.Draw(Image.new("RGB", (1, 1))))


def vlm_canvas(scene, *, size: int = 768, ticks: bool = False) -> Tuple[int, int]:
    """(width, height) in pixels of the two images ``vlm_images`` makes for
    ``scene`` (the pipeline's: no blocked marks; a robot zone's legend line included)."""
    lines = _legend(size, robot_zone(scene) is not None, False)
    return vlm_layout(scene, size=size, ticks=ticks, legend=len(lines)).canvas


def blocked_candidates(scene, candidates: Iterable) -> list:
    """The numbers (from 1) of the candidates on blocked cells of ``scene``."""
    w, h = _scene_dims(scene)
    occ = np.asarray(scene.occupancy, dtype=bool)
    cells = [_check_cell(w, h, p, f"candidate {i}") for i, p in enumerate(candidates, 1)]
    return [i for i, (x, y) in enumerate(cells, 1) if occ[y, x]]


def cell_to_pixel(scene, x: int, y: int, *, size: int = 768, ticks: bool = False) -> Tuple[int, int]:
    """Pixel centre of cell (x, y) in the VLM images of ``scene``."""
    return vlm_layout(scene, size=size, ticks=ticks).cell_center(x, y)


def vlm_images(
    scene,
    start,
    goal,
    candidates: Iterable = (),
    *,
    size: int = 768,
    ticks: bool = False,
    mark_blocked: bool = False,
) -> Tuple[Image.Image, Image.Image]:
    """The two images the VLM is shown: ``(clean, waypoints)``.

    ``candidates`` are the LLM's waypoints in order; candidate ``i`` (from 1)
    is drawn as a yellow star numbered ``i`` on the blue route
    start -> candidates -> goal. ``ticks`` adds coordinate labels on the top
    and left margins and a light grid (the canvas keeps its long side).
    ``mark_blocked``: see the module docstring (both images get the legend's
    band, so that their cells stay at the same pixels; the clean one shows
    only the robot zone's line, if any). A robot's inflated zone (the
    scene's travel costs) is drawn hatched in both, with its legend line.
    """
    cands_in = list(candidates)
    blocked = set(blocked_candidates(scene, cands_in)) if mark_blocked else set()
    zone = robot_zone(scene)
    legend = _legend(size, zone is not None, bool(blocked))
    layout = vlm_layout(scene, size=size, ticks=ticks, legend=len(legend))
    w, h = layout.width, layout.height
    s = _check_cell(w, h, start, "start")
    g = _check_cell(w, h, goal, "goal")
    cands = [_check_cell(w, h, p, f"candidate {i}") for i, p in enumerate(cands_in, 1)]

    grid = 0
    if ticks:
        grid = 1 if layout.scale >= 6 else _tick_step(layout.scale, 4.0 * layout.px(_TICK_PX))
    base = _canvas_from_cells(layout, _cell_colors(scene), grid, zone)
    draw = ImageDraw.Draw(base)
    _draw_irregular(draw, layout, scene)
    if ticks:
        _draw_ticks(draw, layout)

    font, (sw, gap, pad) = legend_font(size), _spacing(size)
    clean = base.copy()
    d = ImageDraw.Draw(clean)
    _draw_square(d, layout, s, START)
    _draw_square(d, layout, g, GOAL)
    if zone is not None:  # the zone's line (the first); the blocked mark is the marked image's
        _draw_legend(d, layout, _legend(size, True, False), font, sw, gap, pad)

    marked = base  # reuse the unmarked base; the route goes under the squares
    d = ImageDraw.Draw(marked)
    route = [layout.point(*p) for p in [s, *cands, g]]
    d.line(route, fill=ROUTE, width=layout.px(_ROUTE_W), joint="curve")
    _draw_square(d, layout, s, START)
    _draw_square(d, layout, g, GOAL)
    for i, c in enumerate(cands, 1):
        _draw_star(d, layout, c, number=i, blocked=i in blocked)
    if legend:  # the legend lines under the map
        _draw_legend(d, layout, legend, font, sw, gap, pad)
    return clean, marked
