"""One query, every method: one guidance per guide setting serves all methods
(one LLM and one VLM call per query), each searched, its answer checked
independently of the search (``path_valid``), as result rows.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

from .. import _core
from ..errors import InputError
from ..guidance.planner import Method, plan_query
from ..maps import reference_checked, reference_mismatch
from ..robot import Robot
from ..search import DIAGONALS, Point
from .datasets import Item
from .methods import recorded_decay
from .robot import RobotMap, robot_map


def path_valid(
    scene, path: Sequence[Point], diagonal: str = "always", start: Optional[Point] = None, goal: Optional[Point] = None
) -> bool:
    """A path is valid when it runs from ``start`` to ``goal`` (where given),
    every cell is on the map and free, and every step is one legal move under
    ``diagonal``. ``scene`` is a Scene or a bool occupancy array [y, x]. This
    is the benchmark's own check of the search's answer, so it reads nothing
    the search computed but the path."""
    if diagonal not in DIAGONALS:
        raise InputError(f"diagonal rule {diagonal!r} is not one of {', '.join(DIAGONALS)}")
    if not path:
        return False
    path = [(int(x), int(y)) for x, y in path]
    if (start is not None and path[0] != tuple(start)) or (goal is not None and path[-1] != tuple(goal)):
        return False
    occ = getattr(scene, "occupancy", scene)
    height, width = occ.shape
    # Bounds first: numpy reads occ[y, -1] as the last column, not as an error.
    if not all(0 <= x < width and 0 <= y < height for x, y in path):
        return False
    for (x0, y0), (x1, y1) in zip(path, path[1:]):
        dx, dy = x1 - x0, y1 - y0
        if max(abs(dx), abs(dy)) != 1:
            return False
        if dx and dy:
            if diagonal == "never":
                return False
            if diagonal == "no-corner-cut" and (occ[y0, x1] or occ[y1, x0]):
                return False
    return all(not occ[y, x] for x, y in path)


def polyline(scene, points: Sequence[Point]) -> Tuple[bool, float]:
    """(valid, length) of the straight polyline through the points on a
    Scene or a Grid (a robot's walls: ``bench.robot.RobotMap``)."""
    length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))
    grid = scene if isinstance(scene, _core.Grid) else scene.grid
    valid = all(_core.segment_free(grid, a, b) for a, b in zip(points, points[1:]))
    return valid, length


# ------------------------------------------------------------------ running


def item_rows(
    item: Item, methods: Sequence[Method], stages, search_options: dict, robot: Optional[Robot] = None
) -> List[dict]:
    """Every method on one query (``guidance.planner.plan_query``: one
    guidance per guide setting serves them all) as result rows, each search's
    answer checked by ``path_valid``. ``stages``: plan_query's, a pair
    (llm, vlm) (stage objects built once for the run: ``tasks.build_stages``) or None.
    ``robot``: every method plans on the map as that robot does
    (``bench.robot``: its grid carries the travel costs, the VLM's pictures
    show the zone it cannot enter), and the rows give each path's ``cost``
    and least ``clearance``."""
    return plan_item(item, methods, stages, search_options, robot)[0]


def plan_item(
    item: Item, methods: Sequence[Method], stages, search_options: dict, robot: Optional[Robot] = None
) -> Tuple[List[dict], list]:
    """``item_rows``'s rows and the PlanResults they were made of (one per
    method: what the model stages said, for OUT/samples.jsonl)."""
    assert item.scene is not None  # rows are made only of items without a problem
    rm = None if robot is None else robot_map(item.scene, robot)
    scene = item.scene if rm is None else rm.scene
    results = plan_query(scene, item.start, item.goal, methods, stages, search_options, native_corridor=True)
    return [result_row(item, m, r, search_options, rm) for m, r in zip(methods, results)], results


def call_fields(calls: dict) -> dict:
    """A row's record of its model stages' calls (the Model calls account is
    built from these): per stage the outcome ("answered", "cached",
    "failed: KIND"; "" when the stage made no call), the tokens and the
    model id the reply named ("" when none)."""
    out = {}
    for stage in ("llm", "vlm"):
        c = calls.get(stage)
        out[f"{stage}_call"] = (
            "" if c is None else (c["outcome"] if c["outcome"] != "failed" else f"failed: {c['kind']}")
        )
        out[f"{stage}_tokens_in"] = 0 if c is None else c["prompt_tokens"]
        out[f"{stage}_tokens_out"] = 0 if c is None else c["completion_tokens"]
        # The id the reply named (its "model" field): what answered, beside what was asked.
        out[f"{stage}_served_model"] = (c.get("served_model") or "") if c is not None else ""
    return out


def result_row(item: Item, m: Method, res, search_options: dict, rm: Optional[RobotMap] = None) -> dict:
    """The row of one method's PlanResult: what it found, what it cost (its
    own view of the guidance: LLM-A* never sees the VLM), and the benchmark's
    own check of its answer. ``rm``: the map as the run's robot plans
    on it; the check then counts the cells it cannot enter as blocked, and
    the row gives ``cost`` and ``clearance`` (``robot_fields``)."""
    llm_s, vlm_s = res.timings.get("llm_s", 0.0), res.timings.get("vlm_s", 0.0)
    row = {
        "group": item.group,
        "query": item.name,
        "map": item.map_id,
        "method": m.name,
        "alpha": m.alpha,
        "compat": search_options.get("compat") or "off",
        "mode": search_options.get("mode") or "reference",
        "decay": recorded_decay(m),
        "guide_operations": res.guide_operations,
        "guide_build_operations": res.guide_build_operations,
        "model_ms": 1000.0 * (llm_s + vlm_s),
        # The offline guide's own wall time (its work is guide_operations; a
        # corridor row's is the core's clock of route and rings): 0 for a model.
        "guide_ms": 1000.0 * llm_s if res.guide_operations else 0.0,
        "fallbacks": "; ".join(res.fallbacks),
        **call_fields(res.calls),
        "reference_length": "" if item.reference_length is None else item.reference_length,
        "reference_check": "",
    }
    if res.search is None:  # a polyline method
        pts = res.search_waypoints
        # Rows are made only of items without a problem: those have their scene and ends.
        assert item.scene is not None and item.start is not None and item.goal is not None
        valid, length = polyline(item.scene if rm is None else rm.walls, [item.start, *pts, item.goal])
        row.update(
            found=valid,
            valid=valid,
            length=length,
            operations="",
            storage="",
            expansions="",
            waypoints=len(pts),
            search_ms=0.0,
            rekeys="",
            corridor_fallback=False,
        )
        if rm is not None:  # no cells to read a clearance or a cost from
            row.update(cost="", clearance="")
        return row
    r = res.search
    walls = item.scene if rm is None else rm.blocked
    valid = r.found and path_valid(walls, r.path, search_options.get("diagonal", "always"), item.start, item.goal)
    row.update(
        found=r.found,
        valid=valid,
        length=r.length if r.found else "",
        operations=r.operations,
        storage=r.storage,
        expansions=r.expansions,
        waypoints=len(r.waypoints) - 2,
        search_ms=1000.0 * r.wall_time_s,
        # Open-list entries re-keyed at target switches, beside operations
        # (design.md section 5.5), and whether a corridor search fell back to
        # the full map (its operations hold both searches': section 5.8).
        rekeys=r.rekeys,
        corridor_fallback=r.corridor_fallback,
    )
    row["reference_check"] = reference_check(item, m, r, search_options)
    if rm is not None:
        row.update(robot_fields(r, rm))
    return row


def robot_fields(r, rm: RobotMap) -> dict:
    """A robot's row beside ``length``: the path's ``cost`` (its travel
    costs) and ``clearance``, its cells' least distance to an obstacle
    (metres under a frame, else cells); "" for no path, None (null) on a map
    without obstacles (infinite), as ``mmp plan --json`` gives it."""
    if not r.found:
        return {"cost": "", "clearance": ""}
    clearance = rm.clearance(r.path)
    return {"cost": r.cost, "clearance": clearance if clearance is not None and math.isfinite(clearance) else None}


def reference_check(item: Item, m: Method, r, search_options: dict) -> str:
    """The reference check of a bench row (``reference_status``): only an A*
    row has one (guided and weighted searches are not optimal)."""
    if m.kind != "astar":
        return ""
    diagonal, heuristic = search_options.get("diagonal", "always"), search_options.get("heuristic", "euclidean")
    return reference_status(item.reference_length, r.found, r.length, diagonal, heuristic)


def reference_status(reference: Optional[float], found: bool, length: float, diagonal: str, heuristic: str) -> str:
    """ "match" or "mismatch" of an A* search's length against a query's
    reference length (a MovingAI .scen's optimal length) when it ran with the
    rule that length assumes (``maps.reference_checked``), else "" (other
    rules give other lengths). One rule for the bench's rows and ``mmp plan``."""
    if reference is None or not reference_checked(diagonal, heuristic):
        return ""
    return "mismatch" if not found or reference_mismatch(length, reference) else "match"
