"""Pictures of searches for people: one result with its legend, and panels side by side."""

from __future__ import annotations

from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np
from PIL import Image, ImageDraw

from ..errors import InputError
from . import layout as _layout  # the font via the module: one seam (a test swaps in old Pillow's)
from .draw import _canvas_from_cells, _cell_colors, _draw_irregular, _draw_square, _draw_star
from .layout import (
    _NUMBER_PX,
    _PATH_W,
    CLOSED,
    CORRIDOR,
    DISCARDED,
    DISCARDED_EDGE,
    FREE,
    GOAL,
    IRREGULAR_FILL,
    IRREGULAR_MARGIN,
    MARGIN_BG,
    OPEN,
    PATH,
    STAR,
    START,
    TEXT,
    Cell,
    PixelLayout,
    _check_cell,
    _get,
    _scene_dims,
    _text_box,
    _text_centered,
)
from .legend import _draw_legend, _legend_lines, _line_h, _spacing, _title_px, legend_font


def _legend_items(
    n_closed: int,
    n_open: int,
    n_kept: int,
    discarded_n: int,
    n_corridor: int = 0,
    *,
    n_blocked: int = 0,
    irregular: Tuple[bool, bool] = (False, False),
) -> list:
    """The legend's entries; ``irregular``: (the map has irregular obstacles,
    some of them have a halo, cells blocked around the true shape)."""
    items = [("square", START, "start"), ("square", GOAL, "goal")]
    if irregular[0]:
        items.append(("cell", IRREGULAR_FILL, "irregular obstacle"))
    if irregular[1]:
        items.append(("cell", IRREGULAR_MARGIN, "its halo (cells its edge blocks)"))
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
    if n_blocked:
        items.append(("blocked", DISCARDED, f"on a blocked cell ({n_blocked})"))
    return items


def _metrics_text(result) -> str:
    if not _get(result, "found", bool(_get(result, "path"))):
        head = "no path found"
    else:
        head = f"length {float(_get(result, 'length', 0.0)):.2f}"
    return f"{head}   operations {int(_get(result, 'operations', 0))}   storage {int(_get(result, 'storage', 0))}"


def _irregular_kinds(scene) -> Tuple[bool, bool]:
    """(the map has irregular obstacles, one of them has a halo): a polygon's
    or circle's cells are drawn in the halo colour under its true shape."""
    obstacles = [ob for ob in _get(scene, "irregular_obstacles", None) or () if len(_get(ob, "cells", None) or ())]
    return bool(obstacles), any(_get(ob, "kind") != "mask" for ob in obstacles)


def _legend_plan(result, scene, kept: Sequence[Cell], dropped: Sequence[Cell], size: int, n_corridor: int = 0):
    """Legend entries wrapped into lines, with the font and spacing to draw them.
    A waypoint on a blocked cell counts as blocked, not as discarded."""
    n_blocked = len(_on_blocked(scene, [*kept, *dropped]))
    n_discarded = len(dropped) - len(_on_blocked(scene, dropped))
    font = legend_font(size)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    sw, gap, pad = _spacing(size)
    closed = set(map(tuple, _get(result, "closed_cells", None) or ()))
    opened = set(map(tuple, _get(result, "open_cells", None) or ())) - closed
    items = _legend_items(
        len(closed),
        len(opened),
        len(kept),
        n_discarded,
        n_corridor,
        n_blocked=n_blocked,
        irregular=_irregular_kinds(scene),
    )
    lines = _legend_lines(items, _metrics_text(result), font, sw, gap, size - 2 * pad, probe)
    return lines, font, sw, gap, pad


def _on_blocked(scene, points) -> List[Cell]:
    """The points on blocked cells (points inside the map)."""
    occ = np.asarray(scene.occupancy, dtype=bool)
    return [p for p in points if occ[p[1], p[0]]]


_MIN_STAR_R = 4.5  # pixels: below this a star is no longer seen as one


def _star_radii(layout: PixelLayout, points: Sequence[Cell]) -> List[float]:
    """Each star's radius: the layout's, or less where another star is near,
    so that two stars on adjacent cells stay apart (each within half the
    distance to its nearest neighbour less 1.5 px, and no less than
    _MIN_STAR_R); a star under _NUMBER_INSIDE_R has its number beside it."""
    r = layout.star_radius
    centres = [layout.point(*p) for p in points]
    radii = []
    for i, (x, y) in enumerate(centres):
        near = min(
            (((x - u) ** 2 + (y - v) ** 2) ** 0.5 for j, (u, v) in enumerate(centres) if j != i and (u, v) != (x, y)),
            default=float("inf"),
        )
        radii.append(min(r, max(_MIN_STAR_R, near / 2 - 1.5)))  # a pixel apart, edges included
    return radii


_NUMBER_INSIDE_R = 11.0  # pixels: a smaller star's number goes beside it


def _draw_side_number(draw, layout: PixelLayout, centre, r: float, text: str, centres) -> None:
    """A shrunk star's number beside it, on the side away from its nearest
    other star, black on a white edge (readable on any colour)."""
    x, y = centre
    others = [(u, v) for u, v in centres if (u, v) != (x, y)]
    u, v = min(others, key=lambda o: (o[0] - x) ** 2 + (o[1] - y) ** 2) if others else (x - 1, y + 1)
    d = max(((x - u) ** 2 + (y - v) ** 2) ** 0.5, 1e-9)
    font = _layout._font(max(10, int(round(layout.px(_NUMBER_PX) * 0.8))))
    x0, y0, x1, y1 = _text_box(draw, text, font)
    reach = r + 2 + 0.5 * max(x1 - x0, y1 - y0)
    cx, cy = x + (x - u) / d * reach, y + (y - v) / d * reach
    xy = (round(cx - (x0 + x1) / 2), round(cy - (y0 + y1) / 2))
    draw.text(xy, text, font=font, fill=TEXT, stroke_width=2, stroke_fill=FREE)


def _result_frame(w: int, h: int, size: int, title: Optional[str], legend_lines: int) -> PixelLayout:
    line_h = _line_h(size)
    top = int(round(_title_px(size) * 1.7)) if title else 0
    bottom = legend_lines * line_h + _spacing(size)[2]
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
    cells = _corridor_cells(scene, corridor)
    dropped = [_check_cell(w, h, p, "discarded waypoint") for p in discarded]
    kept = [_check_cell(w, h, p, "waypoint") for p in list(_get(result, "waypoints", None) or ())[1:-1]]
    n_corridor = 0 if cells is None else int(cells.sum())
    lines = _legend_plan(result, scene, kept, dropped, size, n_corridor)[0]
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
    yellow stars) and ``discarded`` waypoints as grey stars; a waypoint on a
    blocked cell is crossed out in red (the search drops it). Stars near each
    other shrink to stay apart. A legend names the marks and shades (the
    irregular obstacles and their halo too) and gives operations, storage and
    length. ``overlays=False`` leaves out path and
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
    blocked = set(_on_blocked(scene, kept + dropped))  # crossed out, whether kept or discarded
    lines, font, sw, gap, pad = _legend_plan(result, scene, kept, dropped, size, n_corridor)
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
        radii = _star_radii(layout, dropped + kept)
        for pt, r in zip(dropped, radii):
            cross = pt in blocked
            _draw_star(
                draw, layout, pt, number=None, fill=DISCARDED, edge=DISCARDED_EDGE, radius=r * 0.8, blocked=cross
            )
        small = []  # stars too small for their number inside
        for i, (pt, r) in enumerate(zip(kept, radii[len(dropped) :]), 1):
            inside = r >= _NUMBER_INSIDE_R
            _draw_star(draw, layout, pt, number=i if inside else None, radius=r, blocked=pt in blocked)
            if not inside:
                small.append((i, pt, r))
        centres = [layout.point(*p) for p in dropped + kept]
        for i, pt, r in small:  # after every star, so that no star covers a number
            _draw_side_number(draw, layout, layout.point(*pt), r, str(i), centres)

    if title:
        tfont = _layout._font(_title_px(size))
        _text_centered(draw, img.width / 2, layout.top / 2, title, tfont, TEXT)
    _draw_legend(draw, layout, lines, font, sw, gap, pad)
    return img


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
