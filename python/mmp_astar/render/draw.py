"""Drawing primitives: the cell layer (NumPy, blown up exactly) and the shapes on it (ImageDraw)."""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np
from PIL import Image

from . import layout as _layout  # the font via the module: one seam (a test swaps in old Pillow's)
from .layout import (
    _HATCH_PERIOD,
    _HATCH_W,
    _NUMBER_PX,
    _STAR_INNER,
    _STAR_R,
    _TICK_PX,
    BLOCKED,
    FREE,
    GRID,
    IRREGULAR_EDGE,
    IRREGULAR_FILL,
    IRREGULAR_MARGIN,
    MARGIN_BG,
    RGB,
    ROBOT_ZONE,
    ROBOT_ZONE_HATCH,
    STAR,
    STAR_EDGE,
    TEXT,
    WALL,
    Cell,
    PixelLayout,
    _get,
    _scene_dims,
    _text_box,
    _text_centered,
    _tick_step,
)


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


def robot_zone(scene) -> Optional[np.ndarray]:
    """The cells free on the map that the scene's travel costs block (bool
    [y, x]): where a robot cannot enter, its inflated zone (a Scene whose grid
    carries a robot's costs: ``robot.costed_scene``); None when there is none."""
    grid = _get(scene, "grid", None)
    costs = getattr(grid, "costs", None)
    if costs is None:
        return None
    zone = ~np.isfinite(costs.values) & ~np.asarray(scene.occupancy, dtype=bool)
    return zone if zone.any() else None


def hatch_pixels(shape: Tuple[int, int], unit: float, left: int = 0, top: int = 0) -> np.ndarray:
    """bool (h, w): the pixels of the diagonal stripes (down to the right)
    over a canvas region at (left, top), stripes ``_HATCH_W`` wide every
    ``_HATCH_PERIOD`` px at the reference canvas (scaled by ``unit``)."""
    period = max(4, int(round(_HATCH_PERIOD * unit)))
    width = max(1, int(round(_HATCH_W * unit)))
    ys = np.arange(shape[0])[:, None] + top
    xs = np.arange(shape[1])[None, :] + left
    return (xs + ys) % period < width


def _canvas_from_cells(
    layout: PixelLayout, cells_rgb: np.ndarray, grid_step: int = 0, zone: Optional[np.ndarray] = None
) -> Image.Image:
    """Blow the per-cell colours up to the canvas by index lookup (fast, exact);
    ``zone``: cells drawn hatched (``robot_zone``), over their colour."""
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
    if zone is not None:
        inside = zone[row_of[:, None], col_of[None, :]]
        block[inside] = ROBOT_ZONE
        block[inside & hatch_pixels(inside.shape, layout.unit, layout.left, layout.top)] = ROBOT_ZONE_HATCH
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
    font = _layout._font(max(8, layout.px(_TICK_PX)))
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


def _draw_cross(draw, cx: float, cy: float, r: float, width: int) -> None:
    """The "blocked" mark: a red X over a star of radius ``r``, edged in white
    so that it shows on a black wall, a red obstacle and a yellow star alike."""
    a = r * 0.72
    arms = ([(cx - a, cy - a), (cx + a, cy + a)], [(cx - a, cy + a), (cx + a, cy - a)])
    for arm in arms:
        draw.line(arm, fill=FREE, width=width + 2 * max(1, width // 3))
    for arm in arms:
        draw.line(arm, fill=BLOCKED, width=width)


def _draw_star(
    draw,
    layout: PixelLayout,
    cell: Cell,
    *,
    number: Optional[int],
    fill: RGB = STAR,
    edge: RGB = STAR_EDGE,
    radius: Optional[float] = None,
    blocked: bool = False,
) -> None:
    """A waypoint's star (numbered when ``number`` is given); ``blocked``
    crosses it out (the cell is blocked: the search drops the waypoint)."""
    cx, cy = layout.point(*cell)
    r = layout.star_radius if radius is None else radius
    pts = _star_points(cx, cy, r)
    draw.polygon(pts, fill=fill)
    draw.line(pts + [pts[0]], fill=edge, width=max(1, min(layout.px(2), int(r // 4))), joint="curve")
    if blocked:
        _draw_cross(draw, cx, cy, r, max(2, int(round(r / 5))))
    if number is not None:
        text = str(number)
        # Shrink long numbers so they stay inside the inner pentagon.
        px = r * (_NUMBER_PX / _STAR_R) * (1.0 if len(text) <= 2 else 0.75)
        _text_centered(draw, cx, cy, text, _layout._font(max(8, int(round(px)))), TEXT, bold=1 if px >= 13 else 0)
