"""The loader registry: images, ROS map YAML, NumPy arrays, bad files."""

import numpy as np
import pytest
from PIL import Image

import mmp_astar
from mmp_astar import InputError
from mmp_astar.maps import Scene, load_map


def test_png_and_pgm_dark_pixels_are_blocked(tmp_path):
    gray = np.full((6, 9), 255, np.uint8)
    gray[2, 3] = 0        # black: blocked
    gray[4, 5] = 100      # dark gray: blocked at 128, free at 90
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
    (tmp_path / "room.yaml").write_text("image: room.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n"
                                        "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n")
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


@pytest.mark.parametrize("name, content, needle", [
    ("x.png", b"not a png", "not a readable image"),
    ("x.txt", b"hello", "unsupported map format"),
    ("x.map", b"type octile\nheight 1\nwidth 2\nmap\n.\n", "1 characters"),
    ("x.json", b'{"range_x": [0, 5]', "invalid JSON"),
])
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
        first[0, 0] = True                       # read-only: the scene's map is not edited by accident
    scene.grid.occupancy_view()[0, 0] = True     # an edit in place, through the grid
    assert scene.occupancy[0, 0] and first[0, 0]  # every view shows it, no stale copy
    with pytest.raises(InputError, match="blocked"):
        mmp_astar.search(scene.grid, (8, 5), (0, 0))  # and so does the search
