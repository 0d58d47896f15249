"""ROS map_server maps: the modes, negate, thresholds and unknown cells as
map_server classifies pixels, the world frame (resolution, origin), and
``mmp plan --frame world`` (docs/design.md sections 3 and 4).

The images are P5 PGM files written byte by byte; the expected cells are
worked out by hand from the ROS 1 map_server rules:
p = (255 - v) / 255 (v / 255 with negate), occupied when p > occupied_thresh,
free when p < free_thresh, else unknown; raw: 0 free, 100 occupied, else unknown.
"""

import json
import math
import pickle

import numpy as np
import pytest

from mmp_astar import InputError
from mmp_astar.maps import Frame, load_map

from run_helpers import mmp

B, F, U = "B", ".", "?"  # blocked (occupied), free, unknown


def write_pgm(path, rows):
    """A binary P5 PGM, maxval 255, first row = the image's top row."""
    height, width = len(rows), len(rows[0])
    path.write_bytes(b"P5\n%d %d\n255\n" % (width, height) + bytes(v for row in rows for v in row))


def ros_map(tmp_path, rows, yaml_lines, name="room"):
    write_pgm(tmp_path / f"{name}.pgm", rows)
    (tmp_path / f"{name}.yaml").write_text(f"image: {name}.pgm\n" + "".join(line + "\n" for line in yaml_lines))
    return str(tmp_path / f"{name}.yaml")


def cells(scene_unknown_blocked, scene_unknown_free):
    """B / . / ? per cell from the same map loaded with unknown blocked and free."""
    out = []
    for row_b, row_f in zip(scene_unknown_blocked.occupancy.tolist(), scene_unknown_free.occupancy.tolist()):
        out.append("".join(B if b and f else U if b else F for b, f in zip(row_b, row_f)))
    return out


def classify(path):
    return cells(load_map(path), load_map(path, unknown="free"))


# Gray levels around the default thresholds (occupied 0.65, free 0.196):
#   v=255 p=0        free       v=205 p=0.19608 unknown (just above 0.196)
#   v=206 p=0.19216  free       v=89  p=0.65098 occupied (just above 0.65)
#   v=90  p=0.64706  unknown    v=0   p=1       occupied
#   v=128 p=0.49804  unknown
LEVELS = [[255, 206, 205, 128, 90, 89, 0]]


def test_trinary_default_thresholds(tmp_path):
    path = ros_map(tmp_path, LEVELS, ["resolution: 0.05", "origin: [0.0, 0.0, 0.0]"])
    assert classify(path) == ["..???BB"]
    s = load_map(path)
    assert s.metadata["mode"] == "trinary" and s.metadata["unknown_cells"] == 3
    assert s.format == "ros" and s.barrier_source == "occupancy"


def test_trinary_explicit_mode_and_custom_thresholds(tmp_path):
    # occupied 0.4, free 0.1: v=230 p=0.098 free; v=229 p=0.102 unknown;
    # v=153 p=0.4 unknown (not > 0.4); v=152 p=0.404 occupied.
    rows = [[230, 229, 154, 153, 152]]
    path = ros_map(tmp_path, rows, ["mode: trinary", "occupied_thresh: 0.4", "free_thresh: 0.1"])
    assert classify(path) == [".???B"]


def test_thresholds_are_strict(tmp_path):
    # p exactly at a threshold is neither above occupied nor below free: unknown.
    # v=51: p = 204/255 = 0.8 exactly; v=204: p = 51/255 = 0.2 exactly.
    rows = [[51, 204]]
    assert classify(ros_map(tmp_path, rows, ["occupied_thresh: 0.8", "free_thresh: 0.2"])) == ["??"]
    # equal thresholds leave only that one value unknown
    assert classify(ros_map(tmp_path, [[50, 51, 52]], ["occupied_thresh: 0.8", "free_thresh: 0.8"])) == ["B?."]


def test_negate_swaps_light_and_dark(tmp_path):
    # negate: p = v / 255. v=0 p=0 free; v=255 occupied; v=49 p=0.192 free;
    # v=50 p=0.196 (0.19608) unknown; v=166 p=0.651 occupied; v=165 p=0.647 unknown.
    rows = [[0, 49, 50, 165, 166, 255]]
    for spelling in ("1", "true", "yes"):
        path = ros_map(tmp_path, rows, [f"negate: {spelling}"])
        assert classify(path) == ["..??BB"]
    assert classify(ros_map(tmp_path, rows, ["negate: 0"])) == ["BBB??."]


def test_scale_mode_intermediate_values_count_as_unknown(tmp_path):
    # map_server's scale mode gives cells between the thresholds a grade 1..99;
    # with only free and blocked cells here they are unknown, as in trinary.
    path = ros_map(tmp_path, LEVELS, ["mode: scale"])
    assert classify(path) == ["..???BB"]
    assert load_map(path).metadata["mode"] == "scale"
    negated = ros_map(tmp_path, [[0, 128, 255]], ["mode: Scale", "negate: 1"])
    assert classify(negated) == [".?B"]


def test_raw_mode_reads_the_value_itself(tmp_path):
    # raw: 0 free, 100 occupied; 1..99 graded, 101..254 out of range, 255 = -1: unknown.
    rows = [[0, 100, 1, 99, 101, 254, 255]]
    path = ros_map(tmp_path, rows, ["mode: raw", "occupied_thresh: 0.01", "free_thresh: 0.0"])
    assert classify(path) == [".B?????"]  # thresholds do not apply in raw mode


def test_raw_mode_with_negate_is_refused(tmp_path):
    path = ros_map(tmp_path, [[0, 100]], ["mode: raw", "negate: 1"])
    with pytest.raises(InputError, match="negate with mode raw"):
        load_map(path)


def test_unknown_rule_is_checked_and_recorded(tmp_path):
    path = ros_map(tmp_path, LEVELS, [])
    assert load_map(path).metadata["unknown"] == "blocked"
    assert load_map(path, unknown="free").metadata["unknown"] == "free"
    with pytest.raises(InputError, match="unknown"):
        load_map(path, unknown="maybe")


@pytest.mark.parametrize(
    "line, needle",
    [
        ("mode: ternary", "mode must be one of trinary, scale, raw"),
        ("origin: [0.0, 0.3]", r"origin must be \[x, y, yaw\]"),
        ("origin: [a, 0, 0]", "origin must be"),
        ("origin: [nan, 0, 0]", "origin must be"),
        ("origin: 1.0", "origin must be"),
    ],
)
def test_bad_ros_values_are_refused(tmp_path, line, needle):
    path = ros_map(tmp_path, [[255, 0]], [line])
    with pytest.raises(InputError, match=needle):
        load_map(path)


def test_yaw_is_refused_in_one_line(tmp_path):
    path = ros_map(tmp_path, [[255, 0]], ["resolution: 0.1", "origin: [1.0, 2.0, 0.3]"])
    with pytest.raises(InputError) as err:
        load_map(path)
    assert str(err.value).endswith("origin yaw 0.3 is not supported: rotate the map image")
    done = mmp("plan", "--map", path, "--method", "astar", "--start", "0,0", "--goal", "0,0")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"mmp: error: {path}: origin yaw 0.3 is not supported: rotate the map image"
    ]
    # yaw -0.0 and 0 are no rotation
    for text in ("[1.0, 2.0, -0.0]", "[1, 2, 0]"):
        ok = ros_map(tmp_path, [[255, 0]], ["resolution: 0.1", f"origin: {text}"])
        assert load_map(ok).frame == Frame(0.1, 1.0, 2.0)


# ------------------------------------------------------------------ the world frame

# A 4 x 3 map, resolution 0.5, origin (-1, 2): the lower-left pixel's corner
# is at (-1, 2); the map spans x in [-1, 1), y in [2, 3.5).
FRAME_ROWS = [[255, 255, 255, 0], [255, 0, 255, 255], [255, 255, 255, 255]]


def framed(tmp_path):
    return load_map(ros_map(tmp_path, FRAME_ROWS, ["resolution: 0.5", "origin: [-1.0, 2.0, 0.0]"]))


def test_frame_and_image_orientation(tmp_path):
    s = framed(tmp_path)
    assert s.frame == Frame(0.5, -1.0, 2.0)
    assert s.metadata["origin"] == [-1.0, 2.0, 0.0]
    # the PGM's first row is cell row 0 (the top of every picture) and the highest y
    assert s.occupancy.tolist() == [[False, False, False, True], [False, True, False, False], [False] * 4]
    assert s.to_world((3, 0)) == (0.75, 3.25)  # top right: the blocked pixel of the first row
    assert s.to_world((0, 2)) == (-0.75, 2.25)  # bottom left: the origin's cell
    assert s.to_cell((-1.0, 2.0)) == (0, 2)  # the origin itself: lower-left cell
    assert s.to_cell((0.99, 3.49)) == (3, 0)


def test_to_cell_and_to_world_round_trip(tmp_path):
    s = framed(tmp_path)
    for y in range(s.height):
        for x in range(s.width):
            wx, wy = s.to_world((x, y))
            assert math.isclose(wy, 2.0 + (s.height - 1 - y + 0.5) * 0.5)
            assert math.isclose(wx, -1.0 + (x + 0.5) * 0.5)
            assert s.to_cell((wx, wy)) == (x, y)
            # every point of the cell's square, corners included (lower-left closed)
            for dx, dy in ((-0.25, -0.25), (0.2499, 0.2499), (-0.25, 0.2499), (0.2499, -0.25)):
                assert s.to_cell((wx + dx, wy + dy)) == (x, y)


@pytest.mark.parametrize("point", [(1.0, 2.5), (-1.0001, 2.5), (0.0, 3.5), (0.0, 1.999), (float("nan"), 2.5)])
def test_world_point_outside_the_map_is_refused(tmp_path, point):
    s = framed(tmp_path)
    with pytest.raises(InputError, match=r"outside the map room.yaml \(x in \[-1, 1\), y in \[2, 3.5\)\)") as err:
        s.to_cell(point)
    assert "\n" not in str(err.value)


def test_cell_outside_and_maps_without_a_frame(tmp_path):
    s = framed(tmp_path)
    with pytest.raises(InputError, match="outside"):
        s.to_world((4, 0))
    no_origin = load_map(ros_map(tmp_path, FRAME_ROWS, ["resolution: 0.5"], name="bare"))
    assert no_origin.frame is None and no_origin.metadata["origin"] is None
    with pytest.raises(InputError, match="no world frame"):
        no_origin.to_cell((0.0, 0.0))
    write_pgm(tmp_path / "plain.pgm", FRAME_ROWS)
    plain = load_map(str(tmp_path / "plain.pgm"))
    assert plain.frame is None
    with pytest.raises(InputError, match="no world frame"):
        plain.to_world((0, 0))


def test_frame_survives_pickling(tmp_path):
    s = framed(tmp_path)
    back = pickle.loads(pickle.dumps(s))
    assert back.frame == s.frame and back.to_world((1, 1)) == s.to_world((1, 1))
    assert np.array_equal(back.occupancy, s.occupancy)


# ------------------------------------------------------------------ mmp plan --frame world

# 6 x 4 map, resolution 0.1, origin (-1, 0): x in [-1, -0.4), y in [0, 0.4);
# a wall at column 2 on rows 1 and 2; the unknown pixel (128) at (4, 3).
WORLD_ROWS = [[255] * 6, [255, 255, 0, 255, 255, 255], [255, 255, 0, 255, 255, 255], [255, 255, 255, 255, 128, 255]]


def world_map(tmp_path):
    return ros_map(tmp_path, WORLD_ROWS, ["resolution: 0.1", "origin: [-1.0, 0.0, 0.0]"], name="world")


def plan_json(*args):
    done = mmp("plan", "--method", "astar", "--json", *args)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_plan_frame_world_json_gives_path_world(tmp_path):
    path = world_map(tmp_path)
    scene = load_map(path)
    doc = plan_json("--map", path, "--frame", "world", "--start", "-0.95,0.05", "--goal=-0.45,0.35")
    assert doc["start"] == [0, 3] and doc["goal"] == [5, 0]  # bottom left, top right
    assert doc["found"] and doc["path"][0] == [0, 3] and doc["path"][-1] == [5, 0]
    assert doc["path_world"] == [list(scene.to_world(tuple(p))) for p in doc["path"]]
    assert len(doc["path_world"]) == len(doc["path"])
    # the cell frame gives the same path, and path_world too (the map has a frame)
    cells_doc = plan_json("--map", path, "--start", "0,3", "--goal", "5,0")
    assert cells_doc["path"] == doc["path"] and cells_doc["path_world"] == doc["path_world"]


@pytest.mark.parametrize("style", ["equals", "separate"])
def test_negative_coordinates_in_both_spellings(tmp_path, style):
    path = world_map(tmp_path)

    def flag(name, value):
        return [f"{name}={value}"] if style == "equals" else [name, value]

    args = ["--map", path, "--frame", "world", *flag("--start", "-0.95,0.05"), *flag("--goal", "-0.45,0.35")]
    doc = plan_json(*args)
    assert doc["start"] == [0, 3] and doc["goal"] == [5, 0]
    with_wp = mmp("plan", *args, *flag("--waypoints", "-0.65,0.05;-0.45,0.15"), "--json")
    assert with_wp.returncode == 0, with_wp.stderr
    assert json.loads(with_wp.stdout)["llm_waypoints"] == [[3, 3], [5, 2]]
    # a negative cell is a one-line range error, not argparse's "expected one argument"
    neg = mmp("plan", "--map", path, "--method", "astar", *flag("--start", "-1,2"), "--goal", "1,1")
    assert neg.returncode == 2 and neg.stderr.strip() == "mmp: error: start (-1, 2) is outside the 6 x 4 map"


def test_join_negative_points_only_touches_point_values():
    from mmp_astar.cli.main import join_negative_points

    argv = ["plan", "--start", "-0.9,0.4", "--goal", "-.5,1", "--waypoints", "-1,2;3,4", "--alpha", "-1"]
    assert join_negative_points(argv) == [
        "plan",
        "--start=-0.9,0.4",
        "--goal=-.5,1",
        "--waypoints=-1,2;3,4",
        "--alpha",
        "-1",
    ]
    # a missing value stays missing (argparse reports it), and "--" ends the flags
    assert join_negative_points(["--start", "--goal", "1,2"]) == ["--start", "--goal", "1,2"]
    assert join_negative_points(["--", "--start", "-1,2"]) == ["--", "--start", "-1,2"]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--start", "-1.5,0.05", "--goal", "-0.45,0.35"], "--start -1.5,0.05: world point (-1.5, 0.05) m is outside"),
        (["--start", "-0.95,0.05", "--goal", "-0.45,0.4"], "--goal -0.45,0.4: world point (-0.45, 0.4) m is outside"),
        (["--start", "-0.95,0.05", "--goal", "a,b"], "--goal 'a,b' is not X,Y in metres"),
        (["--start", "-0.95,0.05", "--goal", "1,2,3"], "--goal '1,2,3' is not X,Y in metres"),
        (["--start", "-0.95,0.05", "--goal", "-0.45,0.35", "--waypoints", "-0.65,0.05;9,9"], "--waypoints 9,9"),
        (["--start", "-0.75,0.25", "--goal", "-0.45,0.35"], "start (2, 1) is on a blocked cell"),
    ],
)
def test_world_points_are_checked_in_one_line(tmp_path, args, needle):
    done = mmp("plan", "--map", world_map(tmp_path), "--frame", "world", "--method", "astar", *args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], done.stderr


def test_frame_world_needs_a_map_with_a_frame(tmp_path):
    write_pgm(tmp_path / "plain.pgm", WORLD_ROWS)
    for path in (tmp_path / "plain.pgm", ros_map(tmp_path, WORLD_ROWS, ["resolution: 0.1"], name="bare")):
        done = mmp("plan", "--map", path, "--frame", "world", "--start", "0,0", "--goal", "0.1,0.1")
        assert done.returncode == 2
        assert done.stderr.strip() == f"mmp: error: --frame world: {path} has no world frame " + (
            "(only a ROS map YAML with resolution and origin has one)"
        )
    # a map without a frame gives no path_world
    doc = plan_json("--map", tmp_path / "plain.pgm", "--start", "0,0", "--goal", "5,0")
    assert "path_world" not in doc


def test_unknown_flag_on_plan_and_render(tmp_path):
    path = world_map(tmp_path)
    # (4, 3) is unknown: blocked by default, free with --unknown free
    blocked = mmp("plan", "--map", path, "--method", "astar", "--start", "4,3", "--goal", "0,0")
    assert blocked.returncode == 2
    assert "start (4, 3) is on an unknown cell of world.yaml (unknown cells are blocked unless --unknown free)" in (
        blocked.stderr
    )
    doc = plan_json("--map", path, "--unknown", "free", "--start", "4,3", "--goal", "0,0")
    assert doc["found"] and doc["start"] == [4, 3]
    out = tmp_path / "r.png"
    done = mmp(
        "render", "--map", path, "--unknown", "free", "--frame", "world", "--start", "-0.55,0.05", "--goal",
        "-0.95,0.35", "--waypoints", "-0.85,0.15", "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert out.exists()


def test_picture_is_the_right_way_up(tmp_path):
    # The PGM's first row is the map's top (highest world y) and the top of
    # the picture: nothing is flipped between the image, the cells and render.
    rows = [[0] * 8] + [[255] * 8 for _ in range(5)]
    scene = load_map(ros_map(tmp_path, rows, ["resolution: 0.25", "origin: [0.0, 0.0, 0.0]"], name="top"))
    assert scene.occupancy[0].all() and not scene.occupancy[1:].any()
    assert scene.to_world((0, 0))[1] == max(scene.to_world((0, y))[1] for y in range(scene.height))
    from mmp_astar.render import vlm_images, vlm_layout

    clean, _ = vlm_images(scene, (0, 5), (7, 5), [], size=256)
    layout = vlm_layout(scene, size=256)
    gray = np.asarray(clean.convert("L"))
    top_x, top_y = layout.cell_center(4, 0)
    low_x, low_y = layout.cell_center(4, 3)
    assert gray[top_y, top_x] < 100 < gray[low_y, low_x]
