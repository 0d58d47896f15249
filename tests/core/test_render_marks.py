"""Pixel tests of the pictures' marks for people: a waypoint on a blocked
cell crossed out (``mmp render`` and the plan picture), the result legend's
irregular obstacles and halo, and stars on adjacent cells kept apart.

The pictures are read back from their PNG files (Pillow, NumPy); where a
cell's pixel is needed it comes from the public layout functions
(``vlm_layout``, ``result_layout``), and the marks from their colours alone.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from mmp_astar import demo_scene_path, load_map, render, search

from run_helpers import mmp

DEMO = str(demo_scene_path())
BLOCKED_CELLS = [(20, 5), (40, 30)]  # inside the demo's walls (the README's old example)
FREE_CELL = (22, 42)
S, G = load_map(DEMO).query(0)[:2]  # the demo's query


def colour_mask(img: Image.Image, colour) -> np.ndarray:
    a = np.asarray(img.convert("RGB"))
    return np.all(a == np.array(colour, dtype=np.uint8), axis=2)


def near(mask: np.ndarray, xy, radius: float) -> int:
    """How many pixels of ``mask`` lie within ``radius`` of pixel ``xy``."""
    ys, xs = np.nonzero(mask)
    return int((np.hypot(xs - xy[0], ys - xy[1]) <= radius).sum())


@pytest.fixture(scope="module")
def demo():
    scene = load_map(DEMO)
    occ = np.asarray(scene.occupancy, bool)
    assert all(occ[y, x] for x, y in BLOCKED_CELLS) and not occ[FREE_CELL[1], FREE_CELL[0]]
    return scene


def test_mmp_render_crosses_out_candidates_on_blocked_cells(demo, tmp_path):
    out = tmp_path / "w.png"
    given = ";".join(f"{x},{y}" for x, y in [*BLOCKED_CELLS, FREE_CELL])
    proc = mmp("render", "--map", DEMO, "--waypoints", given, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "waypoint 1 (20, 5), 2 (40, 30)" in proc.stdout and "blocked" in proc.stdout
    img = Image.open(out)
    lay = render.vlm_layout(demo, legend=True)
    assert img.size == lay.canvas
    red = colour_mask(img, render.BLOCKED)
    r = lay.star_radius
    for cell in BLOCKED_CELLS:
        assert near(red, lay.cell_center(*cell), r) > 20, cell  # a cross over the star
    assert near(red, lay.cell_center(*FREE_CELL), r) == 0  # a free candidate: a plain star
    # The cross colour is nowhere else in the map, and in the legend line under it.
    in_map = red[: lay.top + lay.map_h]
    crosses = sum(near(in_map, lay.cell_center(*c), 1.4 * r) for c in BLOCKED_CELLS)  # arms reach r * 1.02
    assert int(in_map.sum()) == crosses
    assert red[lay.top + lay.map_h :].sum() > 0
    # The numbered star is still there under the cross.
    assert near(colour_mask(img, render.STAR), lay.cell_center(*BLOCKED_CELLS[0]), r) > 20


def test_mmp_render_of_free_candidates_is_the_vlms_picture(demo, tmp_path):
    out = tmp_path / "w.png"
    proc = mmp("render", "--map", DEMO, "--waypoints", f"{FREE_CELL[0]},{FREE_CELL[1]}", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "blocked" not in proc.stdout
    _, marked = render.vlm_images(demo, S, G, [FREE_CELL])
    got = np.asarray(Image.open(out).convert("RGB"))
    assert got.shape[:2] == (marked.height, marked.width)  # no legend line
    assert np.array_equal(got, np.asarray(marked))


def test_the_vlm_is_never_shown_the_cross(demo):
    # The pipeline's call (no mark_blocked): a blocked candidate is a plain star, as in the paper.
    _, marked = render.vlm_images(demo, S, G, BLOCKED_CELLS)
    assert not colour_mask(marked, render.BLOCKED).any()
    assert marked.size == render.vlm_layout(demo).canvas


def test_the_plan_picture_crosses_out_the_dropped_blocked_waypoints(demo, tmp_path):
    pic = tmp_path / "p.png"
    given = ";".join(f"{x},{y}" for x, y in [*BLOCKED_CELLS, FREE_CELL])
    proc = mmp("plan", "--map", DEMO, "--method", "llm-astar", "--waypoints", given, "--out-image", pic)
    assert proc.returncode == 0, proc.stderr
    img = Image.open(pic)
    red = colour_mask(img, render.BLOCKED)
    # Drawn from the same search: its layout places the cells.
    res = search(demo, S, G, waypoints=[*BLOCKED_CELLS, FREE_CELL], alpha=0.7)
    assert sorted(res.dropped_waypoints) == sorted(BLOCKED_CELLS)
    lay = render.result_layout(demo, res, title="llm-astar", discarded=res.dropped_waypoints)
    assert img.size == lay.canvas
    for cell in BLOCKED_CELLS:
        assert near(red, lay.cell_center(*cell), lay.star_radius) > 10, cell
    assert near(red, lay.cell_center(*FREE_CELL), lay.star_radius) == 0
    assert red[lay.top + lay.map_h :].sum() > 0  # the legend's entry


def legend_band(img: Image.Image, lay) -> Image.Image:
    return img.crop((0, lay.top + lay.map_h, img.width, img.height))


def test_the_result_legend_names_irregular_obstacles_and_their_halo(demo):
    assert demo.irregular_obstacles
    res = search(demo, S, G)
    img = render.result_image(demo, S, G, res)
    band = legend_band(img, render.result_layout(demo, res))
    assert colour_mask(band, render.IRREGULAR_FILL).sum() > 20
    assert colour_mask(band, render.IRREGULAR_MARGIN).sum() > 20
    # A map without irregular obstacles has neither entry.
    plain = load_map(DEMO)
    plain.irregular_obstacles = []
    img = render.result_image(plain, S, G, res)
    band = legend_band(img, render.result_layout(plain, res))
    assert not colour_mask(band, render.IRREGULAR_FILL).any()
    assert not colour_mask(band, render.IRREGULAR_MARGIN).any()


@pytest.mark.parametrize("size", [1400, 2048])
def test_stars_on_adjacent_cells_stay_apart(demo, size):
    # Sizes where a cell is 14 px or more: room for two stars of the least
    # radius (results._MIN_STAR_R) side by side; below it they touch.
    cells = [(22, 42), (23, 42), (23, 41), (24, 40)]  # free, side by side and diagonal
    occ = np.asarray(demo.occupancy, bool)
    assert not any(occ[y, x] for x, y in cells)
    res = search(demo, S, G, waypoints=cells, alpha=0.7)
    assert list(res.waypoints[1:-1]) == cells
    img = render.result_image(demo, S, G, res, size=size)
    lay = render.result_layout(demo, res, size=size)
    assert lay.scale >= 13.5
    # Each star (its yellow fill with its black edge and number) is a blob of
    # its own: the stars do not run into one another.
    a = np.asarray(img.convert("RGB"))
    yellow = colour_mask(img, render.STAR)
    ink = yellow | (a.sum(axis=2) < 60)
    ink[lay.top + lay.map_h :] = False
    labels, _ = ndimage.label(ink, structure=np.ones((3, 3), bool))
    owners = []
    for c in cells:
        cx, cy = lay.cell_center(*c)
        window = labels[cy - 2 : cy + 3, cx - 2 : cx + 3]
        ids = set(window[window > 0].ravel().tolist())
        assert len(ids) == 1, (c, ids)  # the star's middle is ink of one blob
        owners.append(ids.pop())
    assert len(set(owners)) == len(cells), owners
    for blob in set(owners):  # and no blob reaches a wall: the stars stand clear
        assert (labels == blob).sum() < (2 * lay.star_radius) ** 2


def test_a_shrunk_star_has_its_number_beside_it(demo):
    # At 1100 px a demo cell is 11 px: two stars side by side (apart) are
    # too small for a number inside, so each number stands beside its star,
    # on a white edge: a blob of ink of its own, near the star, touching none.
    cells = [(8, 8), (9, 8)]
    occ = np.asarray(demo.occupancy, bool)
    assert not occ[3:14, 3:15].any()  # open space: no wall ink nearby
    res = search(demo, S, G, waypoints=cells, alpha=0.7)
    assert list(res.waypoints[1:-1]) == cells
    img = render.result_image(demo, S, G, res, size=1100)
    lay = render.result_layout(demo, res, size=1100)
    assert 10.5 < lay.scale < 12
    a = np.asarray(img.convert("RGB"))
    ink = colour_mask(img, render.STAR) | (a.sum(axis=2) < 60)
    ink[lay.top + lay.map_h :] = False
    labels, _ = ndimage.label(ink, structure=np.ones((3, 3), bool))
    stars = set()
    for c in cells:
        cx, cy = lay.cell_center(*c)
        stars.add(int(labels[cy, cx]))
    assert 0 not in stars and len(stars) == 2
    reach = 4 * lay.scale + 20  # pixels from a star's centre where its number may stand
    numbers = set()
    for c in cells:
        cx, cy = lay.cell_center(*c)
        window = labels[int(cy - reach) : int(cy + reach), int(cx - reach) : int(cx + reach)]
        near_ids = set(window[window > 0].ravel().tolist()) - stars
        assert near_ids, c  # some ink beside the star that is not a star
        numbers |= near_ids
    for n in numbers:
        ys, xs = np.nonzero(labels == n)
        assert np.ptp(ys) <= 24 and np.ptp(xs) <= 24  # digit-sized, standing alone
    assert len(numbers) >= 2


def test_the_clean_image_of_blocked_candidates_is_the_vlms_clean_picture(demo, tmp_path):
    out = tmp_path / "c.png"
    given = ";".join(f"{x},{y}" for x, y in BLOCKED_CELLS)
    proc = mmp("render", "--map", DEMO, "--waypoints", given, "--kind", "clean", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "crossed out" not in proc.stdout
    clean, _ = render.vlm_images(demo, S, G, BLOCKED_CELLS)
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), np.asarray(clean))
