"""The map readers at their edges, both of them (Python: maps.py with
images.py over the core's YAML and PGM readers; native: io.cpp, ros_map.cpp, map_frame.cpp, as
mmp_plan reads): a NUL in a file name, the YAML size cap, a world frame
that overflows, ASCII-only numbers, the exact cell of a world point at a
cell border, one map per .scen, and .map rows (docs/design.md sections 4
and 12).

Every refusal is one line, exit 2; the expected cells of border points are
computed here with fractions from the decimal text, not by either reader.
"""

import json
import os
import random
import subprocess
import time
from fractions import Fraction

import pytest

from mmp_astar import InputError, _core
from mmp_astar.maps import load_map, load_maps

from ros_map_files import run_plan, write_map
from run_helpers import mmp


def one_line_error(done, *words):
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    for w in words:
        assert w in done.stderr, (w, done.stderr)


# ------------------------------------------------------------------ a NUL in image:


# A NUL written as YAML's escape reaches the image name; a raw NUL byte is no
# YAML text at all (YAML allows printable characters only).
@pytest.mark.parametrize(
    "text, message",
    [
        (b'image: "m.pgm\\0.png"\n', "image name holds a NUL byte"),
        (b"image: m.pgm\x00.png\n", "line 1 holds the control character U+0000 (YAML text is printable)"),
    ],
)
def test_a_nul_in_the_image_name_is_refused_everywhere(tmp_path, text, message):
    write_map(tmp_path, [[255, 255], [255, 255]], [], name="m")
    yaml = tmp_path / "cut.yaml"
    # The name up to the NUL is a real image: a reader that cuts there plans on it.
    yaml.write_bytes(text)
    ends = ["--start", "0,0", "--goal", "1,1"]
    one_line_error(mmp("plan", "--map", yaml, *ends), message)
    one_line_error(mmp("render", "--map", yaml, *ends, "--out", tmp_path / "x.png"), message)
    assert not (tmp_path / "x.png").exists()
    one_line_error(
        mmp("bench", "--dataset", yaml, "--methods", "astar", "--out", tmp_path / "out", "--strict"), message
    )
    one_line_error(run_plan("--map", yaml, *ends), message)
    for name in ("m.pgm\0x", "m.yaml\0x"):
        expected = f"'{tmp_path}/{name.replace(chr(0), chr(92) + 'x00')}': the file name holds a NUL byte"
        with pytest.raises(InputError) as py:
            load_map(str(tmp_path / name))
        with pytest.raises(InputError) as native:
            _core.load_maps(str(tmp_path / name))
        assert str(py.value) == str(native.value) == expected  # the message names the whole name


# ------------------------------------------------------------------ the YAML cap


def test_a_huge_sparse_yaml_is_refused_before_reading(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as fh:  # 4 GiB of holes: reading it would take minutes and gigabytes
        fh.write(b"image: m.pgm\n")
        fh.truncate(4 << 30)
    limit = _core.MAX_YAML_BYTES
    assert limit == 1 << 20
    message = f"{big}: file is larger than the limit of {limit} bytes"
    t0 = time.monotonic()
    with pytest.raises(InputError) as err:
        load_map(str(big))
    assert str(err.value) == message
    with pytest.raises(InputError) as err:
        _core.load_maps(str(big))
    assert str(err.value) == message
    done = run_plan("--map", big, "--start", "0,0", "--goal", "0,0")
    one_line_error(done, message)
    assert time.monotonic() - t0 < 10


def test_a_yaml_at_the_cap_is_still_read(tmp_path):
    path = write_map(tmp_path, [[255, 255]], [])
    text = open(path).read()
    with open(path, "a") as fh:  # comment lines up to exactly the cap
        fh.write("#" * (_core.MAX_YAML_BYTES - len(text) - 1) + "\n")
    assert os.path.getsize(path) == _core.MAX_YAML_BYTES
    assert load_map(path).width == 2 and _core.load_maps(path)[0].grid.width == 2
    with open(path, "a") as fh:
        fh.write("\n")
    with pytest.raises(InputError, match="larger than the limit"):
        load_map(path)


# ------------------------------------------------------------------ world extent


@pytest.mark.parametrize(
    "lines",
    [
        ["resolution: 1e308", "origin: [0.0, 0.0, 0.0]"],
        ["resolution: 1e307", "origin: [1.7e308, 0.0, 0.0]"],  # 1.7e308 + 3e307 overflows
        ["resolution: 1e300", "origin: [0.0, 1.7976931348623157e308, 0.0]"],
        ["resolution: 1e308"],  # no origin: the extent from 0 still overflows
    ],
)
def test_a_world_frame_that_overflows_is_refused(tmp_path, lines):
    path = write_map(tmp_path, [[255] * 3] * 2, lines)
    ends = ["--start", "0,0", "--goal", "2,1"]
    py = mmp("plan", "--map", path, "--json", *ends)
    one_line_error(py, "world extent is not finite")
    assert "Infinity" not in py.stdout
    native = run_plan("--map", path, *ends)
    one_line_error(native, "world extent is not finite")
    assert py.stderr.split("error: ", 1)[1] == native.stderr.split("error: ", 1)[1]


def test_a_large_finite_frame_still_loads(tmp_path):
    path = write_map(tmp_path, [[255] * 3] * 2, ["resolution: 1e300", "origin: [1e307, -1e307, 0.0]"])
    doc = json.loads(mmp("plan", "--map", path, "--json", "--start", "0,0", "--goal", "2,1").stdout)
    assert all(map(lambda v: abs(v) < 1.8e308, sum(doc["path_world"], [])))


# ------------------------------------------------------------------ ASCII digits only


@pytest.mark.parametrize(
    "line", ["resolution: \uff10.\uff10\uff15", "origin: [\u0661, 0.0, 0.0]", "occupied_thresh: \u0660.\u0669"]
)
def test_yaml_numbers_in_other_scripts_are_refused_by_both(tmp_path, line):
    path = write_map(tmp_path, [[255, 255]], ["resolution: 0.05", "origin: [0.0, 0.0, 0.0]", line])
    with pytest.raises(InputError) as py:
        load_map(path)
    with pytest.raises(InputError) as native:
        _core.load_maps(path)
    assert str(py.value) == str(native.value)


def test_points_and_flags_in_other_scripts_are_refused_by_both(tmp_path):
    path = write_map(tmp_path, [[255] * 4] * 4, ["resolution: 0.5", "origin: [0.0, 0.0, 0.0]"])
    world = ["--frame", "world", "--goal", "0.2,0.2"]
    for start in ("\u0661,0.2", "0.2,\uff11"):
        py, native = (
            mmp("plan", "--map", path, "--start", start, *world),
            run_plan("--map", path, "--start", start, *world),
        )
        one_line_error(py, "is not X,Y in metres")
        one_line_error(native, "is not X,Y in metres")
    cells = ["--start", "0,0", "--goal", "1,1"]
    for flag in (
        ["--start", "\u0661,0", "--goal", "1,1"],
        [*cells, "--query-index", "\u0660"],
        [*cells, "--alpha", "\u0660.5"],
    ):
        assert mmp("plan", "--map", path, *flag).returncode == 2, flag
        assert run_plan("--map", path, *flag).returncode == 2, flag


# ------------------------------------------------------------------ the cell of a border point


def exact_cell(text, origin_text, resolution_text, size):
    """floor((x - o) / r) on the decimal texts, with fractions."""
    q = (Fraction(text) - Fraction(origin_text)) / Fraction(resolution_text)
    return q.numerator // q.denominator


def test_rooms_border_point_lands_right():
    rooms = load_map("examples/rooms.yaml")  # origin [-2.0, -1.5], resolution 0.05
    assert rooms.to_cell((-1.85, -1.5))[0] == 3  # 0.15 / 0.05 = 3 exactly; the double quotient floors to 2
    assert rooms.to_cell((-1.85 + 1e-9, -1.5))[0] == 3 and rooms.to_cell((-1.850001, -1.5))[0] == 2


def test_border_points_agree_with_fractions_in_both_readers(tmp_path):
    rng = random.Random(7)
    for trial in range(6):
        res = rng.choice(["0.05", "0.1", "0.025", "0.3", "0.01", "0.07"])
        ox = f"{rng.randint(-400, 400) / 20:.2f}"
        oy = f"{rng.randint(-400, 400) / 20:.2f}"
        w = h = 60
        path = write_map(
            tmp_path, [[255] * w] * h, [f"resolution: {res}", f"origin: [{ox}, {oy}, 0.0]"], name=f"g{trial}"
        )
        scene = load_map(path)
        points, expected = [], []
        for _ in range(150):
            kx, ky = rng.randint(1, w - 1), rng.randint(1, h - 1)
            # the border itself as typed decimals, or one digit beside it
            nudge = rng.choice([Fraction(0), Fraction(0), Fraction(1, 10**6), Fraction(-1, 10**6)])
            fx = Fraction(ox) + kx * Fraction(res) + nudge
            fy = Fraction(oy) + ky * Fraction(res) + nudge
            tx, ty = (f"{float(v)!r}" for v in (fx, fy))
            points.append(f"{tx},{ty}")
            cx = exact_cell(tx, ox, res, w)
            cy = h - 1 - exact_cell(ty, oy, res, h)
            expected.append([cx, cy])
            assert list(scene.to_cell((float(tx), float(ty)))) == [cx, cy], (tx, ty, ox, oy, res)
        # mmp_plan reads the same texts (its waypoint list is the cells it mapped them to)
        start, goal = points[0], points[1]
        doc = json.loads(
            subprocess.run(
                [*run_plan_args(path), "--start", start, "--goal", goal, "--waypoints", ";".join(points[2:])],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
        )
        assert doc["start"] == expected[0] and doc["goal"] == expected[1]
        assert doc["waypoints"] == [expected[0], *expected[2:], expected[1]]  # the target list


def run_plan_args(path):
    from run_helpers import mmp_plan_binary

    return [mmp_plan_binary(), "--map", path, "--frame", "world", "--diagonal", "always"]


# ------------------------------------------------------------------ .scen: one map


def test_a_scen_naming_two_maps_is_refused(tmp_path):
    for name in ("a.map", "b.map"):
        (tmp_path / name).write_text("type octile\nheight 2\nwidth 2\nmap\n..\n..\n")
    scen = tmp_path / "two.scen"
    scen.write_text("version 1\n0\ta.map\t2\t2\t0\t0\t1\t1\t1.41421356\n0\tb.map\t2\t2\t0\t0\t1\t0\t1\n")
    message = "line 3: entry names map 'b.map' but line 2 names 'a.map': a .scen must name one map"
    with pytest.raises(InputError, match=message):
        load_maps(str(scen))
    one_line_error(run_plan("--map", scen), message)
    one_line_error(mmp("plan", "--map", scen), message)
    # a path before the same base name is the same map (the loader looks it up beside the .scen)
    scen.write_text("version 1\n0\ta.map\t2\t2\t0\t0\t1\t1\t1.41421356\n0\tmaps/a.map\t2\t2\t0\t0\t1\t0\t1\n")
    assert len(load_map(str(scen)).queries) == 2
    scen.write_text("version 1\n0\ta.map\t2\t2\t0\t0\t1\t1\t1.41421356\n0\ta.map\t3\t2\t0\t0\t1\t0\t1\n")
    with pytest.raises(InputError, match="line 3: map size 3 x 2 differs from line 2's 2 x 2"):
        load_maps(str(scen))


# ------------------------------------------------------------------ .map rows


def test_map_rows_beyond_height_are_refused(tmp_path):
    path = tmp_path / "long.map"
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n...\n.@.\n")
    with pytest.raises(InputError, match="line 7: more rows than the header's height 2"):
        load_map(str(path))
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n...\n\n  \n")  # blank lines after are fine
    assert load_map(str(path)).height == 2


def test_map_non_ascii_row_names_the_byte(tmp_path):
    path = tmp_path / "e.map"
    path.write_text("type octile\nheight 1\nwidth 4\nmap\n..\u00e9.\n", encoding="utf-8")
    with pytest.raises(InputError) as err:
        load_map(str(path))
    assert (
        str(err.value) == f"{path}: row 0 (line 5): non-ASCII byte at column 2 (terrain is one ASCII character a cell)"
    )


def test_map_bom_is_named_u_feff(tmp_path):
    path = tmp_path / "bom.map"
    path.write_bytes(b"\xef\xbb\xbftype octile\nheight 1\nwidth 1\nmap\n.\n")
    done = run_plan("--map", path, "--start", "0,0", "--goal", "0,0")
    one_line_error(done, "U+FEFF")
    assert "\ufeff" not in done.stderr and "\ufeff" not in mmp("plan", "--map", path).stderr
    path.write_bytes(b"type octile\nhei\xc3\xa9ght 1\n")
    with pytest.raises(InputError, match=r"unexpected header 'hei\\xc3\\xa9ght'"):
        load_map(str(path))
