"""Map pictures: the two images the VLM sees, and search pictures for people.

Everything here is drawn with Pillow (plus NumPy for the cell layer), so the
output is exactly reproducible: same input, same pixels, same PNG bytes.

The canvas has a fixed long side (``size``, default 768 px) whatever the map
resolution, with the aspect ratio kept. Markers are sized in pixels, not
cells, so they stay visible on 400 x 240 maps as on 51 x 31 ones. A map with
more cells along its long side than ``size`` is drawn at one pixel per cell
instead: the canvas then grows to the map's size rather than merging cells
(merging would hide one-cell gaps the VLM must see).

The modules, one job each: ``layout`` (cells to pixels, palette, text),
``draw`` (the cell layer and the shapes), ``legend`` (legends under a picture), ``vlm`` (the VLM's two pictures),
``results`` (result and comparison pictures) and ``png`` (encoding).
"""

# The palette is public so that tests and callers can check pixels against it.
from .draw import robot_zone
from .layout import (  # noqa: F401 (the palette and types, public; __all__ lists the functions)
    BLOCKED,
    CLOSED,
    CORRIDOR,
    DISCARDED,
    DISCARDED_EDGE,
    FREE,
    GOAL,
    GRID,
    IRREGULAR_EDGE,
    IRREGULAR_FILL,
    IRREGULAR_MARGIN,
    MARGIN_BG,
    OPEN,
    PATH,
    RGB,
    ROBOT_ZONE,
    ROBOT_ZONE_HATCH,
    ROUTE,
    STAR,
    STAR_EDGE,
    START,
    TEXT,
    WALL,
    Cell,
    PixelLayout,
)
from .png import data_url, to_png_bytes
from .results import comparison_image, result_image, result_layout
from .vlm import ROBOT_ZONE_LABEL as ROBOT_ZONE_LABEL  # the legend's words (tests read them)
from .vlm import blocked_candidates, cell_to_pixel, vlm_canvas, vlm_images, vlm_layout

__all__ = [
    "PixelLayout",
    "vlm_layout",
    "vlm_canvas",
    "robot_zone",
    "result_layout",
    "cell_to_pixel",
    "blocked_candidates",
    "vlm_images",
    "result_image",
    "comparison_image",
    "to_png_bytes",
    "data_url",
]
