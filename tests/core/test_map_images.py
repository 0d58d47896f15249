"""Images as maps: colour and alpha in a ROS map's image as map_server reads
them, plain PNG maps as an image viewer shows them, and the move rule of
robot maps (docs/design.md section 4).

Expected cells are worked out by hand from the rules, read in ROS 1's
map_server/src/image_loader.cpp (ros-planning/navigation at f9a4a95) and
Nav2's nav2_map_server/src/map_io.cpp (ros-navigation/navigation2 at
000b462):
- the pixel's value v is the mean of its colour channels (not a luma);
  in trinary mode alpha (0 transparent .. 255 opaque) is averaged in as a
  fourth channel; a gray pixel with alpha is R = G = B = gray;
- p = (255 - v) / 255; occupied when p > occupied_thresh (0.65), free when
  p < free_thresh (0.196), else unknown;
- scale mode: v is the mean of R, G, B; a pixel not fully opaque is
  unknown (Nav2); raw: the colour mean rounded half up (Nav2).
A plain image is composited onto white (out = c a / 255 + 255 (1 - a / 255)),
then dark (< 128) is blocked.
"""

import json

import numpy as np
import pytest
from PIL import Image

from mmp_astar import InputError
from mmp_astar.maps import load_map

from ros_map_files import run_plan, write_map
from run_helpers import mmp

B, F, U = "B", ".", "?"


def classify(path):
    """B / . / ? per cell: the map loaded with unknown blocked and unknown free."""
    blocked, free = load_map(path).occupancy.tolist(), load_map(path, unknown="free").occupancy.tolist()
    return ["".join(B if b and f else U if b else F for b, f in zip(rb, rf)) for rb, rf in zip(blocked, free)]


def ros_png(tmp_path, img: Image.Image, yaml_lines=(), name="colour"):
    img.save(tmp_path / f"{name}.png")
    (tmp_path / f"{name}.yaml").write_text(f"image: {name}.png\n" + "".join(f"{line}\n" for line in yaml_lines))
    return str(tmp_path / f"{name}.yaml")


def row_image(mode, pixels):
    img = Image.new(mode, (len(pixels), 1))
    img.putdata(pixels)
    return img


# ------------------------------------------------------------------ ROS: colour channels averaged


def test_colour_is_the_channel_mean_not_luma(tmp_path):
    # yellow (255, 255, 0): v = 170, p = 1/3: unknown (luma 226 would be free);
    # green (0, 255, 0): v = 85, p = 2/3 > 0.65: occupied (luma 150 would be unknown);
    # red (255, 0, 0): v = 85: occupied; white free; (255, 255, 200): v = 236.67, p = 0.072 free;
    # (0, 128, 255): v = 127.67, p = 0.4994 unknown.
    pixels = [(255, 255, 0), (0, 255, 0), (255, 0, 0), (255, 255, 255), (255, 255, 200), (0, 128, 255)]
    path = ros_png(tmp_path, row_image("RGB", pixels))
    assert classify(path) == ["?BB..?"]
    # negate: p = v / 255: yellow 0.667 occupied, green 1/3 unknown, white occupied
    negated = ros_png(tmp_path, row_image("RGB", pixels[:4]), ["negate: 1"], name="neg")
    assert classify(negated) == ["B??B"]


def test_green_walls_are_not_free_with_unknown_free(tmp_path):
    # The path a luma reader let through: a green wall across a white room.
    img = Image.new("RGB", (5, 3), (255, 255, 255))
    for y in range(3):
        img.putpixel((2, y), (0, 255, 0))
    path = ros_png(tmp_path, img)
    done = mmp("plan", "--map", path, "--start", "0,1", "--goal", "4,1", "--unknown", "free", "--json")
    assert done.returncode in (0, 3), done.stderr
    assert json.loads(done.stdout)["found"] is False


def test_trinary_averages_alpha_in(tmp_path):
    # (R, G, B, A) -> v = (R + G + B + A) / 4:
    # (255,255,255,255) 255 free; (255,255,255,0) 191.25, p = 0.25 unknown;
    # (0,0,0,0) 0 occupied; (0,0,0,255) 63.75, p = 0.75 occupied;
    # (255,255,255,200) 241.25, p = 0.054 free; (255,255,0,255) 191.25 unknown.
    pixels = [(255, 255, 255, 255), (255, 255, 255, 0), (0, 0, 0, 0), (0, 0, 0, 255), (255, 255, 255, 200)]
    pixels.append((255, 255, 0, 255))
    assert classify(ros_png(tmp_path, row_image("RGBA", pixels))) == [".?BB.?"]


def test_gray_with_alpha_counts_gray_three_times(tmp_path):
    # LA (L, A) = RGBA (L, L, L, A): (255, 255) free; (255, 0) 191.25 unknown;
    # (0, 255) 63.75 occupied; (200, 255) 213.75, p = 0.162 free; (200, 0) 150, p = 0.41 unknown.
    pixels = [(255, 255), (255, 0), (0, 255), (200, 255), (200, 0)]
    assert classify(ros_png(tmp_path, row_image("LA", pixels))) == [".?B.?"]


def test_palette_is_its_colours_with_transparency(tmp_path):
    # index 0 yellow, 1 green, 2 white, 3 white but transparent (tRNS). The
    # image has alpha, so trinary averages it in (255 for the opaque ones):
    # yellow 191.25 unknown, green 127.5 (p = 0.5) unknown, white free,
    # transparent white 191.25 unknown; without the tRNS green is occupied.
    img = Image.new("P", (4, 1))
    img.putpalette([255, 255, 0, 0, 255, 0, 255, 255, 255, 255, 255, 255] + [0] * (256 * 3 - 12))
    img.putdata([0, 1, 2, 3])
    img.info["transparency"] = 3
    assert classify(ros_png(tmp_path, img)) == ["??.?"]
    del img.info["transparency"]
    assert classify(ros_png(tmp_path, img, name="opaque")) == ["?B.."]


def test_scale_mode_leaves_out_alpha_and_makes_translucent_unknown(tmp_path):
    # scale: v = mean of R, G, B; A < 255 -> unknown (Nav2).
    # (255,255,255,255) free; (255,255,255,254) unknown; (0,0,0,0) unknown;
    # (0,0,0,255) occupied; (0,255,0,255) 85 occupied; (255,255,0,255) 170 unknown (graded).
    pixels = [(255, 255, 255, 255), (255, 255, 255, 254), (0, 0, 0, 0), (0, 0, 0, 255), (0, 255, 0, 255)]
    pixels.append((255, 255, 0, 255))
    assert classify(ros_png(tmp_path, row_image("RGBA", pixels), ["mode: scale"])) == [".??BB?"]


def test_raw_mode_rounds_the_colour_mean(tmp_path):
    # raw: round half up of (R + G + B) / 3, alpha left out: 0 free, 100 occupied, else unknown.
    # (100,100,100) 100 B; (99,100,101) 100 B; (100,100,101) 100.33 -> 100 B;
    # (100,101,101) 100.67 -> 101 ?; (0,0,1) 0.33 -> 0 .; (0,1,1) 0.67 -> 1 ?; (100,100,100,0) B;
    # where luma differs: (255,45,0) mean 100 B (luma 102.6); (0,0,2) 0.67 -> 1 ? (luma 0.23).
    rgb = [(100, 100, 100), (99, 100, 101), (100, 100, 101), (100, 101, 101), (0, 0, 1), (0, 1, 1)]
    rgb += [(255, 45, 0), (0, 0, 2)]
    assert classify(ros_png(tmp_path, row_image("RGB", rgb), ["mode: raw"])) == ["BBB?.?B?"]
    rgba = ros_png(tmp_path, row_image("RGBA", [(100, 100, 100, 0), (0, 0, 0, 0)]), ["mode: raw"], name="a")
    assert classify(rgba) == ["B."]


def test_mmp_plan_refuses_a_colour_png_in_one_line(tmp_path):
    path = ros_png(tmp_path, row_image("RGB", [(255, 255, 0), (255, 255, 255)]))
    done = run_plan("--map", path, "--start", "1,0", "--goal", "1,0")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "is a PNG image" in done.stderr and "PGM images only" in done.stderr


# ------------------------------------------------------------------ plain images: alpha onto white


def walls_on_transparent(mode):
    """5 x 3, a wall at x = 2 (rows 0 and 1), the rest transparent; by mode."""
    wall, clear = {"RGBA": ((0, 0, 0, 255), (0, 0, 0, 0)), "LA": ((0, 255), (0, 0))}[mode]
    img = Image.new(mode, (5, 3), clear)
    for y in (0, 1):
        img.putpixel((2, y), wall)
    return img


EXPECTED_WALL = np.zeros((3, 5), dtype=bool)
EXPECTED_WALL[0:2, 2] = True


@pytest.mark.parametrize("mode", ["RGBA", "LA"])
def test_black_walls_on_a_transparent_background_load_as_walls(tmp_path, mode):
    path = tmp_path / f"walls_{mode}.png"
    walls_on_transparent(mode).save(path)
    assert (load_map(str(path)).occupancy == EXPECTED_WALL).all()


def test_palette_with_a_transparent_index(tmp_path):
    img = Image.new("P", (5, 3), 1)
    img.putpalette([0, 0, 0, 0, 0, 0] + [0] * (256 * 3 - 6))  # both black, index 1 transparent
    for y in (0, 1):
        img.putpixel((2, y), 0)
    img.save(tmp_path / "p.png", transparency=1)
    assert Image.open(tmp_path / "p.png").mode == "P"
    assert (load_map(str(tmp_path / "p.png")).occupancy == EXPECTED_WALL).all()


def test_translucent_pixels_are_composited_onto_white(tmp_path):
    # black at alpha 192: 255 (1 - 192/255) = 63 < 128 blocked; at alpha 64: 191 free;
    # gray 100 at alpha 128: 100 * 128/255 + 255 * 127/255 = 177.2 free.
    img = row_image("RGBA", [(0, 0, 0, 192), (0, 0, 0, 64), (100, 100, 100, 128), (0, 0, 0, 255)])
    img.save(tmp_path / "t.png")
    assert load_map(str(tmp_path / "t.png")).occupancy.tolist() == [[True, False, False, True]]


def test_a_16_bit_gray_with_a_transparent_level(tmp_path):
    # tRNS names gray 0 transparent: white on screen, free; 1000 / 257 = 3.9 dark, blocked; 65535 free.
    Image.fromarray(np.array([[0, 65535, 1000]], dtype=np.uint16)).save(tmp_path / "d.png", transparency=0)
    assert Image.open(tmp_path / "d.png").mode == "I;16"
    assert load_map(str(tmp_path / "d.png")).occupancy.tolist() == [[False, False, True]]


def test_a_fully_blocked_map_is_named_so_not_the_start(tmp_path):
    Image.new("L", (4, 3), 0).save(tmp_path / "black.png")
    done = mmp("plan", "--map", tmp_path / "black.png", "--start", "0,0", "--goal", "3,2")
    assert done.returncode == 2
    assert done.stderr.strip() == f"mmp: error: {tmp_path / 'black.png'}: the map is fully blocked (all 4 x 3 cells)"
    # a ROS map whose cells are all unknown: the hint names --unknown free, in both CLIs
    path = write_map(tmp_path, [[128, 128], [128, 128]], [])
    expected = f"{path}: the map is fully blocked (all 2 x 2 cells) (unknown cells are blocked: --unknown free)"
    py = mmp("plan", "--map", path, "--start", "0,0", "--goal", "1,1")
    native = run_plan("--map", path, "--start", "0,0", "--goal", "1,1")
    assert py.returncode == native.returncode == 2
    assert py.stderr.strip() == f"mmp: error: {expected}"
    assert native.stderr.strip() == f"mmp_plan: error: {expected}"
    assert run_plan("--map", path, "--start", "0,0", "--goal", "1,1", "--unknown", "free").returncode == 0
    # all occupied: no hint (--unknown free would change nothing)
    walls = write_map(tmp_path, [[0, 0], [0, 0]], [], name="walls")
    ends = ["--start", "0,0", "--goal", "1,1"]
    for done in (mmp("plan", "--map", walls, *ends), run_plan("--map", walls, *ends)):
        assert done.returncode == 2
        assert done.stderr.strip().endswith(f"{walls}: the map is fully blocked (all 2 x 2 cells)")


def test_a_wrong_image_is_still_one_line(tmp_path):
    (tmp_path / "x.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)
    with pytest.raises(InputError, match="not a readable image"):
        load_map(str(tmp_path / "x.png"))


# ------------------------------------------------------------------ robot maps: no corner cutting

# 6 x 6, the anti-diagonal x + y = 5 blocked: the two halves touch only at
# corners, so a robot cannot cross; a corner-cutting step (2,2) -> (3,3) can.
DIAGONAL_WALL = [[0 if x + y == 5 else 255 for x in range(6)] for y in range(6)]


def diagonal_wall_maps(tmp_path):
    ros = write_map(tmp_path, DIAGONAL_WALL, ["resolution: 0.1", "origin: [0.0, 0.0, 0.0]"], name="wall")
    png = tmp_path / "wall.png"
    Image.fromarray(np.array(DIAGONAL_WALL, dtype=np.uint8)).save(png)
    return ros, str(png)


def test_robot_maps_carry_no_corner_cut(tmp_path):
    ros, png = diagonal_wall_maps(tmp_path)
    assert load_map(ros).diagonal_convention == load_map(png).diagonal_convention == "no-corner-cut"
    assert load_map(str(tmp_path / "wall.pgm")).diagonal_convention == "no-corner-cut"


def test_no_path_through_a_diagonal_wall_by_default(tmp_path):
    ros, png = diagonal_wall_maps(tmp_path)
    ends = ["--start", "0,0", "--goal", "5,5"]
    for path in (ros, png):
        done = mmp("plan", "--map", path, "--method", "astar", "--json", *ends)
        assert done.returncode in (0, 3), done.stderr
        doc = json.loads(done.stdout)
        assert doc["found"] is False and doc["diagonal"] == "no-corner-cut", path
        cut = json.loads(
            mmp("plan", "--map", path, "--method", "astar", "--json", "--diagonal", "always", *ends).stdout
        )
        assert cut["found"] is True and cut["diagonal"] == "always"
    text = mmp("plan", "--map", ros, "--method", "astar", *ends).stdout  # the text output names the rule too
    assert text.splitlines()[0].endswith("start (0, 0) -> goal (5, 5), diagonal no-corner-cut")
    native = run_plan("--map", ros, *ends)
    assert native.returncode in (0, 3), native.stderr
    doc = json.loads(native.stdout)
    assert doc["found"] is False and doc["diagonal"] == "no-corner-cut"
    assert json.loads(run_plan("--map", ros, "--diagonal", "always", *ends).stdout)["found"] is True
