"""Travel costs from the robot's size and from saved costmaps, through
`mmp plan`, mmp_plan and Python (docs/design.md section 14).

The expected costs come from this file: a costmap PGM's bytes read by hand,
Nav2's value rule and Smac 2D's scaling written out, a brute-force distance to
the nearest obstacle and test_costs_search's Dijkstra; none of it shares code
with the core.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import mmp_astar

from reference_costs import dijkstra, nav2_costs
from repo_paths import REPO
from run_helpers import mmp, mmp_plan_binary

ROOMS = REPO / "examples" / "rooms.yaml"
COSTMAP = REPO / "examples" / "rooms_costmap.pgm"
QUERY = ["--start", "5,50", "--goal", "70,15"]


def run_binary(*args):
    return subprocess.run([mmp_plan_binary(), *map(str, args)], capture_output=True, text=True, timeout=60)


def both(*args, status=0):
    """(mmp plan --json, mmp_plan) documents for the same flags, A* in both
    (in the same mode: the two programs' defaults differ)."""
    py = mmp("plan", "--method", "astar", "--json", "--mode", "reference", *args)
    native = run_binary("--mode", "reference", *args)
    for proc in (py, native):
        assert proc.returncode == status, proc.stderr
    return json.loads(py.stdout), json.loads(native.stdout)


def refused_by_both(*args, message: str, python=True, binary=True):
    """One line on stderr naming the problem, exit 2, nothing on stdout."""
    runs = ([mmp("plan", "--method", "astar", *args)] if python else []) + ([run_binary(*args)] if binary else [])
    for proc in runs:
        assert proc.returncode == 2, (proc.returncode, proc.stderr)
        assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert proc.stdout == ""
    return runs


def occupancy(path=ROOMS) -> np.ndarray:
    return np.asarray(mmp_astar.load_map(str(path)).occupancy, bool)


def brute_clearance(occ, cells, res):
    ys, xs = np.nonzero(occ)
    return [math.sqrt(float(np.min((xs - x) ** 2 + (ys - y) ** 2))) * res for x, y in cells]


def read_pgm_by_hand(path: Path) -> np.ndarray:
    """A P5 file of maxval 255 as map_saver writes it: header tokens, one whitespace byte, the bytes."""
    data = path.read_bytes()
    parts = data.split(maxsplit=4)
    assert parts[0] == b"P5" and parts[3] == b"255"
    w, h = int(parts[1]), int(parts[2])
    return np.frombuffer(data[len(data) - w * h :], np.uint8).reshape(h, w)


def smac_costs(values: np.ndarray, m=2.0, unknown_free=False) -> np.ndarray:
    """Nav2's meanings, Smac 2D's scaling: 253/254 block, 255 per the unknown rule, 1 + m c / 252 else."""
    out = 1.0 + m * values.astype(np.float64) / 252.0
    out[values >= 253] = math.inf
    out[values == 255] = 1.0 if unknown_free else math.inf
    return out


# --- section 1: the robot flags in mmp_plan, as in mmp plan ---------------------------------------


@pytest.mark.parametrize(
    ("extra", "res", "radii"),
    [
        (["--robot-radius", "0.08", "--inflation-radius", "0.42", "--cost-scaling-factor", "5"], 0.05, (0.08, 0.42, 5)),
        (["--robot-radius", "0.08", "--cost-travel-multiplier", "3.5"], 0.05, (0.08, 0.55, 10, 3.5)),
    ],
)
def test_robot_flags_give_the_same_cost_and_clearance_in_both_programs(extra, res, radii):
    """Same map and query: the same path, cost and clearance in `mmp plan
    --json` and mmp_plan; the cost is this file's Dijkstra over Nav2's formula,
    and every path cell keeps more than the robot radius from every obstacle."""
    py, native = both("--map", ROOMS, *QUERY, *extra)
    occ = occupancy()
    r, reach, k, *m = radii
    costs, _, _ = nav2_costs(occ, res, r, reach, k, *m)
    assert py["found"] and native["found"]
    assert py["path"] == native["path"]
    assert py["cost"] == pytest.approx(native["cost"], rel=1e-12)
    assert py["clearance"] == native["clearance"]
    assert native["cost"] == pytest.approx(dijkstra(occ, costs, (5, 50), (70, 15), native["diagonal"]), rel=1e-5)
    clear = brute_clearance(occ, native["path"], res)
    assert min(clear) > r and native["clearance"] == pytest.approx(min(clear), rel=1e-6)


def test_every_path_cell_keeps_the_radius_in_python_too():
    """mmp_astar.search on mmp_astar.inflate's costs: the path keeps clear by
    more than R and costs what mmp_plan's does."""
    scene = mmp_astar.load_map(str(ROOMS))
    costs = mmp_astar.inflate(scene, robot_radius=0.08)
    r = mmp_astar.search(scene.grid, (5, 50), (70, 15), costs=costs, diagonal="no-corner-cut")
    assert r.found and min(brute_clearance(occupancy(), r.path, 0.05)) > 0.08
    native = json.loads(run_binary("--map", ROOMS, *QUERY, "--robot-radius", "0.08").stdout)
    assert r.cost == pytest.approx(native["cost"], rel=1e-9)


def test_cells_without_a_frame():
    """maze.map has no world frame: radii in cells in both programs."""
    maze = REPO / "examples" / "maze.map"
    q = ["--start", "1,1", "--goal", "61,61"]
    py, native = both("--map", maze, *q, "--robot-radius", "0.5", "--inflation-radius", "2.5")
    occ = occupancy(maze)
    costs, _, _ = nav2_costs(occ, 1.0, 0.5, 2.5)
    start, goal = tuple(native["start"]), tuple(native["goal"])
    assert py["cost"] == pytest.approx(native["cost"], rel=1e-12) and py["clearance"] == native["clearance"] == 1.0
    assert native["cost"] == pytest.approx(dijkstra(occ, costs, start, goal, native["diagonal"]), rel=1e-5)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--inflation-radius", "1"], "--inflation-radius need --robot-radius"),
        (["--cost-scaling-factor", "1"], "--cost-scaling-factor need --robot-radius"),
        (["--robot-radius", "0.1", "--compat", "llm-astar"], "--compat llm-astar takes no costs"),
        (["--robot-radius", "-1"], "robot_radius must be a finite number >= 0"),
        (["--robot-radius", "0.6"], "inflation_radius (0.55) must be >= robot_radius (0.6)"),
        (["--robot-radius", "nan"], "robot_radius"),
        (["--robot-radius", "0.1", "--cost-travel-multiplier", "1e7"], "cost_travel_multiplier must be <= 1e+06"),
        (["--robot-radius", "0.1", "--costs", str(COSTMAP)], "--costs and --robot-radius are exclusive"),
        (["--costs", str(COSTMAP), "--inflation-radius", "1"], "--inflation-radius need --robot-radius"),
        (["--costs", str(COSTMAP), "--compat", "llm-astar"], "drop --costs"),
    ],
)
def test_bad_robot_flags_are_one_line_exit_2_in_both(extra, message):
    refused_by_both("--map", ROOMS, *QUERY, *extra, message=message)


def test_robot_radius_x_is_not_a_number_in_both():
    refused_by_both("--map", ROOMS, *QUERY, "--robot-radius", "x", message="'x' is not a number")


# --- section 2: a saved costmap -------------------------------------------------------------------


def test_the_example_costmap_is_nav2s_inflation_of_the_rooms_map():
    """examples/rooms_costmap.pgm (scripts/make_example_maps.py): 254 on
    obstacles, 253 within 0.08 m, 252 exp(-10 (d - 0.08)) truncated to 0.55 m, 0 beyond."""
    values = read_pgm_by_hand(COSTMAP)
    occ = occupancy()
    h, w = occ.shape
    assert values.shape == (h, w)
    d = np.array(brute_clearance(occ, [(x, y) for y in range(h) for x in range(w)], 0.05)).reshape(h, w)
    expected = np.where(d <= 0.55, np.floor(252 * np.exp(-10 * (d - 0.08))), 0)
    expected = np.where(d <= 0.08, 253, expected)
    expected = np.where(occ, 254, expected)
    assert np.array_equal(values, expected.astype(np.uint8))


@pytest.mark.parametrize("multiplier", [None, "0.5"])
def test_the_example_costmap_plans_with_its_values_in_both(multiplier):
    """mmp plan --costs and mmp_plan --costs: the cost is this file's Dijkstra
    over the PGM's values read by hand (Smac 2D's 1 + m c / 252), no path cell is
    lethal or inscribed, the clearance is the path's least distance."""
    extra = ["--costs", COSTMAP] + ([] if multiplier is None else ["--cost-travel-multiplier", multiplier])
    py, native = both("--map", ROOMS, *QUERY, *extra)
    values = read_pgm_by_hand(COSTMAP)
    costs = smac_costs(values, 2.0 if multiplier is None else float(multiplier))
    occ = occupancy()
    assert py["path"] == native["path"] and py["clearance"] == native["clearance"]
    assert py["cost"] == pytest.approx(native["cost"], rel=1e-12)
    assert native["cost"] == pytest.approx(dijkstra(occ, costs, (5, 50), (70, 15), native["diagonal"]), rel=1e-5)
    assert all(values[y, x] < 253 for x, y in native["path"])
    assert native["clearance"] == pytest.approx(min(brute_clearance(occ, native["path"], 0.05)), rel=1e-6)


def test_a_png_and_a_plain_pgm_of_the_same_values_plan_alike(tmp_path):
    """Pillow reads the PNG, the core the P2 PGM: the same costs as the example's P5."""
    from PIL import Image

    values = read_pgm_by_hand(COSTMAP)
    png = tmp_path / "c.png"
    Image.fromarray(values).save(png)
    p2 = tmp_path / "c.pgm"
    h, w = values.shape
    p2.write_text(f"P2\n# a comment\n{w} {h}\n255\n" + "\n".join(" ".join(map(str, row)) for row in values) + "\n")
    ref, _ = both("--map", ROOMS, *QUERY, "--costs", COSTMAP)
    via_png = json.loads(mmp("plan", "--method", "astar", "--json", "--map", ROOMS, *QUERY, "--costs", png).stdout)
    py, native = both("--map", ROOMS, *QUERY, "--costs", p2)
    assert via_png["cost"] == py["cost"] == native["cost"] == ref["cost"]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_a_npy_of_travel_costs_plans_with_them_in_both(tmp_path, dtype):
    """A .npy holds float travel costs as they are (np.save's file, read by the
    core's bounded reader in both programs)."""
    occ = occupancy()
    rng = np.random.default_rng(5)
    costs = (1 + rng.random(occ.shape) * 3).astype(dtype)
    costs[20:25, 30:34] = np.inf
    path = tmp_path / "c.npy"
    np.save(path, costs)
    py, native = both("--map", ROOMS, *QUERY, "--costs", path)
    assert py["cost"] == native["cost"] and py["path"] == native["path"]
    expected = dijkstra(occ, costs.astype(np.float64), (5, 50), (70, 15), native["diagonal"])
    assert native["cost"] == pytest.approx(expected, rel=1e-5)
    refused_by_both(
        "--map", ROOMS, *QUERY, "--costs", path, "--cost-travel-multiplier", "1", message="a .npy holds travel costs"
    )


def write_map(folder: Path, w: int, h: int) -> Path:
    path = folder / "open.map"
    path.write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join("." * w for _ in range(h)) + "\n")
    return path


def test_unknown_cells_block_by_default_and_cost_1_when_free(tmp_path):
    """A column of 255 across an open map: no path by default (exit 3, the
    reason in one line); --unknown free: a plain straight path of cost 1 a step."""
    w, h = 12, 6
    values = np.full((h, w), 40, np.uint8)
    values[:, 6] = 255
    costmap = tmp_path / "c.pgm"
    costmap.write_bytes(f"P5\n{w} {h}\n255\n".encode() + values.tobytes())
    m = write_map(tmp_path, w, h)
    q = ["--map", m, "--start", "1,2", "--goal", "10,2", "--costs", costmap]
    py, native = both(*q, status=3)
    assert not py["found"] and not native["found"] and py["reason"] == native["reason"]
    assert native["reason"].startswith(f"no path on the costmap {costmap}: its blocking cells cut every way")
    stderr = run_binary(*q).stderr.strip().splitlines()
    assert stderr == ["mmp_plan: " + native["reason"]]
    py, native = both(*q, "--unknown", "free")
    per = 1 + 2 * 40 / 252
    assert native["cost"] == pytest.approx(8 * per + 1, rel=1e-6) and py["cost"] == native["cost"]


def pgm(w, h, maxval=255, body=None) -> bytes:
    return f"P5\n{w} {h}\n{maxval}\n".encode() + (bytes(w * h) if body is None else body)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (pgm(79, 60), "the costmap is 79 x 60 cells, the map is 80 x 60"),
        (pgm(80, 60, 65535, bytes(2 * 80 * 60)), "a costmap is an 8-bit image (PGM maxval 255"),
        (pgm(80, 60, 100), "this one has maxval 100"),
        (pgm(80, 60, body=bytes(100)), "PGM data ends early"),
        (b"P6\n80 60\n255\n" + bytes(3 * 80 * 60), "is not a PGM image"),
        (b"", "is not a PGM image"),
    ],
)
def test_bad_costmap_files_are_one_line_exit_2_in_both(tmp_path, content, message):
    path = tmp_path / "c.pgm"
    path.write_bytes(content)
    refused_by_both("--map", ROOMS, *QUERY, "--costs", path, message=message)


def test_missing_and_folder_costmaps(tmp_path):
    refused_by_both("--map", ROOMS, *QUERY, "--costs", tmp_path / "none.pgm", message="cannot read file")
    folder = tmp_path / "d.pgm"
    folder.mkdir()
    refused_by_both("--map", ROOMS, *QUERY, "--costs", folder, message="is a directory")


def test_a_huge_sparse_costmap_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.pgm"
    with open(path, "wb") as fh:
        fh.write(b"P5\n80 60\n255\n")
        fh.truncate((1 << 30) + 1)
    refused_by_both(
        "--map", ROOMS, *QUERY, "--costs", path, message="file is larger than the limit of 1073741824 bytes"
    )


def npy_bytes(header: str, body: bytes = b"", version=(1, 0)) -> bytes:
    """A .npy written by hand: magic, version, header length, header, data."""
    head = header.encode("latin1")
    size = len(head).to_bytes(2 if version[0] == 1 else 4, "little")
    return b"\x93NUMPY" + bytes(version) + size + head + body


ONES = np.ones((60, 80)).tobytes()
HEAD = "'descr': '<f8', 'fortran_order': False, 'shape': (60, 80)"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: np.save(p, np.full((60, 80), np.nan)), "cell (0, 0) costs nan: a cost is a number >= 1"),
        (lambda p: np.save(p, np.full((60, 80), 0.5)), "cell (0, 0) costs 0.5: a cost is a number >= 1"),
        (lambda p: np.save(p, np.full((60, 80), -np.inf)), "costs -inf: a cost is a number >= 1"),
        (lambda p: np.save(p, np.full((60, 80), 1e300)), "costs 1e+300, beyond float32"),
        (lambda p: np.save(p, np.ones((60, 81))), "the costs are 81 x 60 cells, the map is 80 x 60"),
        (lambda p: np.save(p, np.ones(4800)), "the costs are 4800 cells, the map is 80 x 60"),
        (lambda p: np.save(p, np.ones((60, 80), np.int32)), "holds little-endian float32 or float64"),
        (lambda p: np.save(p, np.ones((60, 80), ">f8")), "this one '>f8'"),
        (lambda p: np.save(p, np.ones((60, 80), object), allow_pickle=True), "this one '|O'"),
        (lambda p: np.save(p, np.asfortranarray(np.ones((60, 80)))), "a Fortran-ordered .npy is not read"),
        (lambda p: p.write_bytes(b"not numpy"), "is not a .npy file"),
        (lambda p: p.write_bytes(npy_bytes("{" + HEAD + ", }", ONES[:-8])), "data ends early"),
        (lambda p: p.write_bytes(npy_bytes("{'descr': '<f8', 'shape': (60, 80)}", ONES)), "has no 'fortran_order'"),
        (lambda p: p.write_bytes(npy_bytes("{" + HEAD + ", 'x': 1}", ONES)), "a value that is not"),
        (lambda p: p.write_bytes(npy_bytes("{'descr': '<f8', " + HEAD + "}", ONES)), "names 'descr' twice"),
        (lambda p: p.write_bytes(npy_bytes("{" + HEAD, ONES)), "is not a dict literal"),
        (lambda p: p.write_bytes(npy_bytes("{" + HEAD + "}x", ONES)), "text after its dict"),
        (lambda p: p.write_bytes(npy_bytes("{" + HEAD + "}", ONES, (9, 0))), "format version 9"),
        (lambda p: p.write_bytes(b"\x93NUMPY\x01\x00\xff\xff{}"), "header ends early"),
    ],
)  # fmt: skip
def test_bad_npy_costs_are_one_line_exit_2_in_both(tmp_path, make, message):
    path = tmp_path / "c.npy"
    make(path)
    refused_by_both("--map", ROOMS, *QUERY, "--costs", path, message=message)


def test_npy_format_2_and_3_headers_are_read(tmp_path):
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (60, 80), }"
    body = np.full((60, 80), 2, np.float32).tobytes()
    for version in ((2, 0), (3, 0)):
        path = tmp_path / f"v{version[0]}.npy"
        path.write_bytes(npy_bytes(header, body, version))
        py, native = both("--map", ROOMS, *QUERY, "--costs", path)
        assert native["cost"] == py["cost"] == pytest.approx(2 * native["length"])


def test_png_costmaps_of_another_depth_are_refused(tmp_path):
    from PIL import Image

    path = tmp_path / "c.png"
    Image.new("RGB", (80, 60)).save(path)
    refused_by_both("--map", ROOMS, *QUERY, "--costs", path, message="this PNG has mode RGB", binary=False)
    Image.new("I;16", (80, 60)).save(path)
    refused_by_both("--map", ROOMS, *QUERY, "--costs", path, message="a costmap is an 8-bit gray image", binary=False)


# --- section 3: what a robot cannot do -----------------------------------------------------------


def test_a_start_inside_the_inflated_zone_names_its_clearance_in_both():
    refused_by_both(
        "--map", ROOMS, "--start", "1,1", "--goal", "70,15", "--robot-radius", "0.1",
        message="start (1, 1) is inside the robot's inflated zone: its clearance 0.05 m is within the robot radius 0.1",
    )  # fmt: skip
    refused_by_both(
        "--map", REPO / "examples" / "maze.map", "--start", "1,1", "--goal", "61,61", "--robot-radius", "1",
        "--inflation-radius", "2", message="start (1, 1) is inside the robot's inflated zone: its clearance 1 cells",
    )  # fmt: skip
    refused_by_both(
        "--map", ROOMS, "--start", "5,50", "--goal", "1,1", "--costs", COSTMAP,
        message=f"goal (1, 1) is on a cell the costmap {COSTMAP} blocks (value 253, inscribed)",
    )  # fmt: skip


def test_a_door_narrower_than_the_robot_is_no_path_exit_3_with_the_reason():
    """The rooms' doors are 3 cells (0.15 m) wide: a robot of radius 0.1 m
    cannot pass one (its centre would be 0.1 m from the jamb), though the
    occupancy map has a path."""
    q = ["--map", ROOMS, *QUERY, "--robot-radius", "0.1"]
    py, native = both(*q, status=3)
    reason = (
        "no path for a robot of radius 0.1 m: every way from start to goal passes within 0.1 m of an obstacle "
        "(the occupancy map alone has a path)"
    )
    for doc in (py, native):
        assert doc["found"] is False and doc["reason"] == reason and doc["clearance"] is None
    assert run_binary(*q).stderr.strip() == "mmp_plan: " + reason
    assert mmp("plan", "--method", "astar", "--json", *q).stderr.strip() == "mmp: " + reason
    text = mmp("plan", "--method", "astar", *q)
    assert text.returncode == 3 and f"cost: {reason}" in text.stdout.splitlines()
    assert "reason" not in both("--map", ROOMS, *QUERY, "--robot-radius", "0.08")[1]


def test_no_path_on_the_map_itself_gives_no_robot_reason(tmp_path):
    """A wall the occupancy map has: found false, exit 3, no reason (not the robot's fault)."""
    m = tmp_path / "wall.map"
    m.write_text("type octile\nheight 5\nwidth 9\nmap\n" + "\n".join(["....@...."] * 5) + "\n")
    py, native = both("--map", m, "--start", "1,2", "--goal", "7,2", "--robot-radius", "0.5", status=3)
    assert "reason" not in py and "reason" not in native


def test_help_names_the_robot_flags():
    out = run_binary("--help").stdout
    for flag in (
        "--robot-radius",
        "--inflation-radius",
        "--cost-scaling-factor",
        "--cost-travel-multiplier",
        "--costs",
    ):
        assert flag in out
