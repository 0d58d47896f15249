"""The ``mmp`` command: plan, render (SPEC section 9).

Exit status: 0 ok (a search that finds no path is ok), 2 bad input, 1 any
other failure. Errors are one line on stderr; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from .errors import InputError, MMPError

Point = Tuple[int, int]


# ------------------------------------------------------------------ helpers


def parse_point(text: str, what: str) -> Point:
    """``X,Y`` as on the command line (the same parser as ``mmp_plan``)."""
    from ._core import parse_point as core_parse_point

    return core_parse_point(text, what)


def parse_points(text: str, what: str) -> List[Point]:
    """``X,Y;X,Y;...`` (the same parser as ``mmp_plan``)."""
    from ._core import parse_points as core_parse_points

    return core_parse_points(text, what)


def demo_scene_path() -> Path:
    """The bundled demo scene: installed beside the package, or in the repo."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "examples" / "demo_scene.json",
                      here.parent.parent / "examples" / "demo_scene.json"):
        if candidate.exists():
            return candidate
    raise MMPError("the bundled demo scene is missing from this installation")


def _index(text: str) -> int:
    """An argparse type for --map-index / --query-index: the same range as
    mmp_plan (a non-negative 64-bit integer), so a huge value is a one-line
    error, not an overflow in the core's binding."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-negative integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-negative integer")
    if value >= 2 ** 63:
        raise argparse.ArgumentTypeError(f"'{text}' is too large")
    return value


def select_query(path: str, map_index: Optional[int], query_index: Optional[int],
                 start: Optional[str], goal: Optional[str], threshold: int = 128):
    """The scene and (start, goal) that the flags name. ``--query-index``
    counts across all maps of an environment list unless ``--map-index``
    picks one map (the core's locate_query, which mmp_plan uses too)."""
    from ._core import locate_query
    from .maps import load_maps

    scenes = load_maps(path, threshold=threshold)
    scene_i, query_i = locate_query([len(s.queries) for s in scenes], map_index, query_index, path)
    scene = scenes[scene_i]
    has_query = query_i < len(scene.queries)
    if (start is None or goal is None) and not has_query:
        raise InputError(f"{path} has no query: give --start X,Y and --goal X,Y")
    s = parse_point(start, "--start") if start is not None else scene.queries[query_i].start
    g = parse_point(goal, "--goal") if goal is not None else scene.queries[query_i].goal
    return scene, s, g


def _write_image(img, path: str) -> None:
    from .render import to_png_bytes

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise InputError(f"--out-image/--out {path!r}: only .png is written")
    from .files import atomic_write_bytes

    atomic_write_bytes(target, to_png_bytes(img))  # private temp file + atomic replace


# ------------------------------------------------------------------ plan


def _endpoint(args, which: str):
    from .config import provider_endpoint
    from .pipeline import Endpoint

    cache = args.cache
    base_url, key_env = provider_endpoint(args.settings, getattr(args, which))
    return Endpoint(base_url=getattr(args, f"{which}_base_url") or base_url,
                    api_key_env=args.api_key_env or key_env,
                    cache_path=None if cache in (None, "off") else cache, cache_mode=args.cache_mode)


def _planners(args, methods: Sequence[str]):
    from .pipeline import GivenWaypoints, Planner, make_llm_stage, make_vlm_stage

    options = dict(heuristic=args.heuristic, diagonal=args.diagonal, decay=args.decay)
    if getattr(args, "out_image", None) or getattr(args, "demo", False):
        options["record_sets"] = True  # the picture shades closed and open cells
    if args.waypoints is not None:
        llm = GivenWaypoints(parse_points(args.waypoints, "--waypoints"))
    elif any(m != "astar" for m in methods):
        llm = make_llm_stage(args.llm, _endpoint(args, "llm"), prompt=args.prompt,
                             include_size=args.include_size)
    else:
        llm = None
    vlm = make_vlm_stage(args.vlm, _endpoint(args, "vlm"), size=args.vlm_size) if "mmp-astar" in methods else None
    planners = {}
    for m in methods:
        alpha = None if m != "mmp-astar" else args.alpha
        planners[m] = Planner(method=m, llm=llm, vlm=vlm, alpha=alpha, snap_radius=args.snap_radius, **options)
    return planners


def _fmt_points(points) -> str:
    return "[" + ", ".join(f"({x}, {y})" for x, y in points) + "]"


def _summary(scene, start, goal, results, primary: str) -> str:
    lines = [f"map: {scene.name} ({scene.width} x {scene.height}, {scene.format}), "
             f"start {start} -> goal {goal}"]
    astar = results.get("astar")
    header = f"{'method':<10} {'found':<5} {'length':>8} {'operations':>10} {'storage':>8} {'guide ops':>9}"
    if astar is not None and len(results) > 1:
        header += f" {'ops vs A*':>9} {'storage vs A*':>13}"
    lines.append(header)
    for name, r in results.items():
        s = r.search
        row = (f"{name:<10} {'yes' if s.found else 'no':<5} {s.length:>8.2f} {s.operations:>10} "
               f"{s.storage:>8} {r.guide_operations:>9}")
        if astar is not None and len(results) > 1:
            a = astar.search
            row += f" {100.0 * s.operations / a.operations:>8.1f}% {100.0 * s.storage / a.storage:>12.1f}%"
        lines.append(row)
    r = results[primary]
    if r.method != "astar":
        lines.append(f"LLM ({r.llm}): {len(r.llm_waypoints)} waypoint(s) {_fmt_points(r.llm_waypoints)}")
    if r.vlm_selected is not None:
        lines.append(f"VLM ({r.vlm}): kept {len(r.vlm_selected)} {_fmt_points(r.vlm_selected)}")
    if r.method != "astar":
        lines.append(f"target list used ({r.method}, alpha {r.alpha:g}): {_fmt_points(r.waypoints)}")
    fallbacks = sorted({f for res in results.values() for f in res.fallbacks})
    lines.append("fallbacks: " + ("; ".join(fallbacks) if fallbacks else "none"))
    for note in r.notes:
        lines.append(f"note: {note}")
    t = r.timings
    lines.append("time: " + ", ".join(f"{k[:-2]} {1000 * v:.1f} ms" for k, v in t.items()))
    return "\n".join(lines)


def cmd_plan(args) -> int:
    if args.demo:
        if args.map is not None:
            raise InputError("--demo and --map are exclusive")
        path = str(demo_scene_path())
        compare = True
    else:
        if args.map is None:
            raise InputError("give --map PATH (or --demo)")
        path = args.map
        compare = args.compare
    scene, start, goal = select_query(path, args.map_index, args.query_index, args.start, args.goal, args.threshold)
    # Bad coordinates are reported before any model stage is built.
    from .pipeline import check_endpoint

    start, goal = check_endpoint(scene, start, "start"), check_endpoint(scene, goal, "goal")
    methods = list(dict.fromkeys(["astar", "llm-astar", "mmp-astar"] if compare else [args.method]))
    if compare and args.method not in methods:
        methods.append(args.method)
    planners = _planners(args, methods)
    results = {m: p.plan(scene, start, goal) for m, p in planners.items()}
    primary = results[args.method]

    out_image = args.out_image
    if out_image is None and args.demo:
        out_image = "mmp-demo.png"
    if out_image:
        from .render import comparison_image, result_image

        if len(results) > 1:
            panels = [(f"{m} ({r.search.operations} ops)", r.search,
                       [p for p in r.llm_waypoints if r.vlm_selected is not None and p not in r.vlm_selected])
                      for m, r in results.items()]
            img = comparison_image(scene, start, goal, panels)
        else:
            dropped = [p for p in primary.llm_waypoints
                       if primary.vlm_selected is not None and p not in primary.vlm_selected]
            img = result_image(scene, start, goal, primary.search, title=args.method, discarded=dropped)
        _write_image(img, out_image)

    if args.json:
        doc = primary.to_dict()
        doc.update(map=scene.name, width=scene.width, height=scene.height, start=list(start), goal=list(goal))
        if len(results) > 1:
            doc["baselines"] = {m: {k: v for k, v in r.to_dict().items() if k != "path"}
                                for m, r in results.items() if m != args.method}
        if out_image:
            doc["image"] = out_image
        print(json.dumps(doc))
    else:
        print(_summary(scene, start, goal, results, args.method))
        if out_image:
            print(f"picture: {out_image}")
    return 0


# ------------------------------------------------------------------ render


def cmd_render(args) -> int:
    from .render import vlm_images

    if args.size < 16 or args.size > 8192:
        raise InputError(f"--size {args.size} must be within 16..8192")
    scene, start, goal = select_query(args.map, args.map_index, args.query_index, args.start, args.goal,
                                      args.threshold)
    waypoints = parse_points(args.waypoints, "--waypoints") if args.waypoints else []
    clean, marked = vlm_images(scene, start, goal, waypoints, size=args.size, ticks=args.ticks)
    kind = args.kind or ("waypoints" if waypoints else "clean")
    _write_image(marked if kind == "waypoints" else clean, args.out)
    print(f"wrote {args.out} ({kind} image, {clean.width} x {clean.height} px)")
    return 0


# ------------------------------------------------------------------ gen, bench


def cmd_gen(args) -> int:
    from .datasets import generate

    summary = generate(args.kind, args.per_level, args.seed, args.out, force=args.force)
    if args.json:
        print(json.dumps(summary))
    else:
        files = summary["files"]
        per_group = ", ".join(f"{g} {n}" for g, n in files.items())
        print(f"wrote {sum(files.values())} query files to {args.out} ({args.kind}, seed {args.seed}): {per_group}")
    return 0


def cmd_bench(args) -> int:
    from . import bench
    from .pipeline import DEFAULT_ALPHA, CoarseLLM, Planner, make_llm_stage, make_vlm_stage

    methods = bench.parse_methods(args.methods, alpha=DEFAULT_ALPHA if args.alpha is None else args.alpha,
                                  sweep=args.alpha_sweep, pareto=args.pareto, decay=args.decay)
    if not any(m.kind == "astar" for m in methods):
        methods.insert(0, bench.Method("astar", "astar"))  # every ratio is against A*
    items = bench.load_dataset(args.dataset)
    if args.limit is not None:
        if args.limit < 1:
            raise InputError("--limit must be >= 1")
        items = items[: args.limit]
    out = bench.prepare_out_dir(args.out, args.force)  # only once the input is known to be good
    kinds = {m.kind for m in methods}
    needs_vlm = bool(kinds & {"mmp-astar", "llm-vlm-only"})
    planner = None
    if kinds - {"astar", "wastar"}:
        if args.cache is None:
            args.cache = str(out / "responses.sqlite") if ":" in (args.llm + args.vlm) else "off"
        llm = make_llm_stage(args.llm, _endpoint(args, "llm"), prompt=args.prompt, include_size=args.include_size)
        vlm = make_vlm_stage(args.vlm, _endpoint(args, "vlm"), size=args.vlm_size) if needs_vlm else None
        # One guidance per coarse-guide waypoint count the methods ask for (wpN).
        planner = {}
        for count in bench.guide_settings(methods):
            stage = llm
            if count is not None:
                if not isinstance(llm, CoarseLLM):
                    raise InputError("methods with /wpN or /wpall set the coarse guide's waypoint count: "
                                     "they need --llm coarse")
                stage = CoarseLLM(llm.guide, max_waypoints=count)
            planner[count] = Planner(method="mmp-astar" if needs_vlm else "llm-astar", llm=stage, vlm=vlm)
    options = dict(heuristic=args.heuristic, diagonal=args.diagonal)
    t0 = time.perf_counter()
    command = "mmp bench " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["bench"] else "mmp bench ..."
    if args.robustness:
        table = bench.robustness(items, [m for m in methods if m.kind in ("astar", "llm-astar", "mmp-astar")],
                                 workers=args.workers, search_options=options)
        (out / "robustness.json").write_text(json.dumps(table, indent=1))
        (out / "robustness.md").write_text(bench.robustness_markdown(table, command=command,
                                                                     machine=bench.machine_note()))
        print(f"{len(items)} queries, {len(table)} rows in {time.perf_counter() - t0:.1f} s -> {out / 'robustness.md'}")
        return 0
    rows = bench.run(items, methods, planner, workers=args.workers, search_options=options)
    written = bench.write_outputs(rows, out, title=f"Benchmark: {args.dataset}", command=command)
    overall = {m: s["overall"] for m, s in written["summary"].items()}
    print(f"{len(items)} queries x {len(methods)} methods in {time.perf_counter() - t0:.1f} s -> {out}")
    print(f"{'method':<16} {'ops %':>7} {'ops+guide %':>11} {'storage %':>9} {'length %':>8} {'valid %':>7} {'fail':>5}")
    for m, s in overall.items():
        print(f"{m:<16} {bench._pct(s['ops_geo']):>7} {bench._pct(s['ops_total_geo']):>11} "
              f"{bench._pct(s['storage_geo']):>9} {bench._pct(s['length_geo']):>8} {s['valid_ratio']:>7.1f} "
              f"{s['failures']:>5}")
    return 0


# ------------------------------------------------------------------ parser


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_query_flags(p) -> None:
    p.add_argument("--map", help="map file: LLM-A*/MMP-A* .json, MovingAI .map/.scen, .png/.pgm, ROS .yaml")
    p.add_argument("--map-index", type=_index, help="map inside an environment list (default 0)")
    p.add_argument("--query-index", type=_index, help="query in the file (counts across maps unless --map-index)")
    p.add_argument("--start", help="X,Y (overrides the file's query)")
    p.add_argument("--goal", help="X,Y (overrides the file's query)")
    p.add_argument("--threshold", type=int, default=128,
                   help="images: pixels darker than this gray level (1..255) are blocked")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mmp", description="MMP-A*: LLM/VLM-guided A* path planning")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("--config", help="TOML settings file (default $MMP_CONFIG or ~/.config/mmp/config.toml)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan one query")
    p.add_argument("--demo", action="store_true", help="plan the bundled demo scene (offline, no key)")
    _add_query_flags(p)
    p.add_argument("--method", choices=["astar", "llm-astar", "mmp-astar"], default="mmp-astar")
    p.add_argument("--compare", action="store_true", help="also run the other methods (implied by --demo)")
    p.add_argument("--alpha", type=float, default=None, help="decay factor in (0, 1] for mmp-astar (default 0.9)")
    p.add_argument("--decay", choices=["per-switch", "normalised", "progress"], default=None,
                   help="how alpha decays as waypoints are reached (default normalised, alpha^(k/n); "
                        "per-switch is the paper's alpha^k)")
    p.add_argument("--llm", help="coarse (default) | none | oracle:KIND:RATE | PROVIDER:MODEL | replay:PROVIDER:MODEL")
    p.add_argument("--vlm", help="clearance (default) | none | PROVIDER:MODEL | replay:PROVIDER:MODEL")
    p.add_argument("--waypoints", help='"X,Y;X,Y": use these waypoints instead of an LLM')
    p.add_argument("--prompt", choices=["standard", "cot", "repe"], help="LLM prompt variant (default standard)")
    p.add_argument("--include-size", action="store_true", help="state the map size in the LLM prompt")
    p.add_argument("--llm-base-url")
    p.add_argument("--vlm-base-url")
    p.add_argument("--api-key-env", help="environment variable holding the API key")
    p.add_argument("--cache", help="response cache file, or off (default off)")
    p.add_argument("--cache-mode", choices=["rw", "replay"], default="rw")
    p.add_argument("--vlm-size", type=int, default=768, help="VLM image long side in px")
    p.add_argument("--snap-radius", type=int, default=0, help="snap blocked waypoints to free cells within R")
    p.add_argument("--heuristic", choices=["euclidean", "octile", "manhattan"], default="euclidean")
    p.add_argument("--diagonal", choices=["always", "no-corner-cut", "never"], default="always")
    p.add_argument("--out-image", help="write a picture (.png)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("render", help="draw what the VLM sees")
    _add_query_flags(p)
    p.add_argument("--waypoints", help='"X,Y;X,Y" candidate waypoints (numbered stars)')
    p.add_argument("--kind", choices=["clean", "waypoints"], help="which of the two VLM images")
    p.add_argument("--out", required=True, help="output .png")
    p.add_argument("--size", type=int, default=768, help="long side in px")
    p.add_argument("--ticks", action="store_true", help="coordinate ticks and a light grid")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("gen", help="generate a dataset of query files")
    p.add_argument("--kind", choices=["complexity", "scale", "irregular"], required=True)
    p.add_argument("--per-level", type=int, required=True, help="queries per level")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--out", required=True, help="output folder (must be empty unless --force)")
    p.add_argument("--force", action="store_true")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_gen)

    p = sub.add_parser("bench", help="run methods on a dataset and report the paper's metrics")
    p.add_argument("--dataset", required=True, help="folder of query files, LLM-A* .json list, or MovingAI .scen")
    p.add_argument("--methods", default="astar,llm-astar,mmp-astar",
                   help="comma list: astar, llm-astar, mmp-astar[@A][/SCHEDULE][/wpN|/wpall], wastar:W, "
                        "llm-only, llm-vlm-only; A:B:C sweeps alpha or W")
    p.add_argument("--alpha", type=float, default=None, help="mmp-astar decay factor (default 0.9)")
    p.add_argument("--alpha-sweep", action="store_true", help="mmp-astar at alpha 0.1 ... 0.9 and 1.0")
    p.add_argument("--decay", choices=["per-switch", "normalised", "progress"], default=None,
                   help="decay schedule of mmp-astar rows that name none (default normalised; "
                        "mmp-astar@A/SCHEDULE names one)")
    p.add_argument("--pareto", action="store_true",
                   help="add the Pareto preset: weighted A* over w, mmp-astar over alpha, schedule and waypoint count")
    p.add_argument("--llm", help="as for plan (default coarse)")
    p.add_argument("--vlm", help="as for plan (default clearance)")
    p.add_argument("--prompt", choices=["standard", "cot", "repe"], help="LLM prompt variant (default standard)")
    p.add_argument("--include-size", action="store_true")
    p.add_argument("--llm-base-url")
    p.add_argument("--vlm-base-url")
    p.add_argument("--api-key-env")
    p.add_argument("--cache", default=None, help="response cache (default OUT/responses.sqlite for model providers)")
    p.add_argument("--cache-mode", choices=["rw", "replay"], default="rw")
    p.add_argument("--vlm-size", type=int, default=768)
    p.add_argument("--heuristic", choices=["euclidean", "octile", "manhattan"], default="euclidean")
    p.add_argument("--diagonal", choices=["always", "no-corner-cut", "never"], default="always")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--limit", type=int, help="only the first N queries")
    p.add_argument("--out", required=True, help="output folder for report.md, results.csv, plots")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out")
    p.add_argument("--robustness", action="store_true",
                   help="synthetic waypoint oracles with growing error (displaced, deadend, shuffled) in the LLM slot")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from . import config

        args.settings = config.load(args.config if args.config else config.default_path())
        config.resolve(args, args.settings)
        return args.func(args)
    except InputError as exc:
        print(f"mmp: error: {exc}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 2
    except MMPError as exc:
        print(f"mmp: error: {exc}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 1
    except KeyboardInterrupt:
        print("mmp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:  # a bug: still one line unless --debug
        print(f"mmp: internal error: {exc.__class__.__name__}: {exc} (rerun with --debug)", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 1


if __name__ == "__main__":
    sys.exit(main())
