"""`mmp plan --robot-radius ...`: the map inflated into travel costs
(docs/design.md section 14), in real `mmp` processes. The expected costs come
from a Dijkstra over the inflation formula written out in
tests/support/reference_costs.py (Nav2's, SPEC section 14), on distances from
scipy-free brute force.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mmp_astar

from reference_costs import dijkstra, nav2_costs
from repo_paths import REPO
from run_helpers import mmp

ROOMS = REPO / "examples" / "rooms.yaml"


def plan(*args, status=0):
    proc = mmp("plan", *args)
    assert proc.returncode == status, proc.stderr
    return proc


def test_robot_radius_on_a_ros_map_costs_dijkstra_and_keeps_clear():
    """rooms.yaml (0.05 m a cell): radii in metres; the JSON's cost is the
    least cost over the inflated map, its clearance the path's least
    distance to an obstacle, above the robot radius; length stays geometric."""
    scene = mmp_astar.load_map(str(ROOMS))
    occ = np.asarray(scene.occupancy, bool)
    start, goal = (5, 50), (70, 15)
    args = ["--map", str(ROOMS), "--start", "5,50", "--goal", "70,15", "--method", "astar", "--json"]
    robot = ["--robot-radius", "0.08", "--inflation-radius", "0.42"]
    doc = json.loads(plan(*args, *robot, "--cost-scaling-factor", "5").stdout)
    costs, ys, xs = nav2_costs(occ, 0.05, 0.08, 0.42, 5.0)
    assert doc["found"]
    assert doc["cost"] == pytest.approx(dijkstra(occ, costs, start, goal, doc["diagonal"]), rel=1e-5)
    clear = min(math.sqrt(float(np.min((xs - x) ** 2 + (ys - y) ** 2))) * 0.05 for x, y in doc["path"])
    assert doc["clearance"] == pytest.approx(clear, rel=1e-6) and clear > 0.08
    assert doc["length"] == pytest.approx(sum(math.dist(a, b) for a, b in zip(doc["path"], doc["path"][1:])))
    assert doc["cost"] > doc["length"]
    plain = json.loads(plan(*args).stdout)
    assert plain["cost"] == plain["length"] and "clearance" not in plain
    text = plan(*args[:-1], *robot).stdout
    assert "least clearance" in text and " m" in text


def test_robot_flags_on_a_cell_map_use_cells_and_nav2_defaults():
    """A map without a frame: radii in cells; the defaults are Nav2's
    (inflation 0.55, scaling 10, multiplier 2), so a robot radius of 0.5
    cells blocks only the obstacles themselves and the band is empty."""
    maze = REPO / "examples" / "maze.map"
    scene = mmp_astar.load_map(str(maze))
    occ = np.asarray(scene.occupancy, bool)
    free = [(x, y) for y in range(occ.shape[0]) for x in range(occ.shape[1]) if not occ[y, x]]
    start, goal = free[0], free[-1]
    q = ["--start", f"{start[0]},{start[1]}", "--goal", f"{goal[0]},{goal[1]}"]
    doc = json.loads(plan("--map", str(maze), *q, "--method", "astar", "--json", "--robot-radius", "0.5").stdout)
    plain = json.loads(plan("--map", str(maze), *q, "--method", "astar", "--json").stdout)
    assert doc["cost"] == pytest.approx(plain["length"]) and doc["clearance"] >= 1.0
    wide = json.loads(
        plan(
            "--map", str(maze), *q, "--method", "astar", "--json", "--robot-radius", "0.5", "--inflation-radius", "3.2"
        ).stdout
    )
    costs, _, _ = nav2_costs(occ, 1.0, 0.5, 3.2)
    assert wide["cost"] == pytest.approx(dijkstra(occ, costs, start, goal, wide["diagonal"]), rel=1e-5)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--inflation-radius", "1"], "--inflation-radius need --robot-radius"),
        (["--robot-radius", "0.1", "--compat", "llm-astar"], "--compat llm-astar takes no costs"),
        (["--robot-radius", "-1"], "robot_radius"),
        (["--robot-radius", "0.6"], "inflation_radius"),  # above Nav2's default inflation radius 0.55
        (["--robot-radius", "x"], "'x' is not a number"),
    ],
)
def test_bad_robot_flags_are_one_line_exit_2(extra, message):
    proc = plan("--map", str(ROOMS), "--start", "5,50", "--goal", "70,15", "--method", "astar", *extra, status=2)
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stdout == ""


def test_start_inside_the_robot_radius_is_refused():
    """A start closer to an obstacle than the robot radius is blocked: one line, exit 2, naming its clearance."""
    scene = mmp_astar.load_map(str(ROOMS))
    occ = np.asarray(scene.occupancy, bool)
    y, x = np.argwhere(~occ[1:-1, 1:-1] & (occ[:-2, 1:-1] | occ[2:, 1:-1]))[0] + 1
    proc = plan(
        "--map", str(ROOMS), "--start", f"{x},{y}", "--goal", "70,15", "--method", "astar", "--robot-radius", "0.1",
        status=2,
    )  # fmt: skip
    assert f"start ({x}, {y}) is inside the robot's inflated zone: its clearance 0.05 m" in proc.stderr
    assert "is within the robot radius 0.1 m" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
