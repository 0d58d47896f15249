"""The robot's size: ``mmp_astar.distance_transform`` and ``mmp_astar.inflate``
(docs/design.md section 14.1).

Distances are checked against an all-pairs transform written here in NumPy
and against scipy.ndimage.distance_transform_edt; the costs against Nav2's
rule (nav2_costmap_2d's inflation layer, nav2_smac_planner's travel cost)
evaluated in NumPy on those independent distances.
"""

import numpy as np
import pytest

import mmp_astar
from mmp_astar import Grid, InputError, Scene, distance_transform, inflate
from mmp_astar.maps import load_map


def brute_force(occ: np.ndarray, resolution: float = 1.0) -> np.ndarray:
    """All pairs: distance from each cell centre to the nearest blocked one (float64)."""
    by, bx = np.nonzero(occ)
    if len(bx) == 0:
        return np.full(occ.shape, np.inf)
    ys, xs = np.indices(occ.shape)
    sq = (xs[..., None] - bx) ** 2 + (ys[..., None] - by) ** 2
    return np.sqrt(sq.min(axis=-1).astype(np.float64)) * resolution


def nav2_costs(d: np.ndarray, robot_radius, inflation_radius, cost_scaling_factor, cost_travel_multiplier):
    """Nav2's rule on distances d (float64): lethal within the inscribed radius,
    the exponential band, 1 beyond."""
    with np.errstate(over="ignore", invalid="ignore"):
        c = 252.0 * np.exp(-cost_scaling_factor * (d - robot_radius))
        band = 1.0 + cost_travel_multiplier * c / 252.0
    return np.where(d <= robot_radius, np.inf, np.where(d <= inflation_radius, band, 1.0))


def random_maps(count: int, seed: int, max_side: int = 14):
    """Random small maps of every shape, 1 x N and N x 1 included, full and empty among them."""
    rng = np.random.default_rng(seed)
    for i in range(count):
        h = 1 if i % 9 == 0 else int(rng.integers(1, max_side + 1))
        w = 1 if i % 9 == 1 else int(rng.integers(1, max_side + 1))
        density = (0.0, 1.0, 0.03, 0.15, 0.4, 0.8)[i % 6]
        yield rng.random((h, w)) < density


def test_distances_equal_all_pairs_on_random_maps():
    checked = 0
    for i, occ in enumerate(random_maps(400, seed=32)):
        res = (1.0, 0.05, 0.3)[i % 3]
        got = distance_transform(occ, resolution=res)
        assert got.dtype == np.float32 and got.shape == occ.shape
        np.testing.assert_array_equal(got, brute_force(occ, res).astype(np.float32), err_msg=f"map {i}")
        assert (got[occ] == 0).all()
        checked += 1
    assert checked == 400


def test_distances_equal_scipy():
    ndimage = pytest.importorskip("scipy.ndimage")
    rng = np.random.default_rng(7)
    shapes = [(1, 50), (50, 1), (3, 3), (64, 64), (97, 203), (256, 31)]
    for shape in shapes:
        for density in (0.001, 0.05, 0.3, 0.9):
            occ = rng.random(shape) < density
            occ[rng.integers(shape[0]), rng.integers(shape[1])] = True  # scipy needs one blocked cell
            want = ndimage.distance_transform_edt(~occ)
            np.testing.assert_array_equal(distance_transform(occ), want.astype(np.float32))
            # scipy scales each axis before squaring, so in metres the last bit may differ.
            np.testing.assert_allclose(
                distance_transform(occ, resolution=0.05), ndimage.distance_transform_edt(~occ, sampling=0.05), rtol=1e-6
            )


def test_costs_equal_nav2s_rule_on_random_maps():
    params = [
        dict(robot_radius=0.0, inflation_radius=3.0, cost_scaling_factor=1.0, cost_travel_multiplier=2.0),
        dict(robot_radius=1.5, inflation_radius=4.0, cost_scaling_factor=0.7, cost_travel_multiplier=3.0),
        dict(robot_radius=2.0, inflation_radius=2.0, cost_scaling_factor=10.0, cost_travel_multiplier=2.0),
        dict(robot_radius=1.0, inflation_radius=50.0, cost_scaling_factor=0.0, cost_travel_multiplier=0.5),
    ]
    in_band = 0
    for i, occ in enumerate(random_maps(300, seed=532)):
        p = params[i % len(params)]
        got = inflate(occ, **p)
        want = nav2_costs(brute_force(occ), **p)
        assert got.dtype == np.float32 and got.shape == occ.shape
        np.testing.assert_array_equal(np.isinf(got), np.isinf(want), err_msg=f"map {i}")
        np.testing.assert_array_equal(got == 1, want == 1, err_msg=f"map {i}")
        finite = np.isfinite(want)
        np.testing.assert_allclose(got[finite], want[finite], rtol=1e-6, err_msg=f"map {i}")
        in_band += int((finite & (want > 1)).sum())
    assert in_band > 1000  # the band was exercised, not only lethal and free cells


def test_every_cell_within_robot_radius_of_an_obstacle_is_blocked():
    rng = np.random.default_rng(11)
    for _ in range(40):
        occ = rng.random((int(rng.integers(5, 25)), int(rng.integers(5, 25)))) < 0.05
        radius = float(rng.uniform(0, 4))
        costs = inflate(occ, robot_radius=radius, inflation_radius=radius + 1)
        ys, xs = np.indices(occ.shape)
        for by, bx in zip(*np.nonzero(occ)):
            near = np.hypot(xs - bx, ys - by) <= radius
            assert np.isinf(costs[near]).all()
        assert np.isinf(costs[occ]).all()


def test_a_map_without_obstacles_costs_one_and_is_infinitely_far():
    occ = np.zeros((5, 9), bool)
    assert (inflate(occ, robot_radius=1, inflation_radius=3) == 1).all()
    assert np.isinf(distance_transform(occ)).all()


def test_a_long_corridor_is_exact_far_from_its_only_obstacle():
    occ = np.zeros((3, 20000), bool)
    occ[0, 0] = True
    d = distance_transform(occ)
    assert d[0, -1] == np.float32(19999) and d[2, -1] == np.float32(np.sqrt(19999**2 + 4))


def test_grid_scene_array_and_views_agree():
    rng = np.random.default_rng(3)
    occ = rng.random((33, 47)) < 0.1
    want = inflate(occ, robot_radius=1, inflation_radius=4, cost_scaling_factor=0.5)
    np.testing.assert_array_equal(inflate(Grid(occ), robot_radius=1, inflation_radius=4, cost_scaling_factor=0.5), want)
    np.testing.assert_array_equal(
        inflate(Scene.from_array(occ), robot_radius=1, inflation_radius=4, cost_scaling_factor=0.5), want
    )
    np.testing.assert_array_equal(
        inflate(occ.astype(np.uint8), robot_radius=1, inflation_radius=4, cost_scaling_factor=0.5), want
    )
    # Views that are not C-contiguous: a transpose, a strided slice, a flip.
    big = rng.random((60, 80)) < 0.1
    for view in (big.T, big[::2, ::3], big[::-1]):
        np.testing.assert_array_equal(distance_transform(view), brute_force(view).astype(np.float32))
    assert distance_transform(occ.tolist()).shape == occ.shape  # a list of lists of bools


def test_a_ros_scene_measures_in_metres(tmp_path):
    scene = load_map(str(mmp_astar.demo_scene_path().parent / "rooms.yaml"))
    assert scene.frame is not None
    res = scene.frame.resolution
    occ = np.array(scene.occupancy)
    np.testing.assert_array_equal(distance_transform(scene), brute_force_large(occ, res))
    got = inflate(scene, robot_radius=0.2)  # Nav2's defaults otherwise: inflation_radius 0.55 m
    np.testing.assert_array_equal(got, inflate(occ, robot_radius=0.2, resolution=res))
    in_band = np.isfinite(got) & (got > 1)
    assert in_band.any() and np.isinf(got).any()
    # An explicit resolution wins over the frame's.
    np.testing.assert_array_equal(
        inflate(scene, robot_radius=2, inflation_radius=5, resolution=1.0),
        inflate(occ, robot_radius=2, inflation_radius=5),
    )


def brute_force_large(occ: np.ndarray, resolution: float) -> np.ndarray:
    """All pairs, one row at a time (a map too big for one broadcast)."""
    by, bx = np.nonzero(occ)
    out = np.empty(occ.shape, np.float32)
    xs = np.arange(occ.shape[1])
    for y in range(occ.shape[0]):
        sq = ((xs[:, None] - bx) ** 2 + (y - by) ** 2).min(axis=1)
        out[y] = (np.sqrt(sq.astype(np.float64)) * resolution).astype(np.float32)
    return out


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(robot_radius=-0.1), "robot_radius must be a finite number >= 0, got -0.1"),
        (dict(robot_radius=float("nan")), "robot_radius must be a finite number >= 0, got nan"),
        (dict(robot_radius=0.1, inflation_radius=-1), "inflation_radius must be a finite number >= 0, got -1"),
        (dict(robot_radius=0.1, inflation_radius=float("inf")), "inflation_radius must be a finite number >= 0"),
        (dict(robot_radius=0.1, cost_scaling_factor=float("nan")), "cost_scaling_factor must be a finite number >= 0"),
        (dict(robot_radius=0.1, cost_travel_multiplier=-2), "cost_travel_multiplier must be a finite number >= 0"),
        # A band cell's cost overflowed float32 to inf, as if blocked.
        (dict(robot_radius=0.1, cost_travel_multiplier=1e58), "cost_travel_multiplier must be <= 1e+06, got 1e+58"),
        (dict(robot_radius=1.0), "inflation_radius (0.55) must be >= robot_radius (1)"),
        (dict(robot_radius=0.1, resolution=0), "resolution must be a finite number of metres per cell"),
        (dict(robot_radius=0.1, resolution=-0.05), "resolution must be a finite number of metres per cell"),
        (dict(robot_radius=0.1, resolution=float("inf")), "resolution must be a finite number of metres per cell"),
        (dict(robot_radius=0.1, resolution=float("nan")), "resolution must be a finite number of metres per cell"),
        (dict(robot_radius="0.2"), "robot_radius must be a number, got '0.2'"),
        (dict(robot_radius=True), "robot_radius must be a number, got True"),
        (dict(robot_radius=0.1, resolution=None, inflation_radius=[1]), "inflation_radius must be a number"),
    ],
)
def test_bad_parameters_are_refused_in_one_line(kwargs, message):
    with pytest.raises(InputError) as e:
        inflate(np.zeros((4, 4), bool), **kwargs)
    assert message in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize(
    "occupancy, message",
    [
        (np.zeros((4, 4), np.float64), "got a 2-D float64 array"),
        (np.zeros((4, 4), np.int64), "got a 2-D int64 array"),
        (np.zeros(4, bool), "got a 1-D bool array"),
        (np.zeros((2, 2, 2), bool), "got a 3-D bool array"),
        (np.zeros((0, 5), bool), "map size 5 x 0 must be positive"),
        (np.zeros((5, 0), bool), "map size 0 x 5 must be positive"),
        ("map.png", "got a 0-D <U7 array"),
        ([[True, False], [True]], "occupancy must be a 2-D bool array"),
    ],
)
def test_bad_occupancy_is_refused_in_one_line(occupancy, message):
    for call in (lambda: distance_transform(occupancy), lambda: inflate(occupancy, robot_radius=0)):
        with pytest.raises(InputError) as e:
            call()
        assert message in str(e.value) and "\n" not in str(e.value)


def test_the_core_refuses_what_the_python_layer_would_have_fixed():
    from mmp_astar import _core

    with pytest.raises(InputError, match="rows must be contiguous"):
        _core.distance_transform(np.zeros((6, 6), bool)[:, ::2], 1.0)
    with pytest.raises(InputError, match="2-D bool or uint8 array"):
        _core.distance_transform(np.zeros((6, 6), np.int32), 1.0)
    with pytest.raises(InputError, match="a Grid, got list"):
        _core.inflate([[0]], 0.0, 0.55, 10.0, 2.0, 1.0)
