"""`mmp plan`'s robot flags: Nav2's inflation of the map, or a saved
costmap (``--costs``), as the search's travel costs (docs/design.md section
14), and the path's least clearance. The flags are checked by
``robot.check_robot`` (as `mmp bench` checks its own); mmp_plan
(cpp/apps/mmp_plan/plan_costs.cpp) reads the same flags with the same checks and words.

Radii are metres on a map with a world frame (a ROS map YAML), cells
otherwise, as ``mmp_astar.inflate`` reads them.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .. import CellCosts
from ..costmaps import read_costs, value_meaning
from ..costs import distance_transform, inflate
from ..errors import InputError
from ..robot import FIELDS, check_robot, distance_text, inflated_zone_message


def check_robot_flags(args):
    """The Robot the flags describe (None without --robot-radius), or one
    line for flags that do not go together: --costs with --robot-radius, an
    inflation flag without --robot-radius (the multiplier also scales a
    --costs image), costs under --compat llm-astar; then for a bad value
    (``robot.check_robot``: the checks mmp bench makes of the same flags)."""
    given = {name: getattr(args, name) for name in FIELDS}
    return check_robot(given, costs=getattr(args, "costs", None), compat=args.compat)


def robot_costs(scene, args) -> Optional[CellCosts]:
    """The travel costs ``--robot-radius`` and the inflation flags, or
    ``--costs FILE``, ask for, made once for the scene's grid; None without
    them. InputError for flags that do not go together (check_robot_flags)
    and, in one line, for a start or goal they block (check_endpoints)."""
    robot = check_robot_flags(args)
    if robot is not None:
        return CellCosts(scene.grid, inflate(scene, **robot.settings()))
    if getattr(args, "costs", None) is None:
        return None
    costs = read_costs(
        args.costs,
        (scene.height, scene.width),
        cost_travel_multiplier=args.cost_travel_multiplier,
        unknown=args.unknown,
    )
    return CellCosts(scene.grid, costs)


def check_endpoints(scene, args, costs: CellCosts, start, goal) -> None:
    """A start or goal free on the map but blocked by the robot's size or the
    costmap: one line saying which and by how much (mmp_plan's words)."""
    values = costs.values
    for p, what in ((start, "start"), (goal, "goal")):
        x, y = p
        if scene.grid.blocked(x, y) or math.isfinite(values[y, x]):
            continue
        if args.robot_radius is not None:
            clearance = float(distance_transform(scene)[y, x])
            raise InputError(inflated_zone_message(scene, p, what, clearance, args.robot_radius))
        from ..costmaps import costmap_values

        if args.costs.lower().endswith(".npy"):
            raise InputError(f"{what} ({x}, {y}) costs inf in {args.costs} (blocked)")
        v = int(costmap_values(args.costs)[y, x])
        raise InputError(
            f"{what} ({x}, {y}) is on a cell the costmap {args.costs} blocks (value {v}, {value_meaning(v)})"
        )


def no_path_reason(scene, args, start, goal, search) -> Optional[str]:
    """Why a search on costs found no path where the occupancy map alone
    has one (None otherwise, or when a bound stopped it)."""
    if search.found or getattr(search, "stopped", None):
        return None
    from ..search import search as plain_search

    if not plain_search(scene.grid, start, goal, diagonal=args.diagonal).found:
        return None
    if args.robot_radius is not None:
        radius = distance_text(args.robot_radius, scene)
        return (
            f"no path for a robot of radius {radius}: every way from start to goal passes within {radius} "
            "of an obstacle (the occupancy map alone has a path)"
        )
    return (
        f"no path on the costmap {args.costs}: its blocking cells cut every way from start to goal "
        "(the occupancy map alone has a path)"
    )


def path_clearance(scene, path) -> Optional[float]:
    """The least distance from a path cell's centre to the nearest blocked
    cell's centre (metres on a map with a world frame, else cells); None for
    no path, inf on a map without obstacles."""
    if not path:
        return None
    dist = distance_transform(scene)
    xy = np.asarray(path)
    return float(dist[xy[:, 1], xy[:, 0]].min())


def finite_or_none(v: Optional[float]):
    """JSON has no inf: a clearance on a map without obstacles is null."""
    return v if v is None or math.isfinite(v) else None


def cost_line(scene, search, reason: Optional[str] = None) -> str:
    """The text summary's line for a search on travel costs."""
    if not search.found:
        return f"cost: {reason}" if reason else "cost: no path"
    unit = "m" if scene.frame is not None else "cells"
    clearance = path_clearance(scene, search.path)
    return f"cost {search.cost:.6g} (length {search.length:.6g}), least clearance {clearance:.6g} {unit}"
