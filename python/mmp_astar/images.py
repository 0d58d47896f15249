"""Occupancy images: a plain image map as an image viewer shows it (Pillow),
and the image a ROS map YAML names as map_server reads it (a PGM by the
core's reader, any other by Pillow; docs/design.md section 4)."""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager
from typing import Iterator, Optional, Tuple, Union

import numpy as np

from . import _core
from .errors import InputError

# The core's limits (cpp/include/mmp/limits.hpp), checked on the image header
# before any pixel is decoded: a small file can declare a huge image.
_MAX_SIDE = _core.MAX_SIDE
_MAX_CELLS = _core.MAX_CELLS

# Pillow's modes for one-channel images deeper than 8 bits (16-bit PNG and
# PGM; Pillow scales a PGM maxval to 0..65535): read at full depth, since
# ``convert("L")`` clips them (a wall of 1000 / 65535 would read as white).
_DEEP_GRAY_MODES = ("I", "I;16", "I;16B", "I;16L", "I;16N")
_ALPHA_MODES = ("LA", "La", "PA", "RGBA", "RGBa")
_GRAY_MODES = ("1", "L")


def quoted(value: str, limit: int = 60) -> str:
    """A value for an error message as the native readers show it
    (message_text.hpp ``quoted``): single-quoted, its UTF-8 bytes other than
    printable ASCII, backslash and quote as \\xNN, at most ``limit`` bytes."""
    out = []
    for i, c in enumerate(value.encode("utf-8", "surrogateescape")):
        if i == limit:
            out.append("...")
            break
        out.append(chr(c) if 0x20 <= c < 0x7F and c not in (0x27, 0x5C) else f"\\x{c:02x}")
    return "'" + "".join(out) + "'"


def native_path(path: str) -> Union[str, bytes]:
    """The path as the core takes it: pybind11 passes a str as UTF-8; a file
    name that is not UTF-8 (os gives it with surrogate escapes) goes as its
    own bytes, which std::string takes too."""
    try:
        path.encode("utf-8")
        return path
    except UnicodeEncodeError:
        return os.fsencode(path)


def _is_pgm(path: str) -> bool:
    """A PGM (P2 or P5) by its first bytes, whatever the file's name."""
    try:
        with open(path, "rb") as fh:
            return fh.read(2) in (b"P2", b"P5")
    except OSError:
        return False  # Pillow's path gives the one-line error


def check_regular_file(path: str) -> None:
    """A FIFO or a device would block the read forever, a folder is no map."""
    if "\0" in path:  # the system would read the name cut at the NUL
        raise InputError(f"{quoted(path, 4096)}: the file name holds a NUL byte")
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise InputError(f"{path}: cannot read file (No such file or directory)") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read file ({exc.strerror})") from None
    if stat.S_ISDIR(mode):
        raise InputError(f"{path}: is a directory, not a map file")
    if not stat.S_ISREG(mode):
        raise InputError(f"{path}: not a regular file")


@contextmanager
def _open_image(path: str) -> Iterator:
    """The Pillow image, its size checked against the map limits; every read
    failure inside the block becomes one InputError line."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    check_regular_file(path)
    try:
        with warnings.catch_warnings():
            # The size is checked below; Pillow's own warning would add lines to stderr.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                w, h = img.size
                if w > _MAX_SIDE or h > _MAX_SIDE or w * h > _MAX_CELLS:
                    raise InputError(
                        f"{path}: image of {w} x {h} pixels is over the map limits "
                        f"({_MAX_SIDE} per side, {_MAX_CELLS} cells)"
                    )
                if img.mode == "F" or (img.mode.startswith("I") and img.mode not in _DEEP_GRAY_MODES):
                    raise InputError(f"{path}: image mode {img.mode} is not supported for maps")
                yield img
    except InputError:
        raise
    except Image.DecompressionBombError:
        raise InputError(f"{path}: image is over the map limits ({_MAX_SIDE} per side, {_MAX_CELLS} cells)") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise InputError(f"{path}: not a readable image ({exc.__class__.__name__})") from None


def _deep_gray(img, path: str) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """A 16-bit gray image on the 0..255 scale (float64) and its alpha 0..255
    (float64; None unless a PNG tRNS names one transparent gray value)."""
    raw = np.asarray(img).astype(np.int64)
    if raw.size and (raw.min() < 0 or raw.max() > 65535):
        raise InputError(f"{path}: {img.mode} image with values outside 0..65535 is not a map this reader understands")
    t = img.info.get("transparency")
    alpha = np.where(raw == t, 0.0, 255.0) if isinstance(t, int) else None
    return raw / 257.0, alpha  # 65535 / 255: the same scale as 8-bit gray


def _has_alpha(img) -> bool:
    return img.mode in _ALPHA_MODES or "transparency" in img.info


def image_gray(path: str) -> np.ndarray:
    """A plain image map's gray levels [y, x] on the 0..255 scale (uint8, or
    float64 for 16-bit images), as an image viewer shows the image: alpha
    composited onto white (a drawing saved as black walls on a transparent
    background is walls on free space), then Pillow's luma for colour."""
    from PIL import Image

    with _open_image(path) as img:
        if img.mode in _DEEP_GRAY_MODES:
            gray, alpha = _deep_gray(img, path)
            return gray if alpha is None else (gray * alpha + 255.0 * (255.0 - alpha)) / 255.0
        if _has_alpha(img):
            white = Image.new("RGBA", img.size, (255, 255, 255, 255))
            return np.asarray(Image.alpha_composite(white, img.convert("RGBA")).convert("L"))
        return np.asarray(img.convert("L"))


def ros_image_levels(path: str, mode: str) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """(gray, opaque) for the image a ROS map YAML names, as map_server reads
    it: gray [y, x] float64 on the 0..255 scale is the mean of the colour
    channels (not Pillow's luma), with alpha (0 transparent .. 255 opaque)
    averaged in as a fourth channel in trinary mode; raw takes the colour
    mean rounded half up. opaque (bool [y, x], None when the image has no
    alpha) marks the pixels scale mode may classify: map_server reads the
    others as unknown. Gray images are their gray level; gray with alpha is
    R = G = B = gray; a palette is its colours (docs/design.md section 4).
    A PGM image is read by the core (pgm.hpp, as mmp_plan reads it), any
    other by Pillow."""
    check_regular_file(path)
    if _is_pgm(path):
        return _core.read_pgm_gray(native_path(path)), None
    with _open_image(path) as img:
        if img.mode in _DEEP_GRAY_MODES:
            colour_sum, alpha = _deep_gray(img, path)
            channels = 1
        elif img.mode in _GRAY_MODES and "transparency" not in img.info:
            return np.asarray(img.convert("L")).astype(np.float64), None
        elif img.mode in ("LA", "La") or (img.mode in _GRAY_MODES and "transparency" in img.info):
            la = np.asarray(img.convert("LA"))
            colour_sum, channels, alpha = la[..., 0].astype(np.float64), 1, la[..., 1].astype(np.float64)
        else:
            rgb = np.asarray(img.convert("RGBA" if _has_alpha(img) else "RGB"))
            colour_sum, channels = rgb[..., :3].sum(axis=2, dtype=np.uint16).astype(np.float64), 3
            alpha = rgb[..., 3].astype(np.float64) if rgb.shape[-1] == 4 else None
    mean = colour_sum / channels
    if mode == "trinary" and alpha is not None:
        # ROS 1 and Nav2 average alpha in with R, G, B (a gray level counts three times)
        return (mean * 3 + alpha) / 4, alpha == 255
    if mode == "raw" and channels == 3:
        mean = np.floor(mean + 0.5)  # Nav2 rounds the colour mean (ROS 1 truncates it)
    return mean, None if alpha is None else alpha == 255
