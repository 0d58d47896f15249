"""The ``mmp`` command: plan, render (docs/design.md section 9).

Exit status: 0 ok, 3 when `mmp plan`'s query has no path (its output still
printed; cli/outcome.py), 2 bad input, 1 any other failure. Errors are one
line on stderr; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Dict, List, NoReturn, Optional, Sequence, Tuple

from ..errors import InputError, MMPError, flag_names
from .parser import build_parser as _build_parser
from .parser import one_line, plan_method

Point = Tuple[int, int]


# ------------------------------------------------------------------ helpers


def parse_point(text: str, what: str) -> Point:
    """``X,Y`` as on the command line (the same parser as ``mmp_plan``)."""
    from .._core import parse_point as core_parse_point

    return core_parse_point(text, what)


def parse_points(text: str, what: str) -> List[Point]:
    """``X,Y;X,Y;...`` (the same parser as ``mmp_plan``)."""
    from .._core import parse_points as core_parse_points

    return core_parse_points(text, what)


def parse_world_point(text: str, what: str) -> Tuple[float, float]:
    """``X,Y`` in metres (``--frame world``): two finite numbers."""
    from ..maps import ascii_float

    parts = [ascii_float(v) for v in text.split(",")]  # ASCII digits only, as mmp_plan reads them
    values = [v for v in parts if v is not None] if None not in parts and len(parts) == 2 else []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise InputError(f"{what} {text!r} is not X,Y in metres (two finite numbers)")
    return values[0], values[1]


def _frame_check(scene, path: str) -> None:
    if scene.frame is None:
        raise InputError(
            f"--frame world: {path} has no world frame (only a ROS map YAML with resolution and origin has one)"
        )


def _world_cell(scene, text: str, what: str) -> Point:
    """The cell holding ``X,Y`` metres; outside the map: a one-line error naming the flag."""
    point = parse_world_point(text, what)
    try:
        return scene.to_cell(point)
    except InputError as exc:
        raise InputError(f"{what} {text}: {exc}") from None


def _points_in_frame(scene, path: str, text: str, what: str, frame: str) -> List[Point]:
    """``--waypoints`` as cells: parsed as cells, or in metres and mapped to
    cells (a point outside the map is an error) with ``--frame world``."""
    if frame != "world":
        return parse_points(text, what)
    _frame_check(scene, path)
    return [_world_cell(scene, t, what) for t in text.split(";")]


# Flags whose value may start with "-" (a negative X in metres or cells):
# argparse reads "-0.9,0.4" as a flag, so "--start -0.9,0.4" is joined into
# "--start=-0.9,0.4" before parsing.
_POINT_FLAGS = ("--start", "--goal", "--waypoints")


def join_negative_points(argv: Sequence[str]) -> List[str]:
    """argv with ``FLAG -X,Y`` written ``FLAG=-X,Y`` for the point flags, when
    the value starts with "-" and a digit or "." (never the look of a flag)."""
    out: List[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if token == "--":
            out.extend(argv[i:])
            break
        if token in _POINT_FLAGS and len(nxt) > 1 and nxt[0] == "-" and (nxt[1].isdigit() or nxt[1] == "."):
            out.append(f"{token}={nxt}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def select_query(
    path: str,
    map_index: Optional[int],
    query_index: Optional[int],
    start: Optional[str],
    goal: Optional[str],
    threshold: int = 128,
    compat: Optional[str] = None,
    *,
    frame: str = "cell",
    unknown: str = "blocked",
):
    """The scene, (start, goal) that the flags name and the query's reference
    length. ``--query-index`` counts across all maps of an environment list
    unless ``--map-index`` picks one map (the core's locate_query, which
    mmp_plan uses too). The reference length: a .scen's optimal
    length when the query is the file's (neither --start nor --goal given), else None.
    With ``frame="world"`` start and goal are metres in the map's frame."""
    from .._core import locate_query
    from ..maps import load_maps

    scenes = load_maps(path, threshold=threshold, compat=compat, unknown=unknown)
    scene_i, query_i = locate_query([len(s.queries) for s in scenes], map_index, query_index, one_line(path))
    scene = scenes[scene_i]
    has_query = query_i < len(scene.queries)
    if (start is None or goal is None) and not has_query:
        raise InputError(f"{path} has no query: give --start X,Y and --goal X,Y")
    if frame == "world":
        _frame_check(scene, path)

    def point(text: Optional[str], what: str, default: Point) -> Point:
        if text is None:
            return default
        return _world_cell(scene, text, what) if frame == "world" else parse_point(text, what)

    s = point(start, "--start", scene.queries[query_i].start if has_query else (0, 0))
    g = point(goal, "--goal", scene.queries[query_i].goal if has_query else (0, 0))
    reference = scene.queries[query_i].optimal_length if has_query and start is None and goal is None else None
    return scene, s, g, reference


def _reference_check(results, reference: Optional[float], args) -> Tuple[str, str]:
    """(check, line) for a .scen query's optimal length: "match" or
    "mismatch" when A* ran with the rule the length assumes, else ""; the
    line says so ("" when the query has no reference length)."""
    from ..maps import REFERENCE_TOLERANCE, reference_checked, reference_mismatch

    if reference is None:
        return "", ""
    astar = results.get("astar")
    if not reference_checked(args.diagonal, args.heuristic):
        why = f"searched with --diagonal {args.diagonal} --heuristic {args.heuristic}; it assumes no-corner-cut"
        return "", f"reference length: {reference:.8g} (not compared: {why})"
    if astar is None:
        return "", f"reference length: {reference:.8g} (not compared: only A* is optimal; add --compare)"
    s = astar.search
    if s.found and not reference_mismatch(s.length, reference):
        return "match", f"reference length: {reference:.8g}, A* {s.length:.8g}: match"
    found = f"A* {s.length:.8g}" if s.found else "A* found no path"
    return "mismatch", (
        f"reference length: MISMATCH: the scenario gives {reference:.8g}, {found} (tolerance {REFERENCE_TOLERANCE:g})"
    )


def _write_image(img, path: str) -> None:
    from ..render import to_png_bytes

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise InputError(f"--out-image/--out {path!r}: only .png is written")
    from ..files import atomic_write_bytes

    atomic_write_bytes(target, to_png_bytes(img))  # private temp file + atomic replace


# ------------------------------------------------------------------ plan


# What --method takes: guidance.planner's METHODS and the corridor's spelling (bench/methods.py).
def _plan_methods(args, names: Sequence[str], waypoints: Optional[List[Point]] = None):
    """The methods ``mmp plan`` compares, and the Planner whose stages guide
    them (None for A* alone): one guidance serves every method."""
    from ..guidance.factories import make_llm_stage, make_vlm_stage
    from ..guidance.llm import GivenWaypoints
    from ..guidance.planner import Planner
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
    lead = "mmp-astar" if "mmp-astar" in names else "llm-astar"
    vlm = make_vlm_stage(vlm_config, diagonal=args.diagonal) if lead == "mmp-astar" else None
    planner = Planner(
        method=lead,
        llm=llm,
        vlm=vlm,
        alpha=args.alpha if lead == "mmp-astar" else None,
        snap_radius=args.snap_radius,
        compat=args.compat,
        diagonal=args.diagonal,
    )
    return methods, planner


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


def _check_model_options(args) -> None:
    from ..guidance.factories import check_stage_options

    check_stage_options(vlm_size=args.vlm_size, timeout=args.timeout, alpha=args.alpha)


def cmd_plan(args) -> int:
    from ..guidance.planner import CORRIDOR, CORRIDOR_GUIDE, plan_query
    from ..guidance.stage_config import stage_kind
    from ..maps import demo_scene_path
    from ..search import check_free
    from .outcome import check_known, exit_status

    _check_model_options(args)
    if args.method.startswith(CORRIDOR) and (args.waypoints is not None or stage_kind(args.llm) != "coarse"):
        raise InputError(CORRIDOR_GUIDE)  # as mmp bench refuses it, before the map is read (design.md section 5.8)
    if args.demo and args.map is not None:
        raise InputError("--demo and --map are exclusive")
    if not args.demo and args.map is None:
        raise InputError("give --map PATH (or --demo)")
    path = str(demo_scene_path()) if args.demo else args.map
    compare = args.demo or args.compare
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
    if args.diagonal is None:  # the map's convention: no-corner-cut for MovingAI and robot maps, else always
        args.diagonal = scene.diagonal_convention
    blocked = scene.fully_blocked_message(path)
    if blocked is not None:  # no start can be free: say why, not "start is blocked"
        raise InputError(blocked)
    # Bad coordinates are reported before any model stage is built.
    check_known(scene, start, "start", args.unknown)
    check_known(scene, goal, "goal", args.unknown)
    start, goal = check_free(scene, start, "start"), check_free(scene, goal, "goal")
    names = list(dict.fromkeys(["astar", "llm-astar", "mmp-astar", args.method] if compare else [args.method]))
    given = _points_in_frame(scene, path, args.waypoints, "--waypoints", args.frame) if args.waypoints else None
    methods, planner = _plan_methods(args, names, given)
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
    )
    results = dict(zip(names, plan_query(scene, start, goal, methods, planner, options)))
    check, reference_line = _reference_check(results, reference, args)

    out_image = args.out_image or ("mmp-demo.png" if args.demo else None)
    if out_image:
        _write_image(_plan_picture(scene, start, goal, results, args.method), out_image)
    if args.json:
        doc = _plan_json(
            scene, start, goal, results, args.method, diagonal=args.diagonal, image=out_image, settings=settings
        )
        if reference is not None:
            doc.update(reference_length=reference, reference_check=check)
        doc["mode"] = args.mode  # every output names the mode it searched in
        print(json.dumps(doc))
        return exit_status(results[args.method].search)
    print(_summary(scene, start, goal, results, args.method, settings, args.diagonal))
    if reference_line:
        print(reference_line)
    if out_image:
        print(f"picture: {one_line(out_image)}")
    return exit_status(results[args.method].search)


def _plan_picture(scene, start, goal, results: dict, primary: str):
    """One panel per method (the explored cells, path, waypoints kept and the
    VLM's dropped ones; a corridor method's corridor cells shaded under them)."""
    import numpy as np

    from ..render import comparison_image, result_image

    def vlm_dropped(r):
        return [p for p in r.llm_waypoints if r.vlm_selected is not None and p not in r.vlm_selected]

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


# ------------------------------------------------------------------ render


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
    waypoints = _points_in_frame(scene, args.map, args.waypoints, "--waypoints", args.frame) if args.waypoints else []
    from ..render import vlm_layout

    canvas = vlm_layout(scene, size=args.size, ticks=args.ticks).canvas
    if max(canvas) > args.size:  # one pixel per cell at least: cells are never merged (render.py)
        raise InputError(
            f"--size {args.size}: the {scene.width} x {scene.height} map needs {max(canvas)} px "
            f"at one pixel per cell; give a larger --size (at most 8192)"
        )
    clean, marked = vlm_images(scene, start, goal, waypoints, size=args.size, ticks=args.ticks)
    kind = args.kind or ("waypoints" if waypoints else "clean")
    _write_image(marked if kind == "waypoints" else clean, args.out)
    print(f"wrote {one_line(args.out)} ({kind} image, {clean.width} x {clean.height} px)")
    return 0


# ------------------------------------------------------------------ gen, bench


def cmd_gen(args) -> int:
    from ..bench.generate import generate

    summary = generate(args.kind, args.per_level, args.seed, args.out, force=args.force)
    if args.json:
        print(json.dumps(summary))
    else:
        files = summary["files"]
        per_group = ", ".join(f"{g} {n}" for g, n in files.items())
        print(
            f"wrote {sum(files.values())} query files to {one_line(args.out)} ({args.kind}, seed {args.seed}): "
            f"{per_group}"
        )
    return 0


def _bench_command() -> str:
    return "mmp bench " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["bench"] else "mmp bench ..."


def _print_overall(summary: dict) -> None:
    from ..bench.reports import _pct, fallback_flags

    print(
        f"{'method':<16} {'ops %':>7} {'ops+guide %':>11} {'all work %':>10} {'storage %':>9} {'length %':>8} "
        f"{'valid %':>7} {'fail':>5} {'fell back':>9}"
    )
    for m, by in summary.items():
        s = by["overall"]
        print(
            f"{m:<16} {_pct(s['ops_geo']):>7} {_pct(s['ops_total_geo']):>11} "
            f"{_pct(s.get('ops_all_geo')):>10} "
            f"{_pct(s['storage_geo']):>9} {_pct(s['length_geo']):>8} {s['valid_ratio']:>7.1f} "
            f"{s['failures']:>5} {s.get('fallbacks', 0):>9}"
        )
    for flag in fallback_flags(summary):
        print(f"mmp: flag: {one_line(flag)}", file=sys.stderr)


def _bench_prices(args) -> dict:
    """Per model stage (USD per million tokens in, out): the flag, else the config file's provider."""
    from .config import provider_price

    prices = {}
    for stage in ("llm", "vlm"):
        price = getattr(args, f"{stage}_price") or provider_price(args.config_table, getattr(args, stage))
        if price is not None:
            prices[stage] = price
    return prices


def cmd_bench(args) -> int:
    """Flags to one ``bench.RunOptions`` for ``bench.evaluate`` (``--robustness``:
    ``bench.robustness``; ``--dry-run``: ``bench.estimate.estimate``), then the console lines."""
    import dataclasses

    from ..bench.options import RunOptions
    from ..bench.run import evaluate
    from .config import stage_configs

    if args.robustness:
        if args.dry_run:
            raise InputError("--dry-run estimates model calls; --robustness makes none (its waypoints are oracles)")
        return _bench_robustness(args)
    if args.out is None and not args.dry_run:
        raise InputError("the following arguments are required: --out (or --dry-run, which writes nothing)")
    llm, vlm = stage_configs(args)
    # These fields are the stages' flags, or no flag; every other field is the flag of its name.
    derived: Dict[str, Any] = dict(
        llm=llm,
        vlm=vlm,
        prices=_bench_prices(args),
        command=_bench_command(),
    )
    flags = {f.name: getattr(args, f.name) for f in dataclasses.fields(RunOptions) if f.name not in derived}
    options = RunOptions(**flags, **derived)
    if args.dry_run:
        from ..bench.estimate import estimate

        _print_estimate(estimate(args.dataset, args.methods, options=options))
        return 0
    ev = evaluate(args.dataset, args.methods, options=options)
    _print_evaluation(ev)
    if ev.model_failure:
        # Every row and report is written; the run as a whole did not measure the models.
        print(
            f"mmp bench: error: {one_line(ev.model_failure, 600)}; every row is in {one_line(str(ev.out))}",
            file=sys.stderr,
        )
        return 1
    return 0


def _tokens(n: Optional[float]) -> str:
    return "unknown" if n is None else f"{n:.0f}"


def _usd_or_none(v: Optional[float]) -> str:
    return "no price set" if v is None else f"{v:.4f} USD"


def _print_estimate(est) -> None:
    """``mmp bench --dry-run``'s lines: the queries, then per model stage what it would send."""
    skipped = "".join(f", {r} {n}" for r, n in sorted(est.skipped.items()))
    print(
        f"dry run: nothing sent, nothing written; {est.queries} queries x {len(est.methods)} methods, "
        f"{est.to_run} to run"
        + (f", {est.done} done in the earlier session" if est.done else "")
        + (f", {sum(est.skipped.values())} skipped (no call){skipped}" if est.skipped else "")
    )
    if not est.stages:
        print("model calls: none (no method uses a model stage)")
    for s in est.stages:
        if s.offline:
            print(f"{s.stage} {s.spec}: offline, no call, no cost")
            continue
        where = f"{s.spec} at {s.endpoint}" + (" (replay: answers only from the cache)" if s.replay else "")
        uncertain = (
            f" ({s.uncertain} of them after an LLM reply not known yet: the run skips those whose reply "
            "leaves no waypoint)"
            if s.uncertain
            else ""
        )
        print(
            f"{s.stage} {where}: {s.calls} calls, {s.cached} of {s.calls} answered by the cache, "
            f"{s.to_send} to send{uncertain}"
            + (f"; {s.not_sent} prompts over the token budget, never sent" if s.not_sent else "")
            + (f"; {s.replay_misses} queries the replay cache cannot answer" if s.replay_misses else "")
        )
        sizes = ", ".join(f"{w} x {h} px" for w, h in s.image_sizes)
        if not s.images:
            images = ""
        elif s.image_rule:
            images = f"; {s.images} images ({sizes}), at most {s.image_tokens} tokens ({s.image_rule})"
        else:
            images = (
                f"; {s.images} images ({sizes}), their tokens not counted (no documented rule for "
                f"{s.spec}: the provider counts images its own way)"
            )
        print(f"  prompt: {s.prompt_chars} characters, about {s.prompt_tokens} tokens ({s.token_source}){images}")
        typical = (
            f", typically {s.completion_tokens_typical:.0f} ({s.typical_completion:.0f} a call, {s.typical_source})"
            if s.typical_completion is not None
            else ", no earlier run's figure (none in OUT/samples.jsonl)"
        )
        print(
            f"  completion: at most {_tokens(s.completion_tokens_max)} tokens "
            f"(max_tokens {s.max_tokens if s.max_tokens is not None else 'unset'} a call){typical}"
        )
        if s.price_in is None:
            print("  cost: no price set (--" + s.stage + "-price IN,OUT or price_in/price_out in the config file)")
        else:
            typical_cost = f", typically {s.cost_typical_usd:.4f} USD" if s.cost_typical_usd is not None else ""
            # A figure that leaves the images out is no bound: it says what it counts instead.
            bound = "text tokens only:" if s.text_only else "at most"
            print(
                f"  cost: {bound} {_usd_or_none(s.cost_max_usd)}{typical_cost} "
                f"(price {s.price_in:g} in, {s.price_out:g} out per million tokens"
                + ("; images not included" if s.text_only else "; images included" if s.images else "")
                + ")"
            )
    models = [s for s in est.stages if not s.offline]
    if models:
        unpriced = [s.stage for s in models if s.to_send and s.cost_max_usd is None]
        total = sum(s.cost_max_usd or 0.0 for s in models if s.to_send)
        partial = any(s.text_only for s in models if s.to_send)
        cost = (
            f"cost unknown (no price for {', '.join(unpriced)})"
            if unpriced
            else f"cost {total:.4f} USD, text tokens only (images not counted)"
            if partial
            else f"cost at most {total:.4f} USD"
        )
        cache = f"cache: {one_line(est.cache)}" if est.cache else "no cache file yet"
        print(f"total: {est.to_send} calls to send ({cache}); {cost}")


def _print_evaluation(ev) -> None:
    """The console lines of a finished run: the summary table on stdout, the counts on stderr."""
    from ..bench.results import left_out_note

    if ev.started:
        where = one_line(str(ev.out))
        print(f"mmp bench: --resume: {where} held no run yet; this was its first session", file=sys.stderr)
    if ev.dropped:
        print(f"mmp bench: {left_out_note(ev.dropped, 'the earlier session' + chr(39) + 's rows')}", file=sys.stderr)
    for note in ev.notes:
        print(f"mmp bench: note: {one_line(note)}", file=sys.stderr)
    print(
        f"{ev.total} queries x {len(ev.methods)} methods in {ev.seconds:.1f} s -> {one_line(str(ev.out))}"
        + (f" ({ev.carried} from the earlier session)" if ev.carried else "")
    )
    if ev.summary:
        _print_overall(ev.summary)
    if ev.reference_mismatches:
        print(
            f"mmp bench: {len(ev.reference_mismatches)} A* lengths differ from the scenario's optimal length "
            f"(listed in report.md)",
            file=sys.stderr,
        )
    from ..bench.reports import template_hints

    for stage, a in ev.model_calls.get("stages", {}).items():
        kinds = "".join(f", {k} {n}" for k, n in sorted(a["failed_by"].items()))
        served = ", ".join(f"{one_line(m, 80)} {n}" for m, n in (a.get("served_models") or {}).items())
        print(
            f"model calls, {stage}: {a['queries']} queries, {a['answered']} answered, {a['cached']} cached, "
            f"{a['failed']} failed{kinds}" + (f"; served by {served}" if served else "")
        )
    for hint in template_hints(ev.model_calls):
        print(f"mmp bench: {hint}", file=sys.stderr)
    print(
        f"mmp bench: {ev.total - ev.failed} of {ev.total} queries ran, {ev.failed} skipped"
        + (" (reasons in report.md)" if ev.failed else ""),
        file=sys.stderr,
    )


def _bench_robustness(args) -> int:
    from ..bench.datasets import dataset_diagonal, load_dataset
    from ..bench.executors import check_workers
    from ..bench.methods import parse_methods
    from ..bench.reports import _finite, machine_note, robustness_markdown
    from ..bench.robustness import robustness
    from ..bench.run import check_apart, prepare_out_dir
    from ..files import atomic_write_text
    from ..guidance.planner import DEFAULT_ALPHA

    _check_model_options(args)
    check_workers(args.workers)
    notes: List[str] = []
    methods = parse_methods(
        args.methods,
        alpha=DEFAULT_ALPHA if args.alpha is None else args.alpha,
        sweep=args.alpha_sweep,
        pareto=args.pareto,
        decay=args.decay,
        notes=notes,
    )
    for note in notes:
        print(f"mmp bench: note: {one_line(note)}", file=sys.stderr)
    items = [it for it in load_dataset(args.dataset, compat=args.compat)[: args.limit] if not it.problem]
    if args.diagonal is None:
        args.diagonal = dataset_diagonal(items)
    check_apart(args.out, args.dataset)
    folder = prepare_out_dir(args.out, force=args.force)
    out = folder.path
    t0 = time.perf_counter()
    with folder.lock:
        table = robustness(
            items,
            [m for m in methods if m.kind in ("astar", "llm-astar", "mmp-astar")],
            workers=args.workers,
            search_options=dict(heuristic=args.heuristic, diagonal=args.diagonal, compat=args.compat, mode=args.mode),
        )
        atomic_write_text(out / "robustness.json", json.dumps(_finite(table), indent=1, allow_nan=False))
        atomic_write_text(
            out / "robustness.md", robustness_markdown(table, command=_bench_command(), machine=machine_note())
        )
    print(f"{len(items)} queries, {len(table)} rows in {time.perf_counter() - t0:.1f} s -> {out / 'robustness.md'}")
    return 0


def cmd_report(args) -> int:
    """Rebuild report.md, results.csv, summary.json and the plots from OUT/results.jsonl."""
    from ..bench.rebuild import rebuild_reports
    from ..bench.results import RESULTS_FILE

    out = Path(args.out).expanduser()
    if not out.is_dir():
        raise InputError(f"{args.out}: no such folder")
    rebuilt = rebuild_reports(out)
    for note in rebuilt.notes:
        print(f"mmp report: {one_line(note)}", file=sys.stderr)
    print(
        f"{rebuilt.done} of {rebuilt.total} queries in {one_line(str(out / RESULTS_FILE))} -> "
        f"{one_line(str(out / 'report.md'))}"
    )
    if rebuilt.summary:
        _print_overall(rebuilt.summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    return _build_parser(
        {"plan": cmd_plan, "render": cmd_render, "gen": cmd_gen, "bench": cmd_bench, "report": cmd_report}
    )


class Interrupted(BaseException):
    """SIGTERM: ends the command as Ctrl-C does (exit 143 instead of 130)."""

    exit_status = 143


def _on_sigterm(signum, frame):
    raise Interrupted()


def _exit_now(status: int) -> NoReturn:
    # Threads still waiting on a model call would hold a normal exit until
    # their timeout; every finished row is already on disk, so leave now.
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(status)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_negative_points(sys.argv[1:] if argv is None else list(argv)))
    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(parser, args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(parser, args) -> int:
    try:
        from . import config

        # Only plan and bench read the config file: a broken one must not stop gen or render.
        # args.config is the --config path; args.config_table what the file holds.
        reads_config = args.command in ("plan", "bench")
        path = (args.config if args.config else config.default_path()) if reads_config else None
        args.config_table = config.load(path)
        config.resolve(args, args.config_table)
        with flag_names():  # messages name the flags, not the Python keywords
            return args.func(args)
    except InputError as exc:
        print(f"mmp: error: {one_line(str(exc), 2000)}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 2
    except MMPError as exc:
        print(f"mmp: error: {one_line(str(exc), 2000)}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 1
    except (KeyboardInterrupt, Interrupted) as exc:
        status = exc.exit_status if isinstance(exc, Interrupted) else 130
        out = getattr(args, "out", None)
        if args.command == "bench" and out and (Path(out) / "results.jsonl").exists():
            print(
                f"mmp: interrupted; every finished query is in {Path(out) / 'results.jsonl'}; "
                f"continue with the same command and --resume",
                file=sys.stderr,
            )
        else:
            print("mmp: interrupted", file=sys.stderr)
        _exit_now(status)
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:  # a bug: still one line unless --debug
        print(
            f"mmp: internal error: {exc.__class__.__name__}: {one_line(str(exc), 2000)} (rerun with --debug)",
            file=sys.stderr,
        )
        if args.debug:
            traceback.print_exc()
        return 1
