"""`mmp plan`'s robot flags: Nav2's inflation of the map as the search's
travel costs (docs/design.md section 14), and the path's least clearance.

Radii are metres on a map with a world frame (a ROS map YAML), cells
otherwise, as ``mmp_astar.inflate`` reads them.
"""

from __future__ import annotations

import math
from typing import Optional

from .. import CellCosts
from ..costs import distance_transform, inflate
from ..errors import InputError

# Nav2's defaults (inflation layer, Smac 2D); the robot radius has none.
NAV2_DEFAULTS = {"inflation_radius": 0.55, "cost_scaling_factor": 10.0, "cost_travel_multiplier": 2.0}
FLAGS = ("robot_radius", *NAV2_DEFAULTS)


def robot_costs(scene, args) -> Optional[CellCosts]:
    """The travel costs ``--robot-radius`` and the inflation flags ask for,
    made once for the scene's grid; None without ``--robot-radius``.
    InputError for an inflation flag without it, or with ``--compat``."""
    given = {name: getattr(args, name) for name in FLAGS if getattr(args, name) is not None}
    if not given:
        return None
    if "robot_radius" not in given:
        flags = ", ".join("--" + n.replace("_", "-") for n in given)
        raise InputError(f"{flags} need --robot-radius (the inflation is around the robot's radius)")
    if args.compat != "off":
        raise InputError("--compat llm-astar takes no costs (its moves cost their length): drop --robot-radius")
    values = {**NAV2_DEFAULTS, **given}
    return CellCosts(scene.grid, inflate(scene, **values))


def path_clearance(scene, path) -> Optional[float]:
    """The least distance from a path cell's centre to the nearest blocked
    cell's centre (metres on a map with a world frame, else cells); None for
    no path, inf on a map without obstacles."""
    if not path:
        return None
    dist = distance_transform(scene)
    return min(float(dist[y, x]) for x, y in path)


def finite_or_none(v: Optional[float]):
    """JSON has no inf: a clearance on a map without obstacles is null."""
    return v if v is None or math.isfinite(v) else None


def cost_line(scene, search) -> str:
    """The text summary's line for a search on inflated costs."""
    if not search.found:
        return "cost: no path"
    unit = "m" if scene.frame is not None else "cells"
    clearance = path_clearance(scene, search.path)
    return f"cost {search.cost:.6g} (length {search.length:.6g}), least clearance {clearance:.6g} {unit}"
