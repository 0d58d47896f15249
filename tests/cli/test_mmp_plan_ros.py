"""ROS maps in the standalone binary: `mmp_plan` reads map_server YAML + PGM
with the Python loader's semantics, takes world points with `--frame world`,
gives `path_world`, and says why each waypoint was dropped
(docs/design.md sections 4 and 9.3).

Three kinds of evidence, none of them produced by the C++ under test:
- hand-worked maps (cells, metres and path written out here);
- the Python loader (Pillow + NumPy, python/mmp_astar/maps.py) and `mmp plan
  --json` on the same files, including a few hundred generated YAML + PGM
  files whose settings, encodings and defects vary (the native reader,
  `_core.load_maps`, must accept and refuse the same ones and give the same
  cells);
- networkx's shortest path length on the occupancy.
"""

import json
import math
import random
import shutil

import networkx as nx
import numpy as np
import pytest

from mmp_astar import InputError, _core
from mmp_astar.maps import load_map

from repo_paths import REPO
from ros_map_files import run_plan, write_map
from run_helpers import mmp

ROOMS = REPO / "examples" / "rooms.yaml"


def plan(*args) -> dict:
    """mmp_plan's JSON; its exit status 0 when a path was found, 3 when not."""
    done = run_plan(*args)
    assert done.returncode in (0, 3), done.stderr
    doc = json.loads(done.stdout)
    assert done.returncode == (0 if doc["found"] else 3)
    return doc


def plan_py(*args) -> dict:
    done = mmp("plan", "--method", "astar", "--json", *args)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


# ------------------------------------------------------------------ a map worked out by hand

# 5 x 4, resolution 0.25, origin (-1.5, 2.0): x in [-1.5, -0.25), y in [2, 3).
# One free route, with diagonal steps that cut corners (--diagonal always;
# ROS maps default to no-corner-cut, under which the map has no route):
#   row 0  B B B B .        (4, 0) top right
#   row 1  B B B . B
#   row 2  B . . B B
#   row 3  . B B B B        (0, 3) bottom left, the origin's cell
B_, F_ = 0, 255  # gray levels: black (occupied), white (free)
HAND_ROWS = [[B_, B_, B_, B_, F_], [B_, B_, B_, F_, B_], [B_, F_, F_, B_, B_], [F_, B_, B_, B_, B_]]
HAND_YAML = ["resolution: 0.25", "origin: [-1.5, 2.0, 0.0]", "negate: 0"]
# Cell centres: x = -1.5 + (col + 0.5) * 0.25, y = 2.0 + (3 - row + 0.5) * 0.25.
HAND_PATH = [[0, 3], [1, 2], [2, 2], [3, 1], [4, 0]]
HAND_PATH_WORLD = [[-1.375, 2.125], [-1.125, 2.375], [-0.875, 2.375], [-0.625, 2.625], [-0.375, 2.875]]
HAND_LENGTH = 1 + 3 * math.sqrt(2)
CUT = ["--diagonal", "always"]


def test_world_start_goal_round_trip_by_hand(tmp_path):
    path = write_map(tmp_path, HAND_ROWS, HAND_YAML)
    # (-1.4, 2.1): col floor(0.1 / 0.25) = 0, up floor(0.1 / 0.25) = 0 -> row 3.
    # (-0.3, 2.95): col floor(1.2 / 0.25) = 4, up floor(0.95 / 0.25) = 3 -> row 0.
    robot = plan("--map", path, "--frame", "world", "--start=-1.4,2.1", "--goal", "-0.3,2.95")
    assert robot["diagonal"] == "no-corner-cut" and not robot["found"]  # the map's own rule
    doc = plan("--map", path, "--frame", "world", "--start=-1.4,2.1", "--goal", "-0.3,2.95", *CUT)
    assert doc["start"] == [0, 3] and doc["goal"] == [4, 0]
    assert doc["found"] and doc["path"] == HAND_PATH
    assert doc["path_world"] == HAND_PATH_WORLD
    assert math.isclose(doc["length"], HAND_LENGTH)
    assert doc["map"] == "m.yaml" and (doc["width"], doc["height"]) == (5, 4)
    # The corners of a cell: the lower-left corner belongs to it, the upper-right to the next.
    corner = plan("--map", path, "--frame", "world", "--start", "-1.5,2.0", "--goal", "-0.250001,2.999999")
    assert corner["start"] == [0, 3] and corner["goal"] == [4, 0]
    # The same through `mmp plan --json` and Python's loader.
    py = plan_py("--map", path, "--frame", "world", "--start=-1.4,2.1", "--goal", "-0.3,2.95", *CUT)
    assert py["path"] == HAND_PATH and py["path_world"] == HAND_PATH_WORLD
    scene = load_map(path)
    assert scene.to_cell((-1.4, 2.1)) == (0, 3) and scene.to_cell((-0.3, 2.95)) == (4, 0)
    assert [list(scene.to_world(tuple(p))) for p in HAND_PATH] == HAND_PATH_WORLD


def test_world_waypoints_and_the_dropped_reason_by_hand(tmp_path):
    path = write_map(tmp_path, HAND_ROWS, HAND_YAML)
    # (-0.9, 2.4) -> (2, 2), free, on the route; (-1.4, 2.9) -> (0, 0), blocked.
    args = ["--map", path, "--frame", "world", *CUT, "--start=-1.4,2.1", "--goal=-0.3,2.95"]
    doc = plan(*args, "--waypoints=-0.9,2.4;-1.4,2.9")
    assert doc["waypoints"] == [[0, 3], [2, 2], [4, 0]]
    assert doc["dropped_waypoints"] == [[0, 0]] and doc["dropped_reasons"] == ["blocked"]
    assert doc["path"] == HAND_PATH and doc["path_world"] == HAND_PATH_WORLD
    separate = plan(*args[:-2], "--start", "-1.4,2.1", "--goal", "-0.3,2.95", "--waypoints", "-0.9,2.4;-1.4,2.9")
    assert separate["waypoints"] == doc["waypoints"] and separate["path"] == doc["path"]
    # `mmp plan` gives the same reason for the same waypoint.
    py = plan_py(*args, "--waypoints=-0.9,2.4;-1.4,2.9", "--method", "llm-astar")
    assert py["dropped_waypoints"] == [[[0, 0], "blocked"]]


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--start", "-1.6,2.1", "--goal", "-0.3,2.95"],
            "--start -1.6,2.1: world point (-1.6, 2.1) m is outside the map m.yaml (x in [-1.5, -0.25), y in [2, 3))",
        ),
        (["--start=-1.4,2.1", "--goal", "-0.3,3"], "--goal -0.3,3: world point (-0.3, 3) m is outside the map m.yaml"),
        (["--start", "a,b", "--goal", "-0.3,2.95"], "--start 'a,b' is not X,Y in metres (two finite numbers)"),
        (["--start", "-1.4,2.1", "--goal", "1,2,3"], "--goal '1,2,3' is not X,Y in metres (two finite numbers)"),
        (["--start", "-1.4,2.1", "--goal", "nan,2.5"], "--goal 'nan,2.5' is not X,Y in metres"),
        (["--start", "-1.4,2.1", "--goal", "-0.3,2.95", "--waypoints", "-0.9,2.4;"], "--waypoints '' is not X,Y"),
        (["--start", "-1.4,2.9", "--goal", "-0.3,2.95"], "start (0, 0) is on a blocked cell"),
        (
            ["--start", "-1.4,2.1", "--goal", "-0.3,2.95", "--frame", "polar"],
            "--frame 'polar' is not one of cell, world",
        ),
    ],
)
def test_world_points_are_checked_in_one_line_as_mmp_plan_does(tmp_path, args, message):
    path = write_map(tmp_path, HAND_ROWS, HAND_YAML)
    done = run_plan("--map", path, "--frame", "world", *args)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.splitlines() == [done.stderr.strip()] and message in done.stderr
    if "polar" not in args:  # the Python command refuses the same points (its wording differs only in the prefix)
        py = mmp("plan", "--map", path, "--frame", "world", "--method", "astar", *args)
        assert py.returncode == 2
        assert message.split(": world point")[0].split(" is not")[0] in py.stderr


def test_a_point_whose_cell_index_overflows_is_outside_in_both_programs(tmp_path):
    # (1e308 + 1.5) / 0.25 is inf in doubles: outside the map, one line, exit 2 (Python used to fail in floor)
    path = write_map(tmp_path, HAND_ROWS, HAND_YAML)
    for text in ("1e308,2.1", "-1.4,-1e308"):
        args = ["--map", path, "--frame", "world", "--start", text, "--goal", "-0.3,2.95"]
        native, py = run_plan(*args), mmp("plan", "--method", "astar", *args)
        assert native.returncode == py.returncode == 2, (native.stderr, py.stderr)
        for done in (native, py):
            assert len(done.stderr.strip().splitlines()) == 1 and "m is outside the map m.yaml" in done.stderr
    with pytest.raises(InputError, match="outside the map"):
        load_map(path).to_cell((1e308, 2.1))


def test_frame_world_needs_a_map_with_a_frame(tmp_path):
    bare = write_map(tmp_path, HAND_ROWS, ["resolution: 0.25"], name="bare")
    demo = REPO / "examples" / "demo_scene.json"
    for path in (bare, str(demo)):
        done = run_plan("--map", path, "--frame", "world", "--start", "0,0", "--goal", "0.1,0.1")
        expected = f"--frame world: {path} has no world frame (only a ROS map YAML with resolution and origin has one)"
        assert done.returncode == 2 and done.stderr.strip() == f"mmp_plan: error: {expected}"
    # a ROS map without a frame is still planned in cells, without path_world
    doc = plan("--map", bare, "--start", "0,3", "--goal", "4,0", *CUT)
    assert doc["path"] == HAND_PATH and "path_world" not in doc


def test_negative_cells_are_values_not_flags(tmp_path):
    path = write_map(tmp_path, HAND_ROWS, HAND_YAML)
    for spelling in (["--start", "-1,2"], ["--start=-1,2"]):
        done = run_plan("--map", path, *spelling, "--goal", "4,0")
        assert done.returncode == 2 and done.stderr.strip() == "mmp_plan: error: start (-1, 2) is outside the 5 x 4 map"


# ------------------------------------------------------------------ the same as `mmp plan` and Python


def occupancy(native_scene) -> np.ndarray:
    return np.asarray(native_scene.grid.occupancy_view(), dtype=bool)


def networkx_length(occ: np.ndarray, start, goal, corner_cut=False) -> float:
    """Shortest 8-connected length: a diagonal step needs both cells beside it
    free (no-corner-cut, the rule of ROS maps), or only its target cell with
    ``corner_cut``."""
    h, w = occ.shape
    g = nx.Graph()
    for y in range(h):
        for x in range(w):
            if occ[y, x]:
                continue
            for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
                nx_, ny = x + dx, y + dy
                if 0 <= nx_ < w and 0 <= ny < h and not occ[ny, nx_]:
                    if dx and dy and not corner_cut and (occ[y, nx_] or occ[ny, x]):
                        continue
                    g.add_edge((x, y), (nx_, ny), weight=math.hypot(dx, dy))
    return nx.dijkstra_path_length(g, tuple(start), tuple(goal))


@pytest.mark.parametrize("unknown", ["blocked", "free"])
def test_rooms_example_matches_mmp_plan_python_and_networkx(unknown):
    scene = load_map(str(ROOMS), unknown=unknown)
    native = _core.load_maps(str(ROOMS), unknown=unknown)[0]
    assert np.array_equal(occupancy(native), scene.occupancy)
    assert native.frame == tuple(scene.frame)
    args = ["--map", ROOMS, "--frame", "world", "--start=-1.7,-1.2", "--goal", "1.5,1.0", "--unknown", unknown]
    doc, py = plan(*args, "--mode", "reference"), plan_py(*args)  # mmp plan's mode: the same path
    for key in ("start", "goal", "path", "path_world", "length", "width", "height", "map"):
        assert doc[key] == py[key], key
    assert doc["path_world"] == [list(scene.to_world(tuple(p))) for p in doc["path"]]
    assert doc["unknown"] == unknown
    assert math.isclose(doc["length"], networkx_length(scene.occupancy, doc["start"], doc["goal"]), rel_tol=1e-12)
    # cells in, the same path out, path_world too (the map has a frame)
    cells = plan(
        "--map", ROOMS, "--start", ",".join(map(str, doc["start"])), "--goal", "70,9", "--unknown", unknown,
        "--mode", "reference",
    )  # fmt: skip
    assert cells["path"] == doc["path"] and cells["path_world"] == doc["path_world"]


def test_unknown_cells_blocked_by_default_free_on_request(tmp_path):
    # 128 is unknown (p = 0.498): blocked unless --unknown free
    path = write_map(tmp_path, [[255, 128, 255]], ["resolution: 0.1", "origin: [0, 0, 0]"])
    blocked = run_plan("--map", path, "--start", "1,0", "--goal", "0,0")
    assert blocked.returncode == 2
    assert "start (1, 0) is on an unknown cell of m.yaml (unknown cells are blocked unless --unknown free)" in (
        blocked.stderr
    )
    walled = run_plan("--map", path, "--start", "0,0", "--goal", "2,0")
    assert walled.returncode == 3 and not json.loads(walled.stdout)["found"]
    doc = plan("--map", path, "--start", "0,0", "--goal", "2,0", "--unknown", "free")
    assert doc["path"] == [[0, 0], [1, 0], [2, 0]]
    assert np.allclose(doc["path_world"], [[0.05, 0.05], [0.15, 0.05], [0.25, 0.05]], rtol=0, atol=1e-15)
    bad = run_plan("--map", path, "--start", "0,0", "--goal", "2,0", "--unknown", "maybe")
    assert bad.returncode == 2 and "'maybe' is not one of blocked, free" in bad.stderr


# Generated files: each setting, spelling and defect the loader has a rule for.
MAXVALS = [1, 2, 15, 100, 254, 255, 256, 1000, 65534, 65535]
# (accepted spellings, refused ones) per key; numbers as yaml-cpp converts
# them (no '_' between digits, no bare inf / nan), origin a YAML list
YAML_VALUES = {
    "mode": (["trinary", "scale", "raw", "Raw", "TRINARY", "'scale'"], ["ternary", ""]),
    "negate": (["0", "1", "true", "False", "yes", "NO", "'1'", "on"], ["2", "", "tRuE"]),
    "occupied_thresh": (
        ["0.65", "0.8", "1", "0.5", "6.5e-1", ".9", "0.8039215686274509"],
        ["1.5", "nan", "x", "1e400", "6_5e-2"],
    ),
    "free_thresh": (["0.196", "0.2", "0", "0.19", "1.", "0.19607843137254902"], ["-0.1", "inf", " ", "0.1_9"]),
    "resolution": (["0.05", "1", "0.25", "5e-1", "10"], ["0", "-1", ".inf", "x", "1_0"]),
    "origin": (
        ["[0, 0, 0]", "[-1.5, 2.0, 0.0]", "[1, 2, -0.0]", "[ -3e-1 , 4.0e1, 0 ]", "[1,2,0]"],
        ["[1, 2, 0.3]", "[1, 2]", "[.nan, 0, 0]", "1, 2, 0"],
    ),
}


def random_pgm(rng: random.Random, w: int, h: int) -> bytes:
    maxval = rng.choice(MAXVALS + [rng.randint(1, 65535)])
    plain = rng.random() < 0.4
    sep = lambda: rng.choice([b" ", b"\n", b"\t", b"\r\n", b" # note\n", b"\n#\n"])  # noqa: E731
    header = b"P2" if plain else b"P5"
    header += sep() + str(w).encode() + sep() + str(h).encode() + sep() + str(maxval).encode()
    header += rng.choice([b"\n", b" ", b"\t"])
    top = maxval if rng.random() < 0.8 else (255 if maxval < 256 else 65535)  # P5 may exceed maxval
    values = [rng.choice([0, maxval, 100, rng.randint(0, top)]) for _ in range(w * h)]
    if plain:
        body = b" ".join(str(min(v, maxval)).encode() for v in values) + rng.choice([b"", b"\n", b" # end"])
    elif maxval < 256:
        body = bytes(values)
    else:
        body = b"".join(v.to_bytes(2, "big") for v in values)
    data = header + body
    if rng.random() < 0.1:  # a defect: truncated, or not a PGM at all
        data = rng.choice([data[: rng.randint(0, len(data))], b"\x89PNG\r\n\x1a\n" + data])
    return data


def random_yaml(rng: random.Random) -> str:
    lines = ["image: m.pgm"] if rng.random() < 0.97 else []
    keys = list(YAML_VALUES)
    rng.shuffle(keys)
    for key in keys[: rng.randint(0, len(keys))]:
        good, bad = YAML_VALUES[key]
        value = rng.choice(good if rng.random() < 0.9 else bad)
        spellings = ["{k}: {v}", "{k} : {v}", "{k}:    {v}   ", "{k}: {v} # why"] + (
            [] if "'" in value else ['{k}: "{v}"']
        )
        lines.append(rng.choice(spellings).format(k=key, v=value))
    if rng.random() < 0.2:
        lines.insert(rng.randint(0, len(lines)), rng.choice(["# comment", "", "odd line", "key: v:w", "- list"]))
    end = rng.choice(["\n", "\r\n"])  # a lone CR: test_ros_yaml_pyyaml.py
    return end.join(lines) + end


def load_both(path: str, unknown: str):
    try:
        py = load_map(path, unknown=unknown)
    except InputError:
        py = None
    try:
        native = _core.load_maps(path, unknown=unknown)[0]
    except InputError:
        native = None
    return py, native


def test_native_reader_accepts_refuses_and_classifies_as_python_does(tmp_path):
    rng = random.Random(21)
    accepted = refused = 0
    for i in range(500):
        w, h = rng.randint(1, 6), rng.randint(1, 5)
        (tmp_path / "m.pgm").write_bytes(random_pgm(rng, w, h))
        yaml = random_yaml(rng)
        (tmp_path / "m.yaml").write_text(yaml, newline="")
        for unknown in ("blocked", "free"):
            py, native = load_both(str(tmp_path / "m.yaml"), unknown)
            case = f"case {i}: {yaml!r} {(tmp_path / 'm.pgm').read_bytes()[:40]!r}"
            assert (py is None) == (native is None), case
            if py is None:
                refused += 1
                continue
            accepted += 1
            assert np.array_equal(occupancy(native), py.occupancy), case
            assert native.frame == (None if py.frame is None else tuple(py.frame)), case
            assert native.name == py.name and native.format == py.format == "ros"
    # both kinds happen often enough to mean something
    assert accepted > 400 and refused > 200, (accepted, refused)


def test_every_yaml_refusal_is_one_line_exit_2_in_both_programs(tmp_path):
    rows = [[255, 0]]
    cases = [
        ["resolution: 1"],  # no image
        ["mode: ternary"],
        ["negate: maybe"],
        ["mode: raw", "negate: 1"],
        ["occupied_thresh: 0.1", "free_thresh: 0.5"],
        ["resolution: 0"],
        ["resolution: nan"],
        ["origin: [1, 2]"],
        ["resolution: 0.1", "origin: [1.0, 2.0, 0.3]"],
        ["a line without a colon"],
    ]
    for i, lines in enumerate(cases):
        path = write_map(tmp_path, rows, lines, name=f"r{i}")
        if lines == ["resolution: 1"]:
            (tmp_path / f"r{i}.yaml").write_text("resolution: 1\n")
        native = run_plan("--map", path, "--start", "0,0", "--goal", "0,0")
        py = mmp("plan", "--map", path, "--method", "astar", "--start", "0,0", "--goal", "0,0")
        assert native.returncode == py.returncode == 2, (lines, native.stderr, py.stderr)
        assert len(native.stderr.strip().splitlines()) == 1 and native.stdout == ""
        # the same words after the program's name
        assert native.stderr.strip().removeprefix("mmp_plan: error: ") == py.stderr.strip().removeprefix(
            "mmp: error: "
        ).replace('"', "'"), lines


def test_png_and_other_images_are_refused_by_the_binary_only(tmp_path):
    png = REPO / "examples" / "rooms.png"
    shutil.copy(png, tmp_path / "rooms.png")
    (tmp_path / "p.yaml").write_text("image: rooms.png\nresolution: 0.05\norigin: [-2.0, -1.5, 0.0]\n")
    done = run_plan("--map", tmp_path / "p.yaml", "--start", "5,5", "--goal", "70,50")
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"mmp_plan: error: {tmp_path / 'rooms.png'}: is a PNG image; mmp_plan reads PGM images only "
        "(P2 or P5; no image library in the binary): `mmp plan` reads PNG and other formats"
    )
    # ... which `mmp plan` reads
    assert plan_py("--map", tmp_path / "p.yaml", "--start", "5,5", "--goal", "70,50")["found"]


def test_pgm_p2_and_16_bit_maps_plan_as_in_python(tmp_path):
    # the same 3 x 2 map written four ways: 0 blocked, full scale free
    for name, data in {
        "p5_8": b"P5 3 2 255\n" + bytes([255, 0, 255, 255, 255, 255]),
        "p5_16": b"P5 3 2 65535\n" + b"".join(v.to_bytes(2, "big") for v in [65535, 0, 65535, 65535, 65535, 65535]),
        "p2_1000": b"P2\n# a comment\n3 2\n1000\n1000 0 1000\n1000 1000 1000\n",
        "p5_15": b"P5\n3 2\n15\n" + bytes([15, 0, 15, 15, 15, 15]),
    }.items():
        path = write_map(tmp_path, [], ["resolution: 1", "origin: [10, 20, 0]"], name=name, pgm=data)
        doc = plan("--map", path, "--start", "0,0", "--goal", "2,0", *CUT)
        assert doc["path"] == [[0, 0], [1, 1], [2, 0]], name
        assert doc["path_world"] == [[10.5, 21.5], [11.5, 20.5], [12.5, 21.5]], name
        assert doc["path"] == plan_py("--map", path, "--start", "0,0", "--goal", "2,0", *CUT)["path"]


# ------------------------------------------------------------------ dropped_reasons


def test_dropped_reasons_beside_dropped_waypoints():
    demo = REPO / "examples" / "demo_scene.json"
    scene = load_map(str(demo))
    occ = scene.occupancy
    blocked = [(x, y) for y in range(2, scene.height - 2) for x in range(2, scene.width - 2) if occ[y, x]]
    free = [(x, y) for y in range(2, scene.height - 2) for x in range(2, scene.width - 2) if not occ[y, x]]
    b1, b2, f1 = blocked[0], blocked[len(blocked) // 2], free[len(free) // 2]
    text = f"{b1[0]},{b1[1]};{f1[0]},{f1[1]};{b2[0]},{b2[1]}"
    doc = plan("--map", demo, "--waypoints", text)
    assert doc["dropped_waypoints"] == [list(b1), list(b2)]  # unchanged: points only
    assert doc["dropped_reasons"] == ["blocked", "blocked"]
    assert [w for w in doc["waypoints"][1:-1]] == [list(f1)]
    py = plan_py("--map", demo, "--waypoints", text, "--method", "llm-astar")
    assert [[p, why] for p, why in zip(doc["dropped_waypoints"], doc["dropped_reasons"])] == py["dropped_waypoints"]
    # none dropped: an empty list beside an empty list
    clean = plan("--map", demo, "--waypoints", f"{f1[0]},{f1[1]}")
    assert clean["dropped_waypoints"] == [] and clean["dropped_reasons"] == []


def test_dropped_reasons_under_compat_are_the_filters():
    demo = REPO / "examples" / "demo_scene.json"
    scene = load_map(str(demo))
    # (1, 1) is free but outside the published code's strict interior; a blocked interior cell; a free one.
    occ = scene.occupancy
    inner_blocked = next((x, y) for y in range(2, scene.height - 2) for x in range(2, scene.width - 2) if occ[y, x])
    inner_free = next((x, y) for y in range(5, scene.height - 2) for x in range(5, scene.width - 2) if not occ[y, x])
    points = [(1, 1), inner_blocked, inner_free]
    text = ";".join(f"{x},{y}" for x, y in points)
    doc = plan("--map", demo, "--waypoints", text, "--compat", "llm-astar")
    kept, dropped = _core.llm_astar_waypoints(
        scene.grid, scene.horizontal_barriers, scene.vertical_barriers, scene.queries[0].start,
        scene.queries[0].goal, points,
    )  # fmt: skip
    assert doc["dropped_waypoints"] == [list(p) for p in dropped] and len(dropped) >= 1
    assert doc["dropped_reasons"] == ["llm-astar filter"] * len(dropped)
    py = plan_py("--map", demo, "--waypoints", text, "--method", "llm-astar", "--compat", "llm-astar")
    assert [[p, why] for p, why in zip(doc["dropped_waypoints"], doc["dropped_reasons"])] == py["dropped_waypoints"]


def test_help_names_the_new_flags():
    done = run_plan("--help")
    assert done.returncode == 0
    for word in ("--frame cell|world", "--unknown blocked|free", "path_world", "dropped_reasons", ".yaml"):
        assert word in done.stdout
