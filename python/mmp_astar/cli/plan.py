"""`mmp plan`: one query, one or more methods, their table or JSON and
picture (docs/design.md section 9). The flags become the methods, the
stages and the search's options of one ``guidance.plan_query``; the work is its."""

from __future__ import annotations

import json
import sys
from typing import List, Optional, Sequence, Tuple

from ..errors import InputError
from .parser import one_line, plan_method
from .query import Point, parse_points, points_in_frame, select_query, write_image


def _plan_methods(args, names: Sequence[str], waypoints: Optional[List[Point]] = None):
    """The methods ``mmp plan`` compares (``--alpha`` / ``--decay`` are
    mmp-astar's ``Method``'s) and the stages that guide them, built (None
    for A* alone): one guidance serves every method."""
    from ..guidance.factories import make_llm_stage, make_vlm_stage
    from ..guidance.llm import GivenWaypoints
    from .config import stage_configs

    methods = [plan_method(n, alpha=args.alpha, decay=args.decay) for n in names]
    if names == ["astar"]:
        return methods, None
    llm = None
    if waypoints is not None or args.waypoints is not None:
        llm = GivenWaypoints(waypoints if waypoints is not None else parse_points(args.waypoints, "--waypoints"))
        if args.route_table:
            raise InputError("--route-table is a setting of the offline guide coarse, not of --waypoints")
    llm_config, vlm_config = stage_configs(args)
    if llm is None:
        llm = make_llm_stage(llm_config, diagonal=args.diagonal)
    vlm = make_vlm_stage(vlm_config, diagonal=args.diagonal) if "mmp-astar" in names else None
    return methods, (llm, vlm)


def _fmt_points(points) -> str:
    return "[" + ", ".join(f"({x}, {y})" for x, y in points) + "]"


def _corridor_line(m, r) -> str:
    """The corridor method's setting and counts, one line (design.md section 5.8)."""
    from ..bench.methods import describe

    return (
        f"corridor ({describe(m)}): operations {r.search.operations}, guide operations {r.guide_operations}, "
        f"map build {r.guide_build_operations}, corridor fallback {'yes' if r.search.corridor_fallback else 'no'}"
    )


def _summary(
    scene, start, goal, results, primary: str, settings: Optional[dict] = None, diagonal: Optional[str] = None
) -> str:
    """``settings``: name -> Method of every method in ``results`` (the corridor's line needs its setting);
    ``diagonal``: the move rule searched with, named on the first line."""
    from ..guidance.planner import CORRIDOR
    from .outcome import stopped_line, world_line

    lines = [
        f"map: {one_line(scene.name)} ({scene.width} x {scene.height}, {scene.format}), "
        f"start {start} -> goal {goal}"
        + (f", diagonal {diagonal}" if diagonal else "")
        + (f", compat {scene.compat}" if scene.compat != "off" else "")
    ]
    astar = results.get("astar")
    wide = max(10, *(len(name) for name in results))  # a corridor's name is longer than the other methods'
    # "map build": the offline guide's one-off work on this map, which this one query pays in full.
    header = (
        f"{'method':<{wide}} {'found':<5} {'length':>8} {'operations':>10} {'storage':>8} "
        f"{'guide ops':>9} {'map build':>9}"
    )
    if astar is not None and len(results) > 1:
        header += f" {'ops vs A*':>9} {'storage vs A*':>13}"
    lines.append(header)
    for name, r in results.items():
        s = r.search
        row = (
            f"{name:<{wide}} {'yes' if s.found else 'no':<5} {s.length:>8.2f} {s.operations:>10} "
            f"{s.storage:>8} {r.guide_operations:>9} {r.guide_build_operations:>9}"
        )
        if astar is not None and len(results) > 1:
            a = astar.search
            row += f" {100.0 * s.operations / a.operations:>8.1f}% {100.0 * s.storage / a.storage:>12.1f}%"
        lines.append(row)
    r = results[primary]
    m = (settings or {}).get(primary)
    corridor = m is not None and m.kind == CORRIDOR
    if corridor:
        lines.append(_corridor_line(m, r))
    elif r.method != "astar":
        lines.append(f"LLM ({r.llm}): {len(r.llm_waypoints)} waypoint(s) {_fmt_points(r.llm_waypoints)}")
    if r.vlm_selected is not None:
        lines.append(f"VLM ({r.vlm}): kept {len(r.vlm_selected)} {_fmt_points(r.vlm_selected)}")
    if r.method != "astar" and not corridor:
        setting = f"alpha {r.alpha:g}, {r.decay}" if r.method == "mmp-astar" else f"alpha {r.alpha:g}"
        lines.append(f"target list used ({r.method}, {setting}): {_fmt_points(r.waypoints)}")
    # Every waypoint given or proposed and not searched for, with why (to_dict's dropped_waypoints).
    dropped = [f"({p[0]}, {p[1]}) {one_line(why)}" for p, why in r.to_dict()["dropped_waypoints"]]
    if dropped:
        lines.append("dropped: " + "; ".join(dropped))
    for line in (world_line(scene, start, goal, r.search), stopped_line(r.search)):
        if line:
            lines.append(line)
    fallbacks = sorted({one_line(f) for res in results.values() for f in res.fallbacks})
    lines.append("fallbacks: " + ("; ".join(fallbacks) if fallbacks else "none"))
    for note in r.notes:
        lines.append(f"note: {one_line(note)}")
    t = r.timings
    lines.append("time: " + ", ".join(f"{k[:-2]} {1000 * v:.1f} ms" for k, v in t.items()))
    return "\n".join(lines)


def check_model_options(args) -> None:
    """The model stages' flags and ``--alpha``, checked before any model is called."""
    from ..guidance.factories import check_stage_options
    from ..guidance.plan_result import check_alpha

    check_stage_options(vlm_size=args.vlm_size, timeout=args.timeout)
    check_alpha(args.alpha)


def _plan_query(args):
    """(map path, scene, start, goal, reference length) the flags name, checked
    before any model stage is built; ``args.diagonal`` set to the map's
    convention when not given (no-corner-cut for MovingAI and robot maps, else always)."""
    from ..guidance.planner import CORRIDOR, CORRIDOR_GUIDE
    from ..guidance.stage_config import stage_kind
    from ..maps import demo_scene_path
    from ..search import check_free
    from .outcome import check_known

    check_model_options(args)
    if args.method.startswith(CORRIDOR) and (args.waypoints is not None or stage_kind(args.llm) != "coarse"):
        raise InputError(CORRIDOR_GUIDE)  # as mmp bench refuses it, before the map is read (design.md section 5.8)
    if args.demo and args.map is not None:
        raise InputError("--demo and --map are exclusive")
    if not args.demo and args.map is None:
        raise InputError("give --map PATH (or --demo)")
    path = str(demo_scene_path()) if args.demo else args.map
    scene, start, goal, reference = select_query(
        path,
        args.map_index,
        args.query_index,
        args.start,
        args.goal,
        args.threshold,
        args.compat,
        frame=args.frame,
        unknown=args.unknown,
    )
    if args.diagonal is None:
        args.diagonal = scene.diagonal_convention
    blocked = scene.fully_blocked_message(path)
    if blocked is not None:  # no start can be free: say why, not "start is blocked"
        raise InputError(blocked)
    check_known(scene, start, "start", args.unknown)
    check_known(scene, goal, "goal", args.unknown)
    return path, scene, check_free(scene, start, "start"), check_free(scene, goal, "goal"), reference


def cmd_plan(args) -> int:
    from ..guidance.planner import plan_query
    from ..robot import costed_scene
    from .outcome import exit_status
    from .robot import check_endpoints, no_path_reason, robot_costs

    path, scene, start, goal, reference = _plan_query(args)
    costs = robot_costs(scene, args)  # --robot-radius (Nav2's inflation) or --costs FILE; None without
    if costs is not None:
        check_endpoints(scene, args, costs, start, goal)
    compare = args.demo or args.compare
    names = list(dict.fromkeys(["astar", "llm-astar", "mmp-astar", args.method] if compare else [args.method]))
    given = points_in_frame(scene, path, args.waypoints, "--waypoints", args.frame) if args.waypoints else None
    methods, stages = _plan_methods(args, names, given)
    settings = dict(zip(names, methods))
    # record_sets: the picture shades closed and open cells.
    options = dict(
        heuristic=args.heuristic,
        diagonal=args.diagonal,
        compat=args.compat,
        mode=args.mode,
        max_operations=args.max_operations,
        time_limit=args.time_limit,
        record_sets=bool(args.out_image or args.demo),
        **({} if costs is None else {"costs": costs}),
    )
    # The map as the robot sees it: its grid carries the costs, so the VLM's
    # pictures show the zone it cannot enter (robot.costed_scene); the LLM's text is the map's.
    seen = scene if costs is None else costed_scene(scene, costs)
    planned = plan_query(seen, start, goal, methods, stages, options, snap_radius=args.snap_radius)
    results = dict(zip(names, planned))
    out_image = args.out_image or ("mmp-demo.png" if args.demo else None)
    if out_image:
        write_image(_plan_picture(scene, start, goal, results, args.method), out_image)
    primary = results[args.method].search
    reason = no_path_reason(scene, args, start, goal, primary) if costs is not None else None
    _print_plan(args, scene, start, goal, results, settings, reference, out_image, costs is not None, reason)
    if reason and args.json:
        print(f"mmp: {reason}", file=sys.stderr)
    return exit_status(primary)


def _print_plan(
    args, scene, start, goal, results: dict, settings: dict, reference, out_image, costed: bool, reason=None
) -> None:
    """The JSON document (``--json``) or the table and its lines (``costed``:
    searched on travel costs, so the primary path's cost and least clearance
    too; ``reason``: why a robot found no path the occupancy map has)."""
    from .robot import cost_line, finite_or_none, path_clearance

    check, reference_line = _reference_check(results, reference, args)
    if args.json:
        doc = _plan_json(
            scene, start, goal, results, args.method, diagonal=args.diagonal, image=out_image, settings=settings
        )
        if reference is not None:
            doc.update(reference_length=reference, reference_check=check)
        doc["mode"] = args.mode  # every output names the mode it searched in
        if costed:  # the primary path's least distance to an obstacle (metres under a frame)
            doc["clearance"] = finite_or_none(path_clearance(scene, results[args.method].search.path))
            if reason:
                doc["reason"] = reason
        print(json.dumps(doc))
        return
    print(_summary(scene, start, goal, results, args.method, settings, args.diagonal))
    if costed:
        print(cost_line(scene, results[args.method].search, reason))
    if reference_line:
        print(reference_line)
    if out_image:
        print(f"picture: {one_line(out_image)}")


def _reference_check(results, reference: Optional[float], args) -> Tuple[str, str]:
    """(check, line) for a .scen query's optimal length: "match" or
    "mismatch" when A* ran with the rule the length assumes, else ""
    (``bench.query.reference_status``, the rule of the bench's rows); the
    line says so ("" when the query has no reference length)."""
    from ..bench.query import reference_status
    from ..maps import REFERENCE_TOLERANCE, reference_checked

    if reference is None:
        return "", ""
    astar = results.get("astar")
    if not reference_checked(args.diagonal, args.heuristic):
        why = f"searched with --diagonal {args.diagonal} --heuristic {args.heuristic}; it assumes no-corner-cut"
        return "", f"reference length: {reference:.8g} (not compared: {why})"
    if astar is None:
        return "", f"reference length: {reference:.8g} (not compared: only A* is optimal; add --compare)"
    s = astar.search
    check = reference_status(reference, s.found, s.length, args.diagonal, args.heuristic)
    if check == "match":
        return check, f"reference length: {reference:.8g}, A* {s.length:.8g}: match"
    found = f"A* {s.length:.8g}" if s.found else "A* found no path"
    return check, (
        f"reference length: MISMATCH: the scenario gives {reference:.8g}, {found} (tolerance {REFERENCE_TOLERANCE:g})"
    )


def _plan_picture(scene, start, goal, results: dict, primary: str):
    """One panel per method (the explored cells, path, waypoints kept, the
    VLM's dropped ones and those on blocked cells; a corridor method's corridor cells shaded under them)."""
    import numpy as np

    from ..render import comparison_image, result_image

    def vlm_dropped(r):  # and the waypoints dropped on blocked cells (crossed out in the picture)
        unpicked = [p for p in r.llm_waypoints if r.vlm_selected is not None and p not in r.vlm_selected]
        blocked = [tuple(p) for p, why in r.to_dict()["dropped_waypoints"] if why == "blocked"]
        return list(dict.fromkeys(unpicked + blocked))

    def corridor_mask(r):  # the cells whose block label the corridor allows (design.md section 5.8)
        return None if r.corridor is None else np.isin(r.corridor.label_array, r.corridor.allowed)

    if len(results) > 1:
        panels = [
            (f"{m} ({r.search.operations} ops)", r.search, vlm_dropped(r), corridor_mask(r)) for m, r in results.items()
        ]
        return comparison_image(scene, start, goal, panels)
    r = results[primary]
    return result_image(
        scene, start, goal, r.search, title=primary, discarded=vlm_dropped(r), corridor=corridor_mask(r)
    )


def _record(r, m) -> dict:
    """A method's record in `mmp plan --json`: ``PlanResult.to_dict``, and
    for the corridor its setting and fallback too (added for the corridor
    only: the other methods' records stay as they were)."""
    from ..guidance.planner import CORRIDOR

    doc = r.to_dict()
    if m is not None and m.kind == CORRIDOR:
        doc.update(weight=m.weight, ring=m.ring, block=m.block, corridor_fallback=bool(r.search.corridor_fallback))
    return doc


def _plan_json(
    scene, start, goal, results: dict, primary: str, *, diagonal: str, image, settings: Optional[dict] = None
) -> dict:
    """`mmp plan --json`: the primary method's record, the map, and the other
    methods without their paths. ``settings``: name -> Method (``_record``)."""
    from .outcome import with_world

    settings = settings or {}
    r = results[primary]
    doc = with_world(_record(r, settings.get(primary)), scene)
    doc.update(map=scene.name, width=scene.width, height=scene.height, start=list(start), goal=list(goal))
    if scene.frame is not None:  # the cell path in metres, cell centres (ROS maps)
        doc["path_world"] = [list(scene.to_world(p)) for p in r.search.path]
    if len(results) > 1:
        doc["baselines"] = {
            m: {k: v for k, v in with_world(_record(o, settings.get(m)), scene).items() if k != "path"}
            for m, o in results.items()
            if m != primary
        }
    if image:
        doc["image"] = image
    doc["diagonal"] = diagonal  # the rule used: by default the map's convention
    return doc
