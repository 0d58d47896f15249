"""`mmp render`: the VLM's picture of a query, clean or with waypoints (docs/design.md section 9)."""

from __future__ import annotations

from ..errors import InputError
from .parser import one_line
from .query import points_in_frame, select_query, write_image


def cmd_render(args) -> int:
    from ..render import vlm_images

    if args.size < 16 or args.size > 8192:
        raise InputError(f"--size {args.size} must be within 16..8192")
    scene, start, goal, _ = select_query(
        args.map,
        args.map_index,
        args.query_index,
        args.start,
        args.goal,
        args.threshold,
        frame=args.frame,
        unknown=args.unknown,
    )
    waypoints = points_in_frame(scene, args.map, args.waypoints, "--waypoints", args.frame) if args.waypoints else []
    from ..render import blocked_candidates, vlm_layout

    kind = args.kind or ("waypoints" if waypoints else "clean")
    # In the waypoints image a candidate on a blocked cell is crossed out, with a legend line (the planner drops it).
    blocked = blocked_candidates(scene, waypoints) if kind == "waypoints" else []
    canvas = vlm_layout(scene, size=args.size, ticks=args.ticks, legend=bool(blocked)).canvas
    if max(canvas) > args.size:  # one pixel per cell at least: cells are never merged (render.py)
        raise InputError(
            f"--size {args.size}: the {scene.width} x {scene.height} map needs {max(canvas)} px "
            f"at one pixel per cell; give a larger --size (at most 8192)"
        )
    mark = bool(blocked)
    clean, marked = vlm_images(scene, start, goal, waypoints, size=args.size, ticks=args.ticks, mark_blocked=mark)
    write_image(marked if kind == "waypoints" else clean, args.out)
    print(f"wrote {one_line(args.out)} ({kind} image, {clean.width} x {clean.height} px)")
    if blocked:
        cells = ", ".join(f"{i} {tuple(waypoints[i - 1])}" for i in blocked)
        print(f"crossed out, on a blocked cell (the planner drops them): waypoint {cells}")
    return 0
