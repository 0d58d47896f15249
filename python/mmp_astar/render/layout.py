"""Cells to pixels, the palette and the text helpers every picture shares.

Conventions (docs/design.md section 3): cell ``(x, y)`` is the unit square centred at
``(x, y)`` in continuous map coordinates, x to the right, y downward, row 0 at
the top of the image, like the ``[y, x]`` occupancy array.

One :class:`PixelLayout` maps cells and continuous points to pixels; every drawing
function, and the tests, go through it.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Tuple

import numpy as np
from PIL import ImageDraw, ImageFont

from ..errors import InputError
from ..search import as_point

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
BLOCKED: RGB = (255, 0, 0)  # the cross over a waypoint on a blocked cell (no other mark uses it)
GRID: RGB = (215, 215, 215)
# The cells a robot cannot enter though the map leaves them free (its inflated
# zone, from the scene's travel costs): a light grey hatched with a dark one,
# unlike any wall, region or mark.
ROBOT_ZONE: RGB = (205, 205, 205)
ROBOT_ZONE_HATCH: RGB = (110, 110, 110)
_HATCH_PERIOD = 8.0  # px between stripes at the reference canvas
_HATCH_W = 2.0  # stripe width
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


def _get(obj, name, default=None):
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _check_cell(w: int, h: int, p, what: str) -> Cell:
    x, y = as_point(p, f"render: {what}")
    if not (0 <= x < w and 0 <= y < h):
        raise InputError(f"render: {what} {(x, y)} is outside the {w} x {h} map")
    return (x, y)
