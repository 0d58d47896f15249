"""The one coercion of a map (grids.py): a Grid, a Scene or an array [y, x]
gives the same cells, and a Scene's or Grid's own Grid is kept (its caches
live on it)."""

import numpy as np
import pytest

from mmp_astar import _core
from mmp_astar.errors import InputError
from mmp_astar.grids import as_grid, grid_of, occupancy_and_grid
from mmp_astar.maps import Scene

OCC = np.zeros((4, 6), dtype=bool)
OCC[1, 2] = OCC[3, 5] = True  # blocked cells written out by hand: (2, 1) and (5, 3)


def blocked_cells(grid):
    return {(x, y) for y in range(grid.height) for x in range(grid.width) if grid.blocked(x, y)}


def test_grid_scene_and_array_give_the_same_cells():
    scene = Scene.from_array(OCC)
    for obj in (OCC, OCC.tolist(), scene, scene.grid):
        grid = as_grid(obj)
        assert (grid.width, grid.height) == (6, 4)
        assert blocked_cells(grid) == {(2, 1), (5, 3)}
        occ, grid2 = occupancy_and_grid(obj)
        assert occ.dtype == bool and occ.tolist() == OCC.tolist()
        assert blocked_cells(grid2) == {(2, 1), (5, 3)}


def test_the_objects_own_grid_is_kept():
    scene = Scene.from_array(OCC)
    assert as_grid(scene) is scene.grid and as_grid(scene.grid) is scene.grid
    assert grid_of(scene) is scene.grid and grid_of(OCC) is None
    assert occupancy_and_grid(scene)[1] is scene.grid
    assert occupancy_and_grid(scene.grid)[1] is scene.grid
    assert isinstance(as_grid(OCC), _core.Grid)


def test_numbers_are_blocked_when_non_zero():
    occ, grid = occupancy_and_grid(OCC.astype(np.uint8) * 7)
    assert occ.tolist() == OCC.tolist() and blocked_cells(grid) == {(2, 1), (5, 3)}


@pytest.mark.parametrize(
    "bad, needle",
    [
        (np.zeros((0, 3), bool), "non-empty 2-D array"),
        (np.zeros(5, bool), "non-empty 2-D array"),
        (np.array([["a", "b"]]), "bool or numeric array"),
    ],
)
def test_a_map_that_is_no_grid_is_one_input_error(bad, needle):
    with pytest.raises(InputError, match=needle):
        occupancy_and_grid(bad)
