"""A benchmark run with a robot (``--robot-radius``; docs/design.md section
14.4): every map of the dataset inflated into the robot's travel costs, once
per map and process (``robot_map``), the queries whose start or goal lies in
the inflated zone (``zone_problem``: an error row with the reason, the run
goes on), and the path's least clearance of each row.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from .. import _core
from ..costs import distance_transform, inflate
from ..maps import Scene
from ..robot import FIELDS, Robot, costed_scene, inflated_zone_message

# The maps kept inflated at a time (per process): a dataset's queries come map
# by map, so a few cover the workers' current maps; each costs about 10 bytes
# a cell (its grid and costs, the distances, the robot's walls).
KEPT_MAPS = 4


@dataclass(frozen=True)
class RobotMap:
    """One map as a robot of one size plans on it."""

    scene: Scene  # the map, its grid carrying the robot's travel costs (robot.costed_scene)
    distances: np.ndarray  # float32 [y, x]: each cell's clearance (metres under a frame, else cells)
    walls: _core.Grid  # the cells the robot cannot enter (the map's blocked cells and the inflated zone)

    @property
    def blocked(self) -> np.ndarray:
        """``walls`` as a read-only bool array [y, x]."""
        return self.walls.occupancy_view(writeable=False)

    def clearance(self, path: Sequence) -> Optional[float]:
        """The least clearance of the path's cells (``cli.robot.path_clearance``'s
        rule); None for no path, inf on a map without obstacles."""
        if not len(path):
            return None
        xy = np.asarray(path)
        return float(self.distances[xy[:, 1], xy[:, 0]].min())


def _build(scene: Scene, robot: Robot) -> RobotMap:
    costs = inflate(scene, **robot.settings())
    walls = _core.Grid(~np.isfinite(costs))
    return RobotMap(costed_scene(scene, costs), distance_transform(scene), walls)


class _Maps:
    """The last KEPT_MAPS maps inflated, by (scene, robot); thread-safe (the
    bench's threads share it). An entry holds its scene, so the id it is
    known by names no other scene while it is kept; the grid's cells version
    says when the map was written since."""

    def __init__(self, size: int):
        self.size = size
        self.lock = threading.Lock()
        self.entries: "OrderedDict[tuple, Tuple[Scene, object, RobotMap]]" = OrderedDict()

    def get(self, scene: Scene, robot: Robot) -> RobotMap:
        key = (id(scene), robot)
        version = scene.grid.cells_version
        with self.lock:
            hit = self.entries.get(key)
            if hit is not None and hit[0] is scene and version is not None and hit[1] == version:
                self.entries.move_to_end(key)
                return hit[2]
            built = _build(scene, robot)
            self.entries[key] = (scene, version, built)
            self.entries.move_to_end(key)
            while len(self.entries) > self.size:
                self.entries.popitem(last=False)
            return built


_MAPS = _Maps(KEPT_MAPS)


def robot_map(scene: Scene, robot: Robot) -> RobotMap:
    """``scene`` as ``robot`` plans on it, built once while it is among the
    last KEPT_MAPS maps asked for."""
    return _MAPS.get(scene, robot)


def zone_problem(scene: Scene, robot: Robot, start, goal) -> Optional[Tuple[str, str]]:
    """(reason, message) when the start or goal (free on the map) lies in the
    robot's inflated zone, as ``mmp plan`` words it; else None."""
    rm = robot_map(scene, robot)
    blocked = rm.blocked
    for p, what in ((start, "start"), (goal, "goal")):
        x, y = int(p[0]), int(p[1])
        if blocked[y, x]:
            clearance = float(rm.distances[y, x])
            message = inflated_zone_message(scene, (x, y), what, clearance, robot.robot_radius)
            return f"{what} in the inflated zone", message
    return None


def mark_zone_problems(items: Sequence, robot: Robot) -> None:
    """Give every query whose start or goal the robot cannot stand on its
    problem (an error row: the query is skipped with the reason, the run goes
    on; ``--strict`` refuses it before any query)."""
    for it in items:
        if it.problem is None and it.scene is not None:
            it.problem = zone_problem(it.scene, robot, it.start, it.goal)


def recorded_robot(value) -> Optional[dict]:
    """run.json's settings ``robot`` when it holds the four numbers (robot.FIELDS), else None."""
    ok = isinstance(value, dict) and all(
        isinstance(value.get(n), (int, float)) and not isinstance(value.get(n), bool) for n in FIELDS
    )
    return value if ok else None
