"""Saved costmaps as travel costs: ``--costs FILE`` of `mmp plan`
(docs/design.md section 14.3).

A costmap image holds Nav2's 0..255 cell costs, one pixel per map cell, row 0
the image's top row as in the map's own image: 254 (lethal) and 253
(inscribed) block, 255 (unknown) blocks unless ``unknown="free"`` (then it
costs 1), 0 (free) costs 1 and 1..252 cost ``1 + cost_travel_multiplier * c /
252`` (Smac 2D). An 8-bit PGM is read by the native core (mmp_plan reads it
the same way), a PNG by Pillow (8-bit gray only) and converted by the core's
rule. A ``.npy`` holds float travel costs as they are (float32 or float64,
finite values >= 1, ``inf`` to block), read by the core's bounded reader
(mmp/npy_costs.hpp), mmp_plan's too.
"""

from __future__ import annotations

import os
from typing import Optional, Tuple

import numpy as np

from . import _core
from .errors import InputError
from .images import check_regular_file, native_path

# The map readers' file cap (cpp/include/mmp/limits.hpp kMaxFileBytes), checked on the size before reading.
MAX_COSTS_BYTES = _core.MAX_FILE_BYTES
COSTMAP_EXTENSIONS = (".pgm", ".png", ".npy")


def _check_file(path: str) -> None:
    check_regular_file(path)
    size = os.stat(path).st_size
    if size > MAX_COSTS_BYTES:
        raise InputError(f"{path}: file is larger than the limit of {MAX_COSTS_BYTES} bytes")


def costmap_values(path: str) -> np.ndarray:
    """A saved costmap image's 0..255 values, uint8 [y, x]: an 8-bit PGM
    (P2/P5, maxval 255) through the core, a PNG of mode L through Pillow.
    InputError, one line, for any other file or depth."""
    ext = os.path.splitext(path)[1].lower()
    _check_file(path)
    if ext == ".pgm":
        return _core.read_costmap_pgm(native_path(path))
    if ext != ".png":
        raise InputError(f"{path}: a costmap image is an 8-bit .pgm or .png")
    from .images import _open_image

    with _open_image(path) as img:
        if img.mode != "L":
            raise InputError(f"{path}: a costmap is an 8-bit gray image (values 0..255), this PNG has mode {img.mode}")
        return np.asarray(img, dtype=np.uint8).copy()


def value_meaning(value: int) -> str:
    """What a costmap value means to Nav2: free, inflated, inscribed, lethal or unknown."""
    return _core.costmap_value_meaning(value)


def read_costs(
    path: str, shape: Tuple[int, int], *, cost_travel_multiplier: Optional[float] = None, unknown: str = "blocked"
) -> np.ndarray:
    """The travel costs [y, x] a costmap file gives a map of ``shape`` (H, W):
    float32 from an image (the rule above; ``cost_travel_multiplier``, Smac
    2D's 2 by default), or a .npy's values (which take no multiplier).
    InputError, one line, for a file of another size, depth or kind."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in COSTMAP_EXTENSIONS:
        raise InputError(f"{path}: --costs reads a costmap image (.pgm, .png) or a .npy of travel costs")
    if ext == ".npy":
        if cost_travel_multiplier is not None:
            raise InputError(
                "--cost-travel-multiplier scales a costmap image's values; a .npy holds travel costs already"
            )
        _check_file(path)
        return _core.read_npy_costs(native_path(path), shape[1], shape[0])
    values = costmap_values(path)
    if values.shape != shape:
        raise InputError(
            f"{path}: the costmap is {values.shape[1]} x {values.shape[0]} cells, the map is {shape[1]} x {shape[0]}"
        )
    m = 2.0 if cost_travel_multiplier is None else cost_travel_multiplier
    return _core.costmap_travel_costs(values, m, unknown)
