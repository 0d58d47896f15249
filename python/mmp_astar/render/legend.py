"""Legends under a picture: entries wrapped into lines, and their drawing.

An entry is ``(kind, colour, label)``; kinds: ``square`` (start, goal),
``cell`` (a shaded cell), ``line`` (the path), ``star`` (a waypoint),
``blocked`` (a waypoint star crossed out: its cell is blocked), ``hatch``
(a hatched cell: the robot's inflated zone) and ``text`` (the metrics line,
no icon).
"""

from __future__ import annotations

from typing import Any, List, Tuple

import numpy as np

from . import layout as _layout  # the font via the module: one seam (a test swaps in old Pillow's)
from .draw import _draw_cross, _star_points, hatch_pixels
from .layout import (
    _LEGEND_PX,
    _PATH_W,
    _REF,
    _TITLE_PX,
    DISCARDED_EDGE,
    ROBOT_ZONE_HATCH,
    STAR,
    STAR_EDGE,
    TEXT,
    WALL,
    PixelLayout,
    _text_box,
)


def _legend_px(size: int) -> int:
    return max(10, int(round(_LEGEND_PX * size / _REF)))


def _title_px(size: int) -> int:
    return max(12, int(round(_TITLE_PX * size / _REF)))


def _line_h(size: int) -> int:
    """The height of one legend line."""
    return int(round(_legend_px(size) * 1.6))


def _spacing(size: int) -> Tuple[int, int, int]:
    """(icon side, gap between entries, pad around the legend) in pixels."""
    unit = size / _REF
    return max(9, int(round(14 * unit))), max(10, int(round(18 * unit))), max(6, int(round(8 * unit)))


def _legend_lines(items, metrics: str, font, sw: int, gap: int, max_w: int, draw) -> list:
    """Greedy wrap of legend entries into lines no wider than ``max_w``; the
    ``metrics`` text (if any) on a line of its own after them."""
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
    if metrics:
        lines.append([(("text", TEXT, metrics), 0)])
    return lines


def _draw_legend(draw, layout: PixelLayout, lines, font, sw: int, gap: int, pad: int) -> None:
    """The lines under the map (the layout's bottom margin holds them)."""
    line_h = _line_h(layout.size)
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
            elif kind == "hatch":
                draw.rectangle(box, fill=color, outline=DISCARDED_EDGE)
                stripes = hatch_pixels((box[3] - box[1] - 1, box[2] - box[0] - 1), layout.unit, box[0] + 1, box[1] + 1)
                for yy, xx in zip(*np.nonzero(stripes)):
                    draw.point((box[0] + 1 + int(xx), box[1] + 1 + int(yy)), fill=ROBOT_ZONE_HATCH)
            elif kind == "line":
                draw.line([(x, cy), (x + sw - 1, cy)], fill=color, width=layout.px(_PATH_W))
            elif kind in ("star", "blocked"):
                pts = _star_points(x + sw / 2, cy, sw / 2 + 1)
                draw.polygon(pts, fill=color)
                edge = STAR_EDGE if color == STAR else DISCARDED_EDGE
                draw.line(pts + [pts[0]], fill=edge, width=1)
                if kind == "blocked":
                    _draw_cross(draw, x + sw / 2, cy, sw / 2 + 1, max(2, sw // 5))
            x0, y0, x1, y1 = _text_box(draw, label, font)
            draw.text((x + sw + gap // 2, round(cy - (y0 + y1) / 2)), label, font=font, fill=TEXT)
            x += iw + gap
        y += line_h


def legend_font(size: int):
    return _layout._font(_legend_px(size))
