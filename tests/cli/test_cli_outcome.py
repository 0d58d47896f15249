"""What both planning CLIs say beyond the search's counts (docs/design.md
section 9.1): exit 3 for a query without a path (the output still printed),
metres under a world frame (`length_world`, `resolution`, the text line), and
a start or goal on a cell the ROS image left unknown named as such, with the
flag that frees it. Every case runs the real programs (`mmp` in a Python
process, the installed `mmp_plan`) on files written here; expected values are
worked out by hand from the maps below."""

import json
import math
import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mmp_astar.maps import load_map

from run_helpers import mmp, mmp_plan_binary, mmp_process


def run_native(*args):
    return subprocess.run([mmp_plan_binary(), *map(str, args)], capture_output=True, text=True, timeout=60)


def run_python(*args):
    return mmp("plan", "--method", "astar", "--json", *args, timeout=120)


CLIS = {"mmp plan": run_python, "mmp_plan": run_native}


def walled_map(folder: Path) -> Path:
    """5 x 3, column x = 2 blocked top to bottom: (0, 0) and (4, 0) are apart."""
    p = folder / "walled.map"
    p.write_text("type octile\nheight 3\nwidth 5\nmap\n" + "..@..\n" * 3)
    return p


def ros_map(folder: Path, rows, resolution=0.25, origin=(-1.0, 2.0)) -> Path:
    """A P5 PGM (first row = the top) and its map_server YAML."""
    h, w = len(rows), len(rows[0])
    (folder / "m.pgm").write_bytes(b"P5\n%d %d\n255\n" % (w, h) + bytes(v for row in rows for v in row))
    p = folder / "m.yaml"
    p.write_text(f"image: m.pgm\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]}, 0.0]\nnegate: 0\n")
    return p


FREE, OCC, UNK = 255, 0, 128  # p = 0, 1 and 0.498: free, occupied, unknown at the default thresholds


# ------------------------------------------------------------------ exit 3: no path


@pytest.mark.parametrize("cli", CLIS)
def test_walled_off_goal_exits_3_with_the_json(tmp_path, cli):
    done = CLIS[cli]("--map", walled_map(tmp_path), "--start", "0,0", "--goal", "4,0")
    assert done.returncode == 3, done.stderr
    doc = json.loads(done.stdout)
    assert doc["found"] is False and doc["path"] == []
    assert done.stderr == ""  # no path is an outcome, not an error message


def test_walled_off_goal_exits_3_in_text_output(tmp_path):
    # The real entry point: exit 3 is the process's status, as a shell script reads it.
    done = mmp_process("plan", "--method", "astar", "--map", walled_map(tmp_path), "--start", "0,0", "--goal", "4,0")
    assert done.returncode == 3, done.stderr
    row = next(line for line in done.stdout.splitlines() if line.startswith("astar "))
    assert row.split()[1] == "no"


def test_native_corridor_walled_off_exits_3(tmp_path):
    done = run_native("--map", walled_map(tmp_path), "--start", "0,0", "--goal", "4,0", "--corridor")
    assert done.returncode == 3, done.stderr
    doc = json.loads(done.stdout)
    assert doc["found"] is False and "corridor" in doc


@pytest.mark.parametrize("cli", CLIS)
def test_a_path_found_exits_0_and_bad_input_2(tmp_path, cli):
    found = CLIS[cli]("--map", walled_map(tmp_path), "--start", "0,0", "--goal", "1,2")
    assert found.returncode == 0, found.stderr
    assert json.loads(found.stdout)["found"] is True
    bad = CLIS[cli]("--map", walled_map(tmp_path), "--start", "2,0", "--goal", "4,0")  # start on the wall
    assert bad.returncode == 2
    assert "start (2, 0) is on a blocked cell" in bad.stderr


# ------------------------------------------------------------------ --frame world: metres


# 4 x 4, all free, resolution 0.25, origin (-1, 2): cell (0, 3) is the lower
# left, centre (-0.875, 2.125); (3, 0) the upper right, centre (-0.125, 2.875).
# Corner to corner is three diagonal steps whatever the corner rule (no cell
# is blocked): 3 sqrt 2 cells, 0.75 sqrt 2 m.
OPEN_ROWS = [[FREE] * 4 for _ in range(4)]
OPEN_LENGTH = 3 * math.sqrt(2)


@pytest.mark.parametrize("cli", CLIS)
def test_world_frame_json_gives_metres_beside_length(tmp_path, cli):
    path = ros_map(tmp_path, OPEN_ROWS)
    done = CLIS[cli]("--map", path, "--frame", "world", "--start=-0.9,2.1", "--goal=-0.1,2.9")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["start"] == [0, 3] and doc["goal"] == [3, 0]
    assert doc["length"] == pytest.approx(OPEN_LENGTH)
    assert doc["resolution"] == 0.25
    assert doc["length_world"] == pytest.approx(0.75 * math.sqrt(2))
    keys = list(doc)
    assert keys[keys.index("length") + 1 : keys.index("length") + 3] == ["length_world", "resolution"]


def test_world_frame_text_output_prints_metres(tmp_path):
    path = ros_map(tmp_path, OPEN_ROWS)
    done = mmp("plan", "--method", "astar", "--map", path, "--frame", "world", "--start=-0.9,2.1", "--goal=-0.1,2.9")
    assert done.returncode == 0, done.stderr
    line = next(line for line in done.stdout.splitlines() if line.startswith("world: "))
    metres = f"{0.75 * math.sqrt(2):.6g}"
    assert line == f"world: length {metres} m (0.25 m per cell), start (-0.875, 2.125) m -> goal (-0.125, 2.875) m"


def test_world_frame_no_path_says_so_in_metres_line(tmp_path):
    rows = [[FREE, OCC, FREE], [FREE, OCC, FREE]]
    path = ros_map(tmp_path, rows, resolution=0.5, origin=(0.0, 0.0))
    done = mmp("plan", "--method", "astar", "--map", path, "--frame", "world", "--start=0.2,0.2", "--goal=1.3,0.2")
    assert done.returncode == 3, done.stderr
    assert "world: no path (0.5 m per cell), start (0.25, 0.25) m -> goal (1.25, 0.25) m" in done.stdout


@pytest.mark.parametrize("cli", CLIS)
def test_world_fields_follow_the_map_not_the_flag(tmp_path, cli):
    """A map with a frame gives metres in cell frame too, as path_world; a
    map without one gives neither."""
    framed = json.loads(CLIS[cli]("--map", ros_map(tmp_path, OPEN_ROWS), "--start", "0,0", "--goal", "3,0").stdout)
    assert framed["length_world"] == pytest.approx(0.75) and framed["resolution"] == 0.25
    plain = json.loads(CLIS[cli]("--map", walled_map(tmp_path), "--start", "0,0", "--goal", "1,0").stdout)
    assert "length_world" not in plain and "resolution" not in plain


# ------------------------------------------------------------------ unknown cells


# 3 x 2: the top row free; the bottom row unknown, occupied, unknown.
UNKNOWN_ROWS = [[FREE, FREE, FREE], [UNK, OCC, UNK]]


@pytest.mark.parametrize("cli", CLIS)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_endpoint_on_an_unknown_cell_names_unknown_free(tmp_path, cli, which):
    path = ros_map(tmp_path, UNKNOWN_ROWS)
    points = {"start": "0,0", "goal": "2,0", which: "0,1" if which == "start" else "2,1"}
    done = CLIS[cli]("--map", path, "--start", points["start"], "--goal", points["goal"])
    assert done.returncode == 2
    cell = "(0, 1)" if which == "start" else "(2, 1)"
    assert done.stderr.strip().endswith(
        f"{which} {cell} is on an unknown cell of m.yaml (unknown cells are blocked unless --unknown free)"
    )
    freed = CLIS[cli]("--map", path, "--start", points["start"], "--goal", points["goal"], "--unknown", "free")
    assert freed.returncode == 0, freed.stderr
    assert json.loads(freed.stdout)["found"] is True


@pytest.mark.parametrize("cli", CLIS)
def test_endpoint_on_an_occupied_cell_stays_blocked(tmp_path, cli):
    done = CLIS[cli]("--map", ros_map(tmp_path, UNKNOWN_ROWS), "--start", "0,0", "--goal", "1,1", "--unknown", "free")
    assert done.returncode == 2
    assert "goal (1, 1) is on a blocked cell" in done.stderr and "unknown" not in done.stderr


def test_unknown_mask_is_the_images_unknown_cells_and_travels(tmp_path):
    scene = load_map(str(ros_map(tmp_path, UNKNOWN_ROWS)), unknown="free")
    expected = np.array([[False, False, False], [True, False, True]])
    assert np.array_equal(scene.unknown_mask, expected)
    assert [scene.cell_unknown(c) for c in [(0, 1), (1, 1), (2, 1), (0, 0), (5, 5), (-1, 0)]] == [
        True,
        False,
        True,
        False,
        False,
        False,
    ]
    assert np.array_equal(pickle.loads(pickle.dumps(scene)).unknown_mask, expected)
    assert load_map(str(walled_map(tmp_path))).unknown_mask is None
