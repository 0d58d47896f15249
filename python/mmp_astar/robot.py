"""The robot's size as settings (docs/design.md section 14.2): Nav2's four
inflation parameters as ``mmp plan`` and ``mmp bench`` take them (the same
flags) and ``bench.evaluate`` (its keywords), checked here once: which go
together, then their values (the core's own check, in ``inflate``'s words).
Also the scene a robot plans on (``costed_scene``: its grid carries the
travel costs, so every search on it and every picture of it sees them) and
the line for a start or goal inside the robot's inflated zone.

Radii are metres on a map with a world frame (a ROS map YAML), cells
otherwise, as ``mmp_astar.inflate`` reads them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from . import _core
from .errors import InputError, option

# Nav2's defaults (inflation layer, Smac 2D); the robot radius has none.
NAV2_DEFAULTS = {"inflation_radius": 0.55, "cost_scaling_factor": 10.0, "cost_travel_multiplier": 2.0}
FIELDS = ("robot_radius", *NAV2_DEFAULTS)


@dataclass(frozen=True)
class Robot:
    """The robot's inscribed radius and Nav2's inflation around it (their
    names and defaults), checked (``check_robot``)."""

    robot_radius: float
    inflation_radius: float = NAV2_DEFAULTS["inflation_radius"]
    cost_scaling_factor: float = NAV2_DEFAULTS["cost_scaling_factor"]
    cost_travel_multiplier: float = NAV2_DEFAULTS["cost_travel_multiplier"]

    def settings(self) -> dict:
        """The four values by name: ``inflate``'s keywords, run.json's record."""
        return dataclasses.asdict(self)


def check_robot(
    given: Mapping[str, Optional[float]], *, costs: Optional[str] = None, compat: str = "off"
) -> Optional[Robot]:
    """The Robot that ``given`` (FIELDS by name, None: not given) describes,
    Nav2's defaults filled in; None without a robot radius. InputError, one
    line naming the options as the caller typed them (``errors.option``), for
    options that do not go together: ``costs`` (a saved costmap, ``mmp plan
    --costs``) with a robot radius, an inflation parameter without a robot
    radius (the multiplier also scales a costmap's values), any of them under
    compat llm-astar; then for a value the core refuses (negative, NaN,
    ``inflation_radius < robot_radius``, ...)."""
    named = {n: float(v) for n in FIELDS if (v := given.get(n)) is not None}
    if costs is not None and "robot_radius" in named:
        raise InputError(
            f"{option('costs')} and {option('robot_radius')} are exclusive (a saved costmap is inflated already)"
        )
    needs = [n for n in named if n != "robot_radius" and not (n == "cost_travel_multiplier" and costs is not None)]
    if needs and "robot_radius" not in named:
        raise InputError(
            f"{', '.join(option(n) for n in needs)} need {option('robot_radius')} "
            "(the inflation is around the robot's radius)"
        )
    if (named or costs is not None) and compat != "off":
        drop = "robot_radius" if "robot_radius" in named else "costs"
        raise InputError(
            f"{option('compat', compat)} takes no costs (its moves cost their length): drop {option(drop)}"
        )
    if "robot_radius" not in named:
        return None
    robot = Robot(**{**NAV2_DEFAULTS, **named})
    _core.check_inflation(
        robot.robot_radius, robot.inflation_radius, robot.cost_scaling_factor, robot.cost_travel_multiplier
    )
    return robot


def costed_scene(scene, costs):
    """``scene`` with a grid of its own (a copy of the cells) that carries
    ``costs`` (a CellCosts of the map, or an array [y, x]): every search on
    it reads them, the corridor's abstraction leaves out the cells they
    block and the VLM's pictures show them (``render.vlm_images``); the
    LLM's text reads the scene's barriers and cells, which are the map's."""
    grid = _core.Grid(np.ascontiguousarray(scene.occupancy), costs=costs)
    return dataclasses.replace(scene, grid=grid)


def distance_text(d: float, scene) -> str:
    """A distance as the messages give it: metres on a map with a world frame, else cells."""
    return f"{d:g} {'m' if scene.frame is not None else 'cells'}"


def inflated_zone_message(scene, p, what: str, clearance: float, robot_radius: float) -> str:
    """The line for a start or goal free on the map but within the robot's
    radius of an obstacle (``mmp plan``, ``mmp bench`` and mmp_plan say it so)."""
    x, y = p
    return (
        f"{what} ({x}, {y}) is inside the robot's inflated zone: its clearance {distance_text(clearance, scene)} "
        f"is within the robot radius {distance_text(robot_radius, scene)}"
    )
