"""The loader registry: images, ROS map YAML, NumPy arrays, bad files."""

import numpy as np
import pytest
from PIL import Image

import mmp_astar
from mmp_astar import InputError
from mmp_astar.maps import Scene, load_map


def test_png_and_pgm_dark_pixels_are_blocked(tmp_path):
    gray = np.full((6, 9), 255, np.uint8)
    gray[2, 3] = 0  # black: blocked
    gray[4, 5] = 100  # dark gray: blocked at 128, free at 90
    for ext in (".png", ".pgm"):
        Image.fromarray(gray).save(tmp_path / f"m{ext}")
        s = load_map(str(tmp_path / f"m{ext}"))
        assert (s.width, s.height) == (9, 6)
        assert s.occupancy[2, 3] and s.occupancy[4, 5] and s.occupancy.sum() == 2
        assert s.barrier_source == "occupancy"
    loose = load_map(str(tmp_path / "m.png"), threshold=90)
    assert loose.occupancy[2, 3] and not loose.occupancy[4, 5]
    with pytest.raises(InputError, match="threshold"):
        load_map(str(tmp_path / "m.png"), threshold=0)


def test_ros_map_yaml_thresholds_negate_and_unknown(tmp_path):
    # map_server semantics: p = (255 - v) / 255; occupied if p > occupied_thresh,
    # free if p < free_thresh; unknown in between is blocked for planning.
    img = np.array([[254, 0, 205, 180]], np.uint8)  # free, occupied, unknown (p=0.196..), unknown
    Image.fromarray(img).save(tmp_path / "room.pgm")
    (tmp_path / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n"
    )
    s = load_map(str(tmp_path / "room.yaml"))
    assert s.occupancy.tolist() == [[False, True, True, True]]
    assert s.metadata["resolution"] == 0.05
    (tmp_path / "neg.yaml").write_text("image: room.pgm\noccupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 1\n")
    neg = load_map(str(tmp_path / "neg.yaml"))
    assert neg.occupancy.tolist() == [[True, False, True, True]]  # p = v / 255
    (tmp_path / "bad.yaml").write_text("resolution: 0.05\n")
    with pytest.raises(InputError, match="image"):
        load_map(str(tmp_path / "bad.yaml"))
    (tmp_path / "bad2.yaml").write_text("image: room.pgm\nfree_thresh: 0.9\noccupied_thresh: 0.2\n")
    with pytest.raises(InputError, match="free_thresh"):
        load_map(str(tmp_path / "bad2.yaml"))


@pytest.mark.parametrize(
    "name, content, needle",
    [
        ("x.png", b"not a png", "not a readable image"),
        ("x.txt", b"hello", "unsupported map format"),
        ("x.map", b"type octile\nheight 1\nwidth 2\nmap\n.\n", "1 characters"),
        ("x.json", b'{"range_x": [0, 5]', "invalid JSON"),
    ],
)
def test_bad_files_are_clear_errors(tmp_path, name, content, needle):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(InputError, match=needle):
        load_map(str(tmp_path / name))


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_map(str(tmp_path / "none.png"))
    (tmp_path / "d.json").mkdir()
    with pytest.raises(InputError, match="directory"):
        load_map(str(tmp_path / "d.json"))


def test_numpy_scene_and_environment_index(dataset_path):
    arr = np.zeros((4, 7), bool)
    arr[1, 2] = True
    s = Scene.from_array(arr)
    assert (s.width, s.height) == (7, 4) and s.occupancy[1, 2]
    env = mmp_astar.load_maps(str(dataset_path))
    assert len(env) == 100 and all(len(m.queries) == 10 for m in env)
    assert load_map(str(dataset_path), 42).name == env[42].name
    with pytest.raises(InputError, match="out of range"):
        load_map(str(dataset_path), 100)


def test_scene_occupancy_is_a_read_only_view_of_the_grid():
    occ = np.zeros((6, 9), bool)
    occ[3, 2:7] = True
    scene = Scene.from_array(occ)
    first = scene.occupancy
    assert np.array_equal(first, occ) and not first.flags.writeable
    with pytest.raises(ValueError):
        first[0, 0] = True  # read-only: the scene's map is not edited by accident
    scene.grid.occupancy_view()[0, 0] = True  # an edit in place, through the grid
    assert scene.occupancy[0, 0] and first[0, 0]  # every view shows it, no stale copy
    with pytest.raises(InputError, match="blocked"):
        mmp_astar.search(scene.grid, (8, 5), (0, 0))  # and so does the search


# ------------------------------------------------------------------ 16-bit images, huge headers, FIFOs


def _png_bytes(width: int, height: int, bit_depth: int, color_type: int, raw: bytes) -> bytes:
    """A PNG written by hand (the PNG spec, not Pillow's writer): filter 0 rows."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def _gray16_png(values: np.ndarray) -> bytes:
    h, w = values.shape
    rows = b"".join(b"\x00" + values[y].astype(">u2").tobytes() for y in range(h))
    return _png_bytes(w, h, 16, 0, rows)


def test_16_bit_png_and_pgm_are_read_at_full_depth(tmp_path):
    """16-bit images are read at full depth: convert('L') clipped their pixels, so a wall of 1000 /
    65535 (1.5 % gray: black to the eye) read as white and paths went through it."""
    values = np.full((5, 7), 65535, np.uint16)
    values[:, 3] = 1000  # a dark wall across the map
    values[0, 0] = 32896  # exactly 128 / 255 of full scale: free at threshold 128
    values[0, 1] = 32895  # just below: blocked
    (tmp_path / "m16.png").write_bytes(_gray16_png(values))
    expected = values.astype(np.int64) * 255 < 128 * 65535  # gray / maxval < threshold / 255
    s = load_map(str(tmp_path / "m16.png"))
    assert s.occupancy.tolist() == expected.tolist()
    assert not mmp_astar.search(s.occupancy, (0, 2), (6, 2)).found  # the wall holds

    # PGM with a maxval of 1000 (2 bytes per sample, big-endian, netpbm spec).
    pgm_vals = np.full((3, 4), 1000, np.uint16)
    pgm_vals[1, 2] = 100  # 10 % gray: blocked
    pgm_vals[2, 0] = 600  # 60 %: free
    (tmp_path / "m16.pgm").write_bytes(b"P5\n4 3\n1000\n" + pgm_vals.astype(">u2").tobytes())
    p = load_map(str(tmp_path / "m16.pgm"))
    assert p.occupancy.tolist() == (pgm_vals.astype(np.int64) * 255 < 128 * 1000).tolist()


def test_ros_yaml_with_a_16_bit_image(tmp_path):
    values = np.array([[65535, 1000, 0, 65535]], np.uint16)  # free, occupied, occupied, free
    (tmp_path / "room.png").write_bytes(_gray16_png(values))
    (tmp_path / "room.yaml").write_text("image: room.png\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert load_map(str(tmp_path / "room.yaml")).occupancy.tolist() == [[False, True, True, False]]


def _run_cli(*args, timeout=60):
    from run_helpers import mmp

    return mmp(*args, timeout=timeout)


@pytest.mark.parametrize("width, height", [(100000, 100000), (12000, 12000), (70000, 1)])
def test_huge_image_header_is_one_line_exit_2(tmp_path, width, height):
    """A header of 10^5 x 10^5 raised DecompressionBombError (exit 1), and one
    of 12000 x 12000 added Pillow's DecompressionBombWarning to stderr."""
    (tmp_path / "big.png").write_bytes(_png_bytes(width, height, 8, 0, b"\x00"))
    done = _run_cli("plan", "--map", str(tmp_path / "big.png"), "--start", "0,0", "--goal", "1,1", "--method", "astar")
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "over the map limits" in done.stderr, done.stderr


@pytest.mark.parametrize("name", ["fifo.json", "fifo.png", "fifo.map"])
def test_fifo_as_map_is_refused_not_a_hang(tmp_path, name):
    import os

    os.mkfifo(tmp_path / name)
    done = _run_cli("plan", "--map", str(tmp_path / name), "--start", "0,0", "--goal", "1,1", timeout=30)
    assert done.returncode == 2 and "not a regular file" in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1


def test_fifo_as_ros_image_is_refused_not_a_hang(tmp_path):
    import os

    os.mkfifo(tmp_path / "room.pgm")
    (tmp_path / "room.yaml").write_text("image: room.pgm\n")
    done = _run_cli("plan", "--map", str(tmp_path / "room.yaml"), "--start", "0,0", "--goal", "1,1", timeout=30)
    assert done.returncode == 2 and "not a regular file" in done.stderr, done.stderr
