"""Pixel tests for mmp_astar.render: what the VLM and users see."""

from __future__ import annotations

import base64
import importlib.util
import io
import math
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from mmp_astar import render
from mmp_astar.errors import InputError

# --------------------------------------------------------------------------
# helpers


def bordered(w, h, horizontal=(), vertical=(), irregular=()):
    """Scene duck type: border blocked, [y, x0, x1] / [x, y0, y1] barriers inclusive."""
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for y, x0, x1 in horizontal:
        occ[y, x0 : x1 + 1] = True
    for x, y0, y1 in vertical:
        occ[y0 : y1 + 1, x] = True
    for ob in irregular:
        for x, y in ob.cells:
            occ[y, x] = True
    return SimpleNamespace(width=w, height=h, occupancy=occ, irregular_obstacles=list(irregular))


def circle(cx, cy, r):
    cells = [
        (x, y)
        for y in range(int(cy - r) - 1, int(cy + r) + 2)
        for x in range(int(cx - r) - 1, int(cx + r) + 2)
        if max(abs(x - cx) - 0.5, 0) ** 2 + max(abs(y - cy) - 0.5, 0) ** 2 <= r * r
    ]
    return SimpleNamespace(kind="circle", center=(cx, cy), radius=r, cells=cells)


def px(img, xy):
    return img.getpixel((int(xy[0]), int(xy[1])))[:3]


def dark_count(img, box):
    a = np.asarray(img.crop(box).convert("RGB"), dtype=np.int32)
    return int((a.sum(axis=2) < 200).sum())


# The LLM-A* dataset's map 0 (51 x 31), hand-copied.
SMALL = dict(w=51, h=31, horizontal=[[10, 0, 25], [15, 30, 50]], vertical=[[25, 10, 22]])
START, GOAL = (5, 5), (20, 20)
CANDS = [(12, 6), (28, 8), (40, 22)]


@pytest.fixture(scope="module")
def small():
    s = SMALL
    return bordered(s["w"], s["h"], s["horizontal"], s["vertical"])


@pytest.fixture(scope="module")
def small_images(small):
    return render.vlm_images(small, START, GOAL, CANDS)


# --------------------------------------------------------------------------
# VLM images


def test_cell_colours_at_pixel_centres(small, small_images):
    clean, marked = small_images
    lay = render.vlm_layout(small)
    for img in (clean, marked):
        assert px(img, lay.cell_center(20, 10)) == render.WALL  # horizontal barrier
        assert px(img, lay.cell_center(25, 15)) == render.WALL  # vertical barrier
        assert px(img, lay.cell_center(0, 0)) == render.WALL  # border
        assert px(img, lay.cell_center(45, 28)) == render.FREE
        assert px(img, lay.cell_center(*START)) == render.START
        assert px(img, lay.cell_center(*GOAL)) == render.GOAL
    # Stars only in the second image; a point in the star's top arm is yellow.
    r = lay.star_radius
    for c in CANDS:
        cx, cy = lay.cell_center(*c)
        assert px(marked, (cx, cy - 0.6 * r)) == render.STAR
        assert px(clean, (cx, cy - 0.6 * r)) == render.FREE
    # The route is blue between candidate 3 (40, 22) and the goal (20, 20), away from the stars.
    mid = lay.point(30, 21)
    assert px(marked, mid) == render.ROUTE
    assert px(clean, mid) == render.FREE


def test_cell_to_pixel_matches_layout(small):
    lay = render.vlm_layout(small)
    assert render.cell_to_pixel(small, 7, 9) == lay.cell_center(7, 9)
    # Cells tile the map: edges strictly increase, each cell at least a pixel.
    assert np.all(np.diff(lay.x_edges) >= 1) and np.all(np.diff(lay.y_edges) >= 1)
    assert lay.x_edges[-1] - lay.x_edges[0] == lay.map_w
    x0, y0, x1, y1 = lay.cell_box(3, 4)
    cx, cy = lay.cell_center(3, 4)
    assert x0 <= cx <= x1 and y0 <= cy <= y1


def test_star_holds_its_number(small, small_images):
    clean, marked = small_images
    lay = render.vlm_layout(small)
    half = int(0.3 * lay.star_radius)
    for c in CANDS:
        cx, cy = lay.cell_center(*c)
        box = (cx - half, cy - half, cx + half + 1, cy + half + 1)
        assert dark_count(marked, box) >= 8, f"no digit ink in star at {c}"
        assert dark_count(clean, box) == 0
    # Different numbers draw different ink at the same place: swap two candidates.
    _, swapped = render.vlm_images(small, START, GOAL, [CANDS[1], CANDS[0], CANDS[2]])
    cx, cy = lay.cell_center(*CANDS[0])
    box = (cx - half, cy - half, cx + half + 1, cy + half + 1)
    assert marked.crop(box).tobytes() != swapped.crop(box).tobytes()


def test_two_digit_numbers_present(small):
    cands = [(6 + 4 * i, 3) for i in range(11)]  # ids 1..11 along row 3
    _, marked = render.vlm_images(small, START, GOAL, cands)
    lay = render.vlm_layout(small)
    cx, cy = lay.cell_center(*cands[10])
    half = int(0.35 * lay.star_radius)
    assert dark_count(marked, (cx - half, cy - half, cx + half + 1, cy + half + 1)) >= 12


@pytest.mark.parametrize("w,h", [(51, 31), (400, 240), (30, 50), (10, 10)])
def test_canvas_long_side_fixed(w, h):
    scene = bordered(w, h)
    clean, marked = render.vlm_images(scene, (2, 2), (w - 3, h - 3), [(w // 2, h // 2)])
    assert clean.size == marked.size
    assert max(clean.size) == 768
    assert abs(clean.width / clean.height - w / h) < 0.05
    # Markers are sized in pixels: the same start square on every map size above 10 x 10.
    lay = render.vlm_layout(scene)
    if lay.scale < 16:
        assert lay.square == 16


def test_size_option_and_tiny_cells():
    scene = bordered(400, 240)
    clean, _ = render.vlm_images(scene, (2, 2), (390, 230), [], size=512)
    assert clean.size == (512, 307)
    # Fewer pixels than cells: the canvas grows to one pixel per cell.
    clean, _ = render.vlm_images(scene, (2, 2), (390, 230), [], size=200)
    assert clean.size == (400, 240)
    lay = render.vlm_layout(scene, size=200)
    assert lay.scale == 1.0
    assert px(clean, lay.cell_center(0, 120)) == render.WALL
    assert px(clean, lay.cell_center(1, 120)) == render.FREE


def test_big_map_pixels(small):
    scene = bordered(400, 240, horizontal=[[120, 0, 300]], vertical=[[350, 20, 239]])
    cands = [(100, 60), (320, 200)]
    clean, marked = render.vlm_images(scene, (10, 10), (390, 230), cands)
    lay = render.vlm_layout(scene)
    assert px(clean, lay.cell_center(150, 120)) == render.WALL
    assert px(clean, lay.cell_center(350, 100)) == render.WALL
    assert px(clean, lay.cell_center(200, 60)) == render.FREE
    r = lay.star_radius
    for c in cands:
        cx, cy = lay.cell_center(*c)
        assert px(marked, (cx, cy - 0.6 * r)) == render.STAR


def test_ticks_keep_canvas_and_cells(small):
    clean, marked = render.vlm_images(small, START, GOAL, CANDS, ticks=True)
    lay = render.vlm_layout(small, ticks=True)
    assert max(clean.size) == 768 and clean.size == lay.canvas
    assert lay.left > 0 and lay.top > 0
    assert px(clean, lay.cell_center(45, 28)) == render.FREE
    assert px(clean, lay.cell_center(20, 10)) == render.WALL
    # Labels in the top and left margins, a light grid line on free cells.
    assert dark_count(clean, (lay.left, 0, clean.width, lay.top - 1)) > 20
    assert dark_count(clean, (0, lay.top, lay.left - 1, clean.height)) > 20
    x0, y0, _, _ = lay.cell_box(45, 28)
    assert px(clean, (x0, y0 + 3)) == render.GRID
    plain, _ = render.vlm_images(small, START, GOAL, CANDS)
    assert plain.size != clean.size or plain.tobytes() != clean.tobytes()


def test_irregular_obstacles_red():
    circ = circle(35.0, 22.0, 4.0)
    poly = SimpleNamespace(
        kind="polygon",
        vertices=[(8.0, 18.0), (16.0, 17.0), (14.0, 26.0)],
        center=(12.7, 20.3),
        cells=[(x, y) for y in range(17, 27) for x in range(8, 17)],
    )
    mask = SimpleNamespace(kind="mask", center=(45.0, 6.0), cells=[(x, y) for y in range(4, 9) for x in range(43, 48)])
    scene = bordered(51, 31, irregular=[circ, poly, mask])
    clean, marked = render.vlm_images(scene, (3, 3), (25, 28), [])
    lay = render.vlm_layout(scene)
    assert px(clean, lay.cell_center(35, 22)) == render.IRREGULAR_FILL
    assert px(clean, lay.cell_center(13, 20)) == render.IRREGULAR_FILL
    assert px(clean, lay.cell_center(45, 6)) == render.IRREGULAR_FILL
    # A rasterised cell outside the true triangle shows the margin colour.
    assert px(clean, lay.cell_center(9, 25)) == render.IRREGULAR_MARGIN
    # Dashed contour: on a ring at the circle's radius, some pixels but far from all.
    cx, cy = lay.point(35, 22)
    rr = 4.0 * lay.scale
    angles = np.linspace(0, 2 * math.pi, 360, endpoint=False)
    inked = [
        any(
            px(clean, (cx + (rr + d) * math.cos(t), cy + (rr + d) * math.sin(t))) == render.IRREGULAR_EDGE
            for d in (-2, -1, 0, 1, 2)
        )
        for t in angles
    ]
    assert 0.3 < sum(inked) / len(inked) < 0.85
    # The mask's outline runs along its cells' boundary.
    x0, y0, x1, y1 = lay.cell_box(43, 4)
    top_edge = [px(clean, (x, y0)) for x in range(x0, lay.cell_box(47, 4)[2])]
    assert render.IRREGULAR_EDGE in top_edge and render.IRREGULAR_FILL in top_edge


def test_bad_points_raise(small):
    with pytest.raises(InputError):
        render.vlm_images(small, (60, 5), GOAL, [])
    with pytest.raises(ValueError):
        render.vlm_images(small, START, GOAL, [(3, -1)])
    bad = SimpleNamespace(width=10, height=10, occupancy=np.zeros((5, 10), bool), irregular_obstacles=[])
    with pytest.raises(InputError):
        render.vlm_images(bad, (1, 1), (2, 2), [])


# --------------------------------------------------------------------------
# encoding


def test_png_deterministic(small):
    a = render.to_png_bytes(render.vlm_images(small, START, GOAL, CANDS)[1])
    b = render.to_png_bytes(render.vlm_images(small, START, GOAL, CANDS)[1])
    assert a == b
    assert a[:8] == b"\x89PNG\r\n\x1a\n"
    for chunk in (b"tIME", b"tEXt", b"iTXt", b"zTXt", b"pHYs"):
        assert chunk not in a
    img = render.vlm_images(small, START, GOAL, CANDS)[1]
    img.info["dpi"] = (300, 300)  # metadata on the image must not leak into the bytes
    assert render.to_png_bytes(img) == a


def test_data_url_round_trip(small_images):
    clean, _ = small_images
    url = render.data_url(clean)
    head, b64 = url.split(",", 1)
    assert head == "data:image/png;base64"
    raw = base64.b64decode(b64, validate=True)
    back = Image.open(io.BytesIO(raw))
    back.load()
    assert back.format == "PNG" and back.size == clean.size
    assert back.convert("RGB").tobytes() == clean.tobytes()


# --------------------------------------------------------------------------
# result pictures


def fake_result(closed, opened, path=(), waypoints=(START, GOAL)):
    return SimpleNamespace(
        found=bool(path),
        path=list(path),
        waypoints=list(waypoints),
        operations=123,
        storage=456,
        expansions=len(closed),
        length=float(len(path)),
        closed_cells=list(closed),
        open_cells=list(opened),
    )


def shaded_counts(img, lay, w, h):
    counts = {render.CLOSED: 0, render.OPEN: 0}
    for y in range(h):
        for x in range(w):
            c = px(img, lay.cell_center(x, y))
            if c in counts:
                counts[c] += 1
    return counts


def test_result_shading_counts(small):
    closed = [(x, y) for y in range(2, 9) for x in range(2, 14)]
    opened = [(14, y) for y in range(2, 9)] + [(x, 9) for x in range(2, 15)]
    res = fake_result(closed, opened, path=[(x, 5) for x in range(5, 14)])
    img = render.result_image(small, START, GOAL, res, overlays=False)
    lay = render.result_layout(small, res)
    assert img.size == lay.canvas and max(img.size) <= 768
    counts = shaded_counts(img, lay, small.width, small.height)
    assert counts[render.CLOSED] == len(closed) == res.expansions
    assert counts[render.OPEN] == len(opened)


def test_result_overlays_and_legend(small):
    closed = [(x, y) for y in range(2, 9) for x in range(2, 14)]
    path = [(5, 5), (6, 6), (7, 7), (8, 8), (9, 9), (10, 9), (11, 9)]
    wps = [START, (12, 6), (30, 5), GOAL]
    res = fake_result(closed, [], path=path, waypoints=wps)
    img = render.result_image(small, START, GOAL, res, title="MMP-A*", discarded=[(40, 25)])
    lay = render.result_layout(small, res, title="MMP-A*", discarded=[(40, 25)])
    assert img.size == lay.canvas
    assert lay.top > 0
    assert px(img, lay.cell_center(*START)) == render.START
    assert px(img, lay.cell_center(*GOAL)) == render.GOAL
    assert px(img, lay.point(7, 7)) == render.PATH
    r = lay.star_radius
    for c in wps[1:-1]:
        cx, cy = lay.cell_center(*c)
        assert px(img, (cx, cy - 0.6 * r)) == render.STAR
    cx, cy = lay.cell_center(40, 25)
    assert px(img, (cx, cy - 0.3 * r)) == render.DISCARDED
    # Title strip and legend (metrics text) hold ink.
    assert dark_count(img, (0, 0, img.width, lay.top)) > 20
    assert dark_count(img, (0, lay.top + lay.map_h + 1, img.width, img.height)) > 100


def test_result_not_found_and_no_sets(small):
    res = SimpleNamespace(
        found=False, path=[], waypoints=[START, GOAL], operations=10, storage=20, expansions=5, length=0.0
    )
    img = render.result_image(small, START, GOAL, res, size=400)
    assert max(img.size) <= 400
    lay = render.result_layout(small, res, size=400)
    assert img.size == lay.canvas
    assert shaded_counts(img, lay, small.width, small.height)[render.CLOSED] == 0


def test_comparison_panels(small):
    a = fake_result([(x, 3) for x in range(2, 30)], [], path=[(5, 5), (6, 5)])
    b = fake_result([(x, 3) for x in range(2, 10)], [], path=[(5, 5), (6, 5)], waypoints=[START, (12, 6), GOAL])
    panels = [("A*", a), ("LLM-A*", b), ("MMP-A*", b, [(30, 5)])]
    img = render.comparison_image(small, START, GOAL, panels, size=400, gap=10)
    single = render.result_image(small, START, GOAL, a, title="A*", size=400)
    assert img.width == 3 * single.width + 2 * 10
    assert img.height >= single.height
    # The first panel is the A* picture itself.
    assert img.crop((0, 0, single.width, single.height)).tobytes() == single.tobytes()
    with pytest.raises(InputError):
        render.comparison_image(small, START, GOAL, [])


# --------------------------------------------------------------------------
# against the native search, once it exists

HAVE_CORE = importlib.util.find_spec("mmp_astar._core") is not None


@pytest.mark.skipif(not HAVE_CORE, reason="mmp_astar._core not built")
def test_shading_matches_search_expansions(small):
    import mmp_astar

    res = mmp_astar.search(small.occupancy, START, GOAL, waypoints=[(12, 6), (28, 8)], alpha=0.7, record_sets=True)
    assert res.found
    img = render.result_image(small, START, GOAL, res, overlays=False)
    lay = render.result_layout(small, res)
    counts = shaded_counts(img, lay, small.width, small.height)
    assert counts[render.CLOSED] == res.expansions == len(set(map(tuple, res.closed_cells)))


def test_bitmap_font_fallback(small, monkeypatch):
    """Old Pillow (< 10.1) only has the fixed bitmap font; numbers must still show."""
    from PIL import ImageFont

    if not hasattr(ImageFont, "load_default_imagefont"):
        pytest.skip("this Pillow has no separate bitmap default font")
    bitmap = ImageFont.load_default_imagefont()
    monkeypatch.setattr(render.layout, "_font", lambda px: bitmap)
    _, marked = render.vlm_images(small, START, GOAL, CANDS)
    lay = render.vlm_layout(small)
    half = int(0.3 * lay.star_radius)
    cx, cy = lay.cell_center(*CANDS[0])
    assert dark_count(marked, (cx - half, cy - half, cx + half + 1, cy + half + 1)) >= 4
    res = fake_result([(3, 3)], [], waypoints=[START, (12, 6), GOAL])
    assert render.result_image(small, START, GOAL, res, title="A*").width > 0


def test_result_tall_map_layout():
    """Height-limited map with a wrapped legend: result_layout still finds the cells."""
    scene = bordered(30, 50, horizontal=[[20, 0, 18]])
    closed = [(x, y) for y in range(21, 40) for x in range(2, 20)]
    res = fake_result(closed, [(20, 21), (20, 22)], path=[(3, 3), (4, 4)], waypoints=[(3, 3), (10, 10), (25, 45)])
    img = render.result_image(
        scene, (3, 3), (25, 45), res, title="LLM-A*", discarded=[(5, 30)], size=300, overlays=False
    )
    lay = render.result_layout(scene, res, title="LLM-A*", discarded=[(5, 30)], size=300)
    assert img.size == lay.canvas and img.height == 300
    counts = shaded_counts(img, lay, 30, 50)
    assert counts[render.CLOSED] == len(closed) and counts[render.OPEN] == 2
