"""Map pictures: the two images the VLM sees, and search pictures for people.

Everything here is drawn with Pillow (plus NumPy for the cell layer), so the
output is exactly reproducible: same input, same pixels, same PNG bytes.

Conventions (docs/design.md section 3): cell ``(x, y)`` is the unit square centred at
``(x, y)`` in continuous map coordinates, x to the right, y downward, row 0 at
the top of the image, like the ``[y, x]`` occupancy array.

One :class:`PixelLayout` maps cells and continuous points to pixels; every drawing
function, and the tests, go through it.

VLM images (paper Sec. 3.4 and the appendix prompt; docs/design.md section 7):

* ``clean``: black walls, irregular obstacles as a red fill of their true
  shape with a dashed dark-red contour, white free space, start as a blue
  square, goal as a green square.
* ``waypoints``: the same plus a blue polyline start -> candidates -> goal and
  a yellow, black-outlined star with its number 1..N at each candidate.

The canvas has a fixed long side (``size``, default 768 px) whatever the map
resolution, with the aspect ratio kept. Markers are sized in pixels, not
cells, so they stay visible on 400 x 240 maps as on 51 x 31 ones. A map with
more cells along its long side than ``size`` is drawn at one pixel per cell
instead: the canvas then grows to the map's size rather than merging cells
(merging would hide one-cell gaps the VLM must see).
"""

from __future__ import annotations

import base64
import io
import math
from functools import lru_cache
from typing import Any, Iterable, List, Optional, Sequence, Tuple

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .errors import InputError
from .search import as_point

__all__ = [
    "PixelLayout",
    "vlm_layout",
    "result_layout",
    "cell_to_pixel",
    "vlm_images",
    "result_image",
    "comparison_image",
    "to_png_bytes",
    "data_url",
]

RGB = Tuple[int, int, int]
Cell = Tuple[int, int]

# Palette. Public so that tests and callers can check pixels against it.
FREE: RGB = (255, 255, 255)
WALL: RGB = (0, 0, 0)
IRREGULAR_FILL: RGB = (220, 30, 30)  # true shape of an irregular obstacle
IRREGULAR_MARGIN: RGB = (245, 160, 160)  # cells blocked by rasterisation only
IRREGULAR_EDGE: RGB = (70, 0, 0)  # dashed contour
START: RGB = (0, 70, 230)
GOAL: RGB = (0, 170, 50)
ROUTE: RGB = (40, 110, 255)  # suggested route in the VLM image
STAR: RGB = (255, 215, 0)
STAR_EDGE: RGB = (0, 0, 0)
TEXT: RGB = (0, 0, 0)
CLOSED: RGB = (150, 185, 235)
OPEN: RGB = (215, 232, 250)
CORRIDOR: RGB = (255, 238, 200)  # a corridor search's allowed cells (design.md section 5.8), under the sets
PATH: RGB = (200, 0, 190)
DISCARDED: RGB = (190, 190, 190)
DISCARDED_EDGE: RGB = (90, 90, 90)
GRID: RGB = (215, 215, 215)
MARGIN_BG: RGB = (255, 255, 255)

# Marker sizes at the reference canvas of 768 px; scaled with the canvas.
_REF = 768.0
_SQUARE = 16.0
_STAR_R = 21.0
_STAR_INNER = 0.52  # inner/outer radius: a plump star leaves room for "10"
_ROUTE_W = 3.0
_PATH_W = 3.0
_NUMBER_PX = 16.0
_TICK_PX = 11.0
_LEGEND_PX = 13.0
_TITLE_PX = 17.0


# --------------------------------------------------------------------------
# fonts and text


@lru_cache(maxsize=32)
def _font(px: int):
    """Pillow's bundled font at ``px`` pixels; the fixed bitmap font on old Pillow."""
    try:
        return ImageFont.load_default(size=px)  # Pillow >= 10.1
    except TypeError:
        return ImageFont.load_default()


def _text_box(draw: ImageDraw.ImageDraw, text: str, font) -> Tuple[int, int, int, int]:
    """Ink box of ``text`` drawn at (0, 0), whatever the Pillow version."""
    try:
        return tuple(draw.textbbox((0, 0), text, font=font))  # type: ignore[return-value]
    except (AttributeError, ValueError, TypeError):
        w, h = font.getsize(text)  # Pillow < 9.2 with the bitmap font
        return (0, 0, w, h)


def _text_centered(draw, cx: float, cy: float, text: str, font, fill: RGB, bold: int = 0) -> None:
    # Centre the ink box, not the advance box, so digits sit in the middle.
    x0, y0, x1, y1 = _text_box(draw, text, font)
    xy = (round(cx - (x0 + x1) / 2), round(cy - (y0 + y1) / 2))
    if bold:
        # A same-colour stroke thickens the strokes (the bundled font has no bold face).
        draw.text(xy, text, font=font, fill=fill, stroke_width=bold, stroke_fill=fill)
    else:
        draw.text(xy, text, font=font, fill=fill)


# --------------------------------------------------------------------------
# layout


class PixelLayout:
    """Cell -> pixel mapping for one picture.

    The map of ``width`` x ``height`` cells is drawn at ``scale`` pixels per
    cell inside a canvas of ``canvas`` = (w, h) pixels, after margins
    ``(left, top, right, bottom)`` kept for tick labels, titles or legends.
    The scale is chosen so that the canvas' long side is ``size`` (never below
    one pixel per cell, see the module docstring). Cell ``x`` covers pixel
    columns ``x_edges[x] .. x_edges[x + 1] - 1``; rows likewise. ``min_width``
    widens the canvas (map centred) for a legend wider than the map.
    """

    def __init__(
        self,
        width: int,
        height: int,
        size: int = 768,
        *,
        margins: Tuple[int, int, int, int] = (0, 0, 0, 0),
        min_width: int = 0,
    ):
        if width < 1 or height < 1:
            raise InputError(f"render: map must have at least one cell, got {width} x {height}")
        if size < 16:
            raise InputError(f"render: image size must be at least 16 px, got {size}")
        left, top, right, bottom = (int(m) for m in margins)
        self.width, self.height, self.size = int(width), int(height), int(size)
        avail_w = max(1, size - left - right)
        avail_h = max(1, size - top - bottom)
        self.scale = max(1.0, min(avail_w / width, avail_h / height))
        self.map_w = int(round(width * self.scale))
        self.map_h = int(round(height * self.scale))
        canvas_w = left + self.map_w + right
        if canvas_w < min_width:
            left += (min_width - canvas_w) // 2
            canvas_w = max(min_width, left + self.map_w + right)
        self.left, self.top = left, top
        self.canvas = (canvas_w, top + self.map_h + bottom)
        self.x_edges = left + np.round(np.arange(width + 1) * self.scale).astype(np.int64)
        self.y_edges = top + np.round(np.arange(height + 1) * self.scale).astype(np.int64)
        # Marker unit: 1.0 on the reference 768 px canvas, proportional otherwise.
        self.unit = max(self.map_w, self.map_h, size) / _REF

    # geometry ---------------------------------------------------------------
    def cell_box(self, x: int, y: int) -> Tuple[int, int, int, int]:
        """Inclusive pixel box (x0, y0, x1, y1) of cell (x, y)."""
        return (int(self.x_edges[x]), int(self.y_edges[y]), int(self.x_edges[x + 1]) - 1, int(self.y_edges[y + 1]) - 1)

    def cell_center(self, x: int, y: int) -> Tuple[int, int]:
        """Integer pixel at the middle of cell (x, y) (always inside the cell)."""
        x0, y0, x1, y1 = self.cell_box(x, y)
        return ((x0 + x1) // 2, (y0 + y1) // 2)

    def point(self, u: float, v: float) -> Tuple[float, float]:
        """Pixel position of continuous map point (u, v); cell centres are integers."""
        return (self.left + (u + 0.5) * self.scale, self.top + (v + 0.5) * self.scale)

    # marker sizes (pixels, grow with the cell when cells are large) -----------
    # Floors keep markers and their numbers legible on small canvases.
    @property
    def square(self) -> int:
        return int(round(max(_SQUARE * self.unit, 10.0, 0.8 * self.scale)))

    @property
    def star_radius(self) -> float:
        return max(_STAR_R * self.unit, 13.0, 0.5 * self.scale)

    def px(self, ref: float) -> int:
        """A size given at the reference canvas, scaled to this one (>= 1)."""
        return max(1, int(round(ref * self.unit)))


def _scene_dims(scene) -> Tuple[int, int]:
    occ = np.asarray(scene.occupancy)
    h, w = occ.shape
    if int(scene.width) != w or int(scene.height) != h:
        raise InputError(f"render: occupancy shape {occ.shape} does not match {scene.width} x {scene.height}")
    return w, h


def _tick_step(scale: float, min_px: float) -> int:
    """Smallest 1-2-5 step whose labels are at least ``min_px`` apart."""
    step = 1
    while True:
        for m in (1, 2, 5):
            if step * m * scale >= min_px:
                return step * m
        step *= 10


def _tick_margins(w: int, h: int, size: int) -> Tuple[int, int, int, int]:
    unit = size / _REF
    font = _font(max(8, int(round(_TICK_PX * unit))))
    d = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    x0, y0, x1, y1 = _text_box(d, str(max(w, h) - 1), font)
    pad = max(3, int(round(4 * unit)))
    # Right/bottom pads keep the last x label from running off the canvas.
    return (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad, pad + (x1 - x0) // 2, pad)


def vlm_layout(scene, *, size: int = 768, ticks: bool = False) -> PixelLayout:
    """The layout :func:`vlm_images` uses for ``scene``."""
    w, h = _scene_dims(scene)
    margins = _tick_margins(w, h, size) if ticks else (0, 0, 0, 0)
    return PixelLayout(w, h, size, margins=margins)


def cell_to_pixel(scene, x: int, y: int, *, size: int = 768, ticks: bool = False) -> Tuple[int, int]:
    """Pixel centre of cell (x, y) in the VLM images of ``scene``."""
    return vlm_layout(scene, size=size, ticks=ticks).cell_center(x, y)


# --------------------------------------------------------------------------
# cell layer (NumPy) and shapes (ImageDraw)


def _get(obj, name, default=None):
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _check_cell(w: int, h: int, p, what: str) -> Cell:
    x, y = as_point(p, f"render: {what}")
    if not (0 <= x < w and 0 <= y < h):
        raise InputError(f"render: {what} {(x, y)} is outside the {w} x {h} map")
    return (x, y)


def _cell_colors(scene) -> np.ndarray:
    """(H, W, 3) uint8 colour of every cell: free, wall, irregular obstacle."""
    w, h = _scene_dims(scene)
    occ = np.asarray(scene.occupancy, dtype=bool)
    rgb = np.empty((h, w, 3), dtype=np.uint8)
    rgb[:] = FREE
    rgb[occ] = WALL
    for ob in _get(scene, "irregular_obstacles", None) or ():
        cells = _get(ob, "cells", None) or ()
        if not len(cells):
            continue
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        c = c[(c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)]
        # A mask's cells are its true shape; polygons and circles get their
        # true shape drawn on top, so their cells only show the margin colour.
        color = IRREGULAR_FILL if _get(ob, "kind") == "mask" else IRREGULAR_MARGIN
        rgb[c[:, 1], c[:, 0]] = color
    return rgb


def _canvas_from_cells(layout: PixelLayout, cells_rgb: np.ndarray, grid_step: int = 0) -> Image.Image:
    """Blow the per-cell colours up to the canvas by index lookup (fast, exact)."""
    cw, ch = layout.canvas
    out = np.empty((ch, cw, 3), dtype=np.uint8)
    out[:] = MARGIN_BG
    xs = np.arange(layout.map_w) + layout.left
    ys = np.arange(layout.map_h) + layout.top
    col_of = np.searchsorted(layout.x_edges, xs, side="right") - 1
    row_of = np.searchsorted(layout.y_edges, ys, side="right") - 1
    block = cells_rgb[row_of[:, None], col_of[None, :]]
    if grid_step:
        # Light grid on free cells only, along the first pixel row/column of a cell.
        gx = np.zeros(layout.map_w, dtype=bool)
        gy = np.zeros(layout.map_h, dtype=bool)
        gx[layout.x_edges[:-1:grid_step] - layout.left] = True
        gy[layout.y_edges[:-1:grid_step] - layout.top] = True
        line = gy[:, None] | gx[None, :]
        free = np.all(block == FREE, axis=2)
        block[line & free] = GRID
    out[layout.top : layout.top + layout.map_h, layout.left : layout.left + layout.map_w] = block
    return Image.fromarray(out, "RGB")


def _dashed(
    draw, pts: Sequence[Tuple[float, float]], *, closed: bool, dash: float, gap: float, fill: RGB, width: int
) -> None:
    """Dashed polyline; the dash pattern runs on across vertices."""
    if len(pts) < 2:
        return
    seq = list(pts) + ([pts[0]] if closed else [])
    period = dash + gap
    pos = 0.0
    for (ax, ay), (bx, by) in zip(seq, seq[1:]):
        seg = math.hypot(bx - ax, by - ay)
        t = 0.0
        while t < seg - 1e-9:
            phase = pos % period
            run = min((dash - phase) if phase < dash else (period - phase), seg - t)
            if phase < dash:
                f0, f1 = t / seg, (t + run) / seg
                draw.line(
                    [(ax + (bx - ax) * f0, ay + (by - ay) * f0), (ax + (bx - ax) * f1, ay + (by - ay) * f1)],
                    fill=fill,
                    width=width,
                )
            t += run
            pos += run


def _mask_edges(w: int, h: int, cells) -> list:
    """Boundary of a cell set as maximal axis-aligned segments (map coordinates)."""
    m = np.zeros((h + 2, w + 2), dtype=bool)
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    c = c[(c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)]
    m[c[:, 1] + 1, c[:, 0] + 1] = True
    segs = []
    horiz = m[1:, :] != m[:-1, :]  # edge above padded row r+1, i.e. at v = r - 0.5
    for r in range(horiz.shape[0]):
        xs = np.flatnonzero(horiz[r])
        for run in np.split(xs, np.flatnonzero(np.diff(xs) != 1) + 1) if xs.size else ():
            v = r - 0.5
            segs.append([(run[0] - 1 - 0.5, v), (run[-1] - 1 + 0.5, v)])
    vert = m[:, 1:] != m[:, :-1]
    for col in range(vert.shape[1]):
        ys = np.flatnonzero(vert[:, col])
        for run in np.split(ys, np.flatnonzero(np.diff(ys) != 1) + 1) if ys.size else ():
            u = col - 0.5
            segs.append([(u, run[0] - 1 - 0.5), (u, run[-1] - 1 + 0.5)])
    return segs


def _draw_irregular(draw, layout: PixelLayout, scene) -> None:
    """True shapes in red with a dashed dark-red contour."""
    dash, gap, lw = layout.px(7), layout.px(5), layout.px(2.5)
    w, h = layout.width, layout.height
    for ob in _get(scene, "irregular_obstacles", None) or ():
        kind = _get(ob, "kind")
        if kind == "polygon":
            verts = [layout.point(float(u), float(v)) for u, v in (_get(ob, "vertices") or ())]
            if len(verts) >= 3:
                draw.polygon(verts, fill=IRREGULAR_FILL)
                _dashed(draw, verts, closed=True, dash=dash, gap=gap, fill=IRREGULAR_EDGE, width=lw)
        elif kind == "circle":
            cx, cy = layout.point(*map(float, _get(ob, "center")))
            r = float(_get(ob, "radius")) * layout.scale
            draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=IRREGULAR_FILL)
            # Contour as a fine polygon so the dash pattern is even.
            n = max(24, int(2 * math.pi * r / 3))
            ring = [(cx + r * math.cos(2 * math.pi * i / n), cy + r * math.sin(2 * math.pi * i / n)) for i in range(n)]
            _dashed(draw, ring, closed=True, dash=dash, gap=gap, fill=IRREGULAR_EDGE, width=lw)
        elif kind == "mask":
            for seg in _mask_edges(w, h, _get(ob, "cells") or ()):
                _dashed(
                    draw,
                    [layout.point(*p) for p in seg],
                    closed=False,
                    dash=dash,
                    gap=gap,
                    fill=IRREGULAR_EDGE,
                    width=lw,
                )


def _draw_ticks(draw, layout: PixelLayout) -> None:
    font = _font(max(8, layout.px(_TICK_PX)))
    step = _tick_step(layout.scale, 4.0 * layout.px(_TICK_PX))
    tick = layout.px(3)
    for x in range(0, layout.width, step):
        cx, _ = layout.point(x, 0)
        draw.line([(cx, layout.top - tick), (cx, layout.top - 1)], fill=TEXT)
        _text_centered(draw, cx, (layout.top - tick) / 2, str(x), font, TEXT)
    for y in range(0, layout.height, step):
        _, cy = layout.point(0, y)
        draw.line([(layout.left - tick, cy), (layout.left - 1, cy)], fill=TEXT)
        x0, y0, x1, y1 = _text_box(draw, str(y), font)
        draw.text((layout.left - tick - 2 - x1, round(cy - (y0 + y1) / 2)), str(y), font=font, fill=TEXT)


def _draw_square(draw, layout: PixelLayout, cell: Cell, color: RGB) -> None:
    cx, cy = layout.point(*cell)
    half = layout.square / 2
    draw.rectangle(
        [round(cx - half), round(cy - half), round(cx + half) - 1, round(cy + half) - 1],
        fill=color,
        outline=WALL,
        width=1,
    )


def _star_points(cx: float, cy: float, r: float) -> list:
    inner = r * _STAR_INNER
    pts = []
    for i in range(10):
        a = -math.pi / 2 + i * math.pi / 5  # first point straight up
        rad = r if i % 2 == 0 else inner
        pts.append((cx + rad * math.cos(a), cy + rad * math.sin(a)))
    return pts


def _draw_star(
    draw,
    layout: PixelLayout,
    cell: Cell,
    *,
    number: Optional[int],
    fill: RGB = STAR,
    edge: RGB = STAR_EDGE,
    radius: Optional[float] = None,
) -> None:
    cx, cy = layout.point(*cell)
    r = layout.star_radius if radius is None else radius
    pts = _star_points(cx, cy, r)
    draw.polygon(pts, fill=fill)
    draw.line(pts + [pts[0]], fill=edge, width=layout.px(2), joint="curve")
    if number is not None:
        text = str(number)
        # Shrink long numbers so they stay inside the inner pentagon.
        px = r * (_NUMBER_PX / _STAR_R) * (1.0 if len(text) <= 2 else 0.75)
        _text_centered(draw, cx, cy, text, _font(max(8, int(round(px)))), TEXT, bold=1 if px >= 13 else 0)


# --------------------------------------------------------------------------
# VLM images


def vlm_images(
    scene, start, goal, candidates: Iterable = (), *, size: int = 768, ticks: bool = False
) -> Tuple[Image.Image, Image.Image]:
    """The two images the VLM is shown: ``(clean, waypoints)``.

    ``candidates`` are the LLM's waypoints in order; candidate ``i`` (from 1)
    is drawn as a yellow star numbered ``i`` on the blue route
    start -> candidates -> goal. ``ticks`` adds coordinate labels on the top
    and left margins and a light grid (the canvas keeps its long side).
    """
    layout = vlm_layout(scene, size=size, ticks=ticks)
    w, h = layout.width, layout.height
    s = _check_cell(w, h, start, "start")
    g = _check_cell(w, h, goal, "goal")
    cands = [_check_cell(w, h, p, f"candidate {i}") for i, p in enumerate(candidates, 1)]

    grid = 0
    if ticks:
        grid = 1 if layout.scale >= 6 else _tick_step(layout.scale, 4.0 * layout.px(_TICK_PX))
    base = _canvas_from_cells(layout, _cell_colors(scene), grid)
    draw = ImageDraw.Draw(base)
    _draw_irregular(draw, layout, scene)
    if ticks:
        _draw_ticks(draw, layout)

    clean = base.copy()
    d = ImageDraw.Draw(clean)
    _draw_square(d, layout, s, START)
    _draw_square(d, layout, g, GOAL)

    marked = base  # reuse the unmarked base; the route goes under the squares
    d = ImageDraw.Draw(marked)
    route = [layout.point(*p) for p in [s, *cands, g]]
    d.line(route, fill=ROUTE, width=layout.px(_ROUTE_W), joint="curve")
    _draw_square(d, layout, s, START)
    _draw_square(d, layout, g, GOAL)
    for i, c in enumerate(cands, 1):
        _draw_star(d, layout, c, number=i)
    return clean, marked


# --------------------------------------------------------------------------
# result pictures


def _legend_items(n_closed: int, n_open: int, n_kept: int, discarded_n: int, n_corridor: int = 0) -> list:
    items = [("square", START, "start"), ("square", GOAL, "goal")]
    if n_corridor:
        items.append(("cell", CORRIDOR, f"corridor ({n_corridor})"))
    if n_closed:
        items.append(("cell", CLOSED, f"closed ({n_closed})"))
    if n_open:
        items.append(("cell", OPEN, f"open ({n_open})"))
    items.append(("line", PATH, "path"))
    if n_kept:
        items.append(("star", STAR, "kept waypoint"))
    if discarded_n:
        items.append(("star", DISCARDED, "discarded"))
    return items


def _metrics_text(result) -> str:
    if not _get(result, "found", bool(_get(result, "path"))):
        head = "no path found"
    else:
        head = f"length {float(_get(result, 'length', 0.0)):.2f}"
    return f"{head}   operations {int(_get(result, 'operations', 0))}   storage {int(_get(result, 'storage', 0))}"


def _legend_lines(items, metrics: str, font, sw: int, gap: int, max_w: int, draw) -> list:
    """Greedy wrap of legend entries into lines no wider than ``max_w``."""
    lines: List[list] = []
    cur: List[Tuple[Any, int]] = []  # (item, width) of the line being filled
    cur_w = 0
    for it in items:
        x0, _, x1, _ = _text_box(draw, it[2], font)
        iw = sw + gap // 2 + (x1 - x0)
        if cur and cur_w + gap + iw > max_w:
            lines.append(cur)
            cur, cur_w = [], 0
        cur_w += (gap if cur else 0) + iw
        cur.append((it, iw))
    if cur:
        lines.append(cur)
    lines.append([(("text", TEXT, metrics), 0)])
    return lines


def _legend_px(size: int) -> int:
    return max(10, int(round(_LEGEND_PX * size / _REF)))


def _title_px(size: int) -> int:
    return max(12, int(round(_TITLE_PX * size / _REF)))


def _legend_plan(result, n_kept: int, n_dropped: int, size: int, n_corridor: int = 0):
    """Legend entries wrapped into lines, with the font and spacing to draw them."""
    unit = size / _REF
    font = _font(_legend_px(size))
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    sw, gap = max(9, int(round(14 * unit))), max(10, int(round(18 * unit)))
    pad = max(6, int(round(8 * unit)))
    closed = set(map(tuple, _get(result, "closed_cells", None) or ()))
    opened = set(map(tuple, _get(result, "open_cells", None) or ())) - closed
    items = _legend_items(len(closed), len(opened), n_kept, n_dropped, n_corridor)
    lines = _legend_lines(items, _metrics_text(result), font, sw, gap, size - 2 * pad, probe)
    return lines, font, sw, gap, pad


def _result_frame(w: int, h: int, size: int, title: Optional[str], legend_lines: int) -> PixelLayout:
    line_h = int(round(_legend_px(size) * 1.6))
    top = int(round(_title_px(size) * 1.7)) if title else 0
    bottom = legend_lines * line_h + max(6, int(round(8 * size / _REF)))
    return PixelLayout(w, h, size, margins=(0, top, 0, bottom), min_width=int(size * 0.6))


def _corridor_cells(scene, corridor) -> Optional[np.ndarray]:
    """The free cells of a corridor mask (a bool array [y, x] of the map's shape), or None."""
    if corridor is None:
        return None
    w, h = _scene_dims(scene)
    mask = np.asarray(corridor, dtype=bool)
    if mask.shape != (h, w):
        raise InputError(f"render: the corridor mask is {mask.shape[::-1]}, the map is {w} x {h}")
    return mask & ~np.asarray(scene.occupancy, dtype=bool)


def result_layout(
    scene, result, *, title: Optional[str] = None, discarded: Iterable = (), size: int = 768, corridor=None
) -> PixelLayout:
    """The layout :func:`result_image` uses for the same arguments.

    The legend wraps to as many lines as it needs, and its height decides the
    map's room, hence the result argument.
    """
    w, h = _scene_dims(scene)
    n_kept = max(0, len(list(_get(result, "waypoints", None) or ())) - 2)
    cells = _corridor_cells(scene, corridor)
    lines = _legend_plan(result, n_kept, len(list(discarded)), size, 0 if cells is None else int(cells.sum()))[0]
    return _result_frame(w, h, size, title, len(lines))


def result_image(
    scene,
    start,
    goal,
    result,
    *,
    title: Optional[str] = None,
    discarded: Iterable = (),
    size: int = 768,
    overlays: bool = True,
    corridor=None,
) -> Image.Image:
    """Picture of one search.

    Closed cells are shaded (``result.closed_cells``), open cells lighter
    (``result.open_cells``), both present when the search ran with
    ``record_sets=True``. On top: the path, the target list
    ``result.waypoints`` (start first, goal last; kept waypoints as numbered
    yellow stars) and ``discarded`` waypoints as grey stars. A legend gives
    operations, storage and length. ``overlays=False`` leaves out path and
    markers (the shading alone, e.g. to count shaded cells). ``corridor``: a
    bool array [y, x], the cells a corridor search may enter (design.md
    section 5.8), shaded lightly on free cells under the open and closed ones.
    """
    w, h = _scene_dims(scene)
    s = _check_cell(w, h, start, "start")
    g = _check_cell(w, h, goal, "goal")
    targets = list(_get(result, "waypoints", None) or [s, g])
    kept = [_check_cell(w, h, p, "waypoint") for p in targets[1:-1]]
    dropped = [_check_cell(w, h, p, "discarded waypoint") for p in discarded]
    closed = list(_get(result, "closed_cells", None) or ())
    opened = list(_get(result, "open_cells", None) or ())

    allowed = _corridor_cells(scene, corridor)
    n_corridor = 0 if allowed is None else int(allowed.sum())
    lines, font, sw, gap, pad = _legend_plan(result, len(kept), len(dropped), size, n_corridor)
    layout = _result_frame(w, h, size, title, len(lines))

    cells = _cell_colors(scene)
    if allowed is not None:
        cells[allowed] = CORRIDOR
    # Open first, closed over it: a cell in both sets counts as closed.
    for pts, color in ((opened, OPEN), (closed, CLOSED)):
        if pts:
            c = np.asarray(pts, dtype=np.int64).reshape(-1, 2)
            ok = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
            c = c[ok]
            cells[c[:, 1], c[:, 0]] = color
    img = _canvas_from_cells(layout, cells)
    draw = ImageDraw.Draw(img)
    _draw_irregular(draw, layout, scene)

    if overlays:
        path = [layout.point(*p) for p in (_get(result, "path", None) or ())]
        if len(path) >= 2:
            draw.line(path, fill=PATH, width=layout.px(_PATH_W), joint="curve")
        _draw_square(draw, layout, s, START)
        _draw_square(draw, layout, g, GOAL)
        small = layout.star_radius * 0.8
        for pt in dropped:
            _draw_star(draw, layout, pt, number=None, fill=DISCARDED, edge=DISCARDED_EDGE, radius=small)
        for i, pt in enumerate(kept, 1):
            _draw_star(draw, layout, pt, number=i)

    if title:
        tfont = _font(_title_px(size))
        _text_centered(draw, img.width / 2, layout.top / 2, title, tfont, TEXT)
    _draw_legend(draw, layout, lines, font, sw, gap, pad)
    return img


def _draw_legend(draw, layout: PixelLayout, lines, font, sw: int, gap: int, pad: int) -> None:
    line_h = int(round(_legend_px(layout.size) * 1.6))
    y = layout.top + layout.map_h + pad // 2
    for line in lines:
        x = pad
        cy = y + line_h / 2
        for (kind, color, label), iw in line:
            if kind == "text":
                x0, y0, x1, y1 = _text_box(draw, label, font)
                draw.text((x, round(cy - (y0 + y1) / 2)), label, font=font, fill=TEXT)
                continue
            box = [x, round(cy - sw / 2), x + sw - 1, round(cy + sw / 2) - 1]
            if kind in ("square", "cell"):
                draw.rectangle(box, fill=color, outline=WALL if kind == "square" else DISCARDED_EDGE)
            elif kind == "line":
                draw.line([(x, cy), (x + sw - 1, cy)], fill=color, width=layout.px(_PATH_W))
            elif kind == "star":
                pts = _star_points(x + sw / 2, cy, sw / 2 + 1)
                draw.polygon(pts, fill=color)
                edge = STAR_EDGE if color == STAR else DISCARDED_EDGE
                draw.line(pts + [pts[0]], fill=edge, width=1)
            x0, y0, x1, y1 = _text_box(draw, label, font)
            draw.text((x + sw + gap // 2, round(cy - (y0 + y1) / 2)), label, font=font, fill=TEXT)
            x += iw + gap
        y += line_h


def comparison_image(scene, start, goal, panels: Sequence, *, size: int = 512, gap: int = 12, **kw) -> Image.Image:
    """Side-by-side result pictures, e.g. A*, LLM-A*, MMP-A* on one query.

    ``panels`` holds ``(name, result)``, ``(name, result, discarded)`` or
    ``(name, result, discarded, corridor)`` tuples (``corridor``: the
    panel's corridor mask, or None); ``size`` is each panel's long side and
    other keywords go to :func:`result_image`.
    """
    if not panels:
        raise InputError("render: comparison_image needs at least one panel")
    pics = []
    for panel in panels:
        name, res = panel[0], panel[1]
        extra = dict(kw)
        if len(panel) > 2:
            extra["discarded"] = panel[2]
        if len(panel) > 3:
            extra["corridor"] = panel[3]
        pics.append(result_image(scene, start, goal, res, title=name, size=size, **extra))
    width = sum(p.width for p in pics) + gap * (len(pics) - 1)
    height = max(p.height for p in pics)
    out = Image.new("RGB", (width, height), MARGIN_BG)
    x = 0
    for p in pics:
        out.paste(p, (x, 0))
        x += p.width + gap
    return out


# --------------------------------------------------------------------------
# encoding


def to_png_bytes(img: Image.Image) -> bytes:
    """PNG bytes of ``img`` with no metadata, so equal pixels give equal bytes."""
    clean = img.copy()
    # Drop img.info (dpi, gamma, text chunks, ICC profile): save() would write it.
    clean.info = {}
    buf = io.BytesIO()
    clean.save(buf, format="PNG", optimize=False, compress_level=6)
    return buf.getvalue()


def data_url(img: Image.Image) -> str:
    """``data:image/png;base64,...`` URL of ``img`` for an OpenAI-style image part."""
    return "data:image/png;base64," + base64.b64encode(to_png_bytes(img)).decode("ascii")
