"""The benchmark: run methods on a dataset and report the paper's metrics
(Sec. 4.2; SPEC section 10).

Per query, A* is the reference: ratio = method / A* x 100 for operations and
storage; relative path length = method length / A* length x 100 over queries
where both found a valid path; valid path ratio = share of queries with a
collision-free path. Reported per group and overall as the geometric mean of
per-query ratios (the paper's text) and as the arithmetic mean of group means
(the authors' code). Failures are counted and shown, never dropped silently.
This module is the one place where those numbers are computed.

Methods: ``astar``, ``llm-astar`` (alpha 1), ``mmp-astar`` (decaying alpha;
``mmp-astar@0.5`` fixes alpha, ``mmp-astar@0.7/progress`` the decay schedule,
``mmp-astar@0.7/normalised/wp4`` also the coarse guide's waypoint count: wpN
or wpall), ``wastar:W`` (weighted A*, no model); a value list sweeps
(``wastar:1.1:1.5:2``, ``mmp-astar@0.5:0.7/progress``; ``--pareto`` is
``PARETO_METHODS``),
``llm-only`` / ``llm-vlm-only`` (the straight polyline start -> waypoints ->
goal, no search: the paper's Table 2 baselines). One LLM call and one VLM
call per query serve every method, so methods see the same waypoints.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

from . import _core
from .errors import InputError
from .maps import Scene, load_maps
from .pipeline import DEFAULT_DECAY
from .search import DIAGONALS

Point = Tuple[int, int]

CSV_COLUMNS = ["qid", "group", "query", "map", "method", "alpha", "decay", "compat", "found", "valid", "length",
               "operations", "storage", "expansions", "guide_operations", "guide_build_operations", "waypoints",
               "search_ms", "model_ms", "fallbacks", "error", "reason"]
POLYLINE_METHODS = ("llm-only", "llm-vlm-only")
METHOD_NAMES = "astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, llm-only, llm-vlm-only"
ALPHA_SWEEP = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
DECAYS = ("per-switch", "normalised", "progress")
ALL_WAYPOINTS = 1_000_000  # "wpall": every turning point the coarse guide finds (its default)
# The Pareto benchmark (--pareto): weighted A* over w, MMP-A* over alpha, decay
# schedule and the coarse guide's waypoint count, LLM-A*, A*.
PARETO_METHODS = ("astar,llm-astar,llm-astar/wp1,wastar:1.1:1.2:1.3:1.4:1.5:1.55:1.6:1.65:1.7:1.8:2:3,"
                  "mmp-astar,mmp-astar@0.5:0.7:1/normalised,mmp-astar@0.5:0.7:0.9/progress,"
                  "mmp-astar@0.5:0.7:0.9/per-switch,mmp-astar@0.9/normalised/wp1,mmp-astar@0.9/normalised/wp2,"
                  "mmp-astar@0.9/normalised/wp4,mmp-astar@0.9/per-switch/wp1,mmp-astar@0.9/per-switch/wp2,"
                  "mmp-astar@0.9/per-switch/wp4")


# ------------------------------------------------------------------ dataset


@dataclass
class Item:
    """One query of a dataset. ``problem`` is (reason, message) when the query
    cannot be planned (its file is unreadable or malformed, its start or goal
    is blocked or outside the map): it becomes an error row, not a search."""

    group: str
    name: str
    scene: Optional[Scene]
    start: Optional[Point]
    goal: Optional[Point]
    qid: str = ""                       # unique in the dataset; what --resume matches
    index: int = 0                      # position in the dataset (report order)
    map_id: str = ""                    # the queries of one map share its guide's one-off build
    problem: Optional[Tuple[str, str]] = None


def _natural_key(text: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


# Files a dataset folder may hold that are not queries: gen's manifest and
# the files a benchmark writes into its --out (which may sit inside a dataset).
NOT_QUERIES = {"manifest.json", "run.json", "summary.json", "robustness.json"}


def _query_files(root: Path) -> List[Path]:
    """The .json query files under a folder: hidden files and folders, and
    benchmark output folders (they hold a run.json) left out."""
    files = []
    for p in root.rglob("*.json"):
        rel = p.relative_to(root)
        if p.is_dir():  # a folder named x.json: its files are found on their own
            continue
        if any(part.startswith(".") for part in rel.parts) or p.name in NOT_QUERIES:
            continue
        if any((root.joinpath(*rel.parts[:i]) / "run.json").is_file() for i in range(1, len(rel.parts))):
            continue
        files.append(p)
    return sorted(files, key=lambda p: _natural_key(str(p.relative_to(root))))


def endpoint_problem(scene: Scene, p: Point, what: str) -> Optional[Tuple[str, str]]:
    """(reason, message) when a start or goal cannot be planned from, else None."""
    x, y = p
    if not (0 <= x < scene.width and 0 <= y < scene.height):
        return (f"{what} outside the map", f"{what} ({x}, {y}) is outside the {scene.width} x {scene.height} map")
    if scene.occupancy[y, x]:
        return (f"{what} blocked", f"{what} ({x}, {y}) is on a blocked cell")
    return None


def _file_items(f: Path, rel: Path, root_name: str, compat: Optional[str]) -> List[Item]:
    """The Items of one query file of a folder: its queries, or one Item with
    the problem when it cannot be read or holds none. Query ids: the file's
    path without .json for one query, PATH#N for each query of a list."""
    group = rel.parts[0] if len(rel.parts) > 1 else root_name
    base = rel.with_suffix("").as_posix()
    try:
        scenes = load_maps(str(f), compat=compat)
    except InputError as exc:
        unreadable = "cannot read" in str(exc)
        return [Item(group, f.stem, None, None, None, qid=base, problem=(
            "unreadable file" if unreadable else "malformed file", str(exc)))]
    queries = [(si, scene, q) for si, scene in enumerate(scenes) for q in scene.queries]
    if not queries:
        return [Item(group, f.stem, None, None, None, qid=base,
                     problem=("malformed file", f"{rel.as_posix()}: holds no query"))]
    items = []
    for qi, (si, scene, q) in enumerate(queries):
        one = len(queries) == 1
        map_id = base if len(scenes) == 1 else f"{base}@{si}"
        items.append(Item(group, f.stem if one else f"{f.stem}_q{qi}", scene, q.start, q.goal,
                          qid=base if one else f"{base}#{qi}", map_id=map_id))
    return items


def load_dataset(path: str, compat: Optional[str] = None) -> List[Item]:
    """Queries of a dataset: a folder of query files (groups = sub-folders),
    an LLM-A* environment list, or a MovingAI .scen (``compat``: as for
    ``maps.load_maps``). In a folder, a file that cannot be read is one Item
    with a problem; so is every query whose start or goal is blocked or
    outside the map."""
    root = Path(path)
    items: List[Item] = []
    if root.is_dir():
        files = _query_files(root)
        if not files:
            raise InputError(f"{path}: no .json query files in this folder")
        owner: Dict[str, str] = {}  # qid -> the file that gave it
        for f in files:
            rel = f.relative_to(root)
            found = _file_items(f, rel, root.name, compat)
            for it in found:
                # results.jsonl and --resume know a query by its id alone: g/a.json's
                # second query (g/a#1) and a file g/a#1.json would be counted as one
                # query and a resumed run would skip the one that never ran.
                other = owner.setdefault(it.qid, rel.as_posix())
                if other != rel.as_posix():
                    raise InputError(f"{path}: {other} and {rel.as_posix()} both give query id {it.qid!r}; "
                                     "rename one of the files")
            items.extend(found)
    else:
        if not root.exists():
            raise InputError(f"{path}: no such file or folder")
        scenes = load_maps(str(root), compat=compat)
        for si, scene in enumerate(scenes):
            for qi, q in enumerate(scene.queries):
                name = f"map{si}_q{qi}" if len(scenes) > 1 else f"q{qi}"
                items.append(Item(root.stem, name, scene, q.start, q.goal, qid=name, map_id=f"map{si}"))
    if not any(it.scene is not None for it in items):
        raise InputError(f"{path}: the dataset holds no query that can be read")
    for i, it in enumerate(items):
        it.index = i
        if it.problem is None:
            it.problem = endpoint_problem(it.scene, it.start, "start") or endpoint_problem(it.scene, it.goal, "goal")
    return items


# ------------------------------------------------------------------ methods


@dataclass(frozen=True)
class Method:
    name: str           # as reported
    kind: str           # astar | llm-astar | mmp-astar | wastar | llm-only | llm-vlm-only
    alpha: float = 1.0
    weight: float = 1.0
    decay: str = DEFAULT_DECAY             # mmp-astar's decay schedule
    guide_waypoints: Optional[int] = None  # coarse guide's waypoint count; None = its default


def _sweep_values(raw: str, text: str, what: str) -> List[float]:
    try:
        values = [float(v) for v in text.split(":")]
    except ValueError:
        raise InputError(f"method {raw!r}: {what} must be numbers (a sweep: A:B:C)") from None
    # inf (or 1e309, which float() reads as inf) and nan would pass the parser
    # and then fail every row; refuse them here, for a weight and an alpha alike.
    for v in values:
        if not math.isfinite(v):
            raise InputError(f"method {raw!r}: {what} {v!r} is not a finite number")
    return values


def number_name(v: float) -> str:
    """``v`` in a method name: the shortest text that reads back as the same
    float (repr), so two different values never share a name (``{:g}`` gave
    0.1 and 0.10000001 both "0.1"); a whole number without ".0", as before."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _waypoint_count(mod: str) -> Optional[int]:
    """``wpN`` (N >= 1) or ``wpall`` as the coarse guide's waypoint count, else None."""
    if mod == "wpall":
        return ALL_WAYPOINTS
    if mod.startswith("wp") and mod[2:].isdigit() and int(mod[2:]) >= 1:
        return int(mod[2:])
    return None


def _mmp_methods(raw: str, alpha: float, decay: str, sweep: bool = False) -> List[Method]:
    """``mmp-astar[@A[:A2..]][/DECAY][/wpN|/wpall]``; ``decay`` where no DECAY
    is named; ``sweep``: ALPHA_SWEEP where no alpha is named."""
    head, *mods = raw.split("/")
    base, at, alpha_text = head.partition("@")
    if base != "mmp-astar":
        raise InputError(f"unknown method {raw!r}")
    if at:
        alphas = _sweep_values(raw, alpha_text, "alpha")
    else:
        alphas = list(ALPHA_SWEEP) if sweep else [alpha]
    if decay not in DECAYS:
        raise InputError(f"decay schedule {decay!r} is not one of {', '.join(DECAYS)}")
    wps = None
    if decay != DEFAULT_DECAY and not any(m in DECAYS or m == "normalized" for m in mods):
        mods.insert(0, decay)  # the name says which schedule ran
    named_decay = named_count = None
    for mod in mods:
        count = _waypoint_count(mod)
        if mod in DECAYS or mod == "normalized":
            # Two schedules (or two counts) used to mean "the last one": a typo
            # ran a method other than the one its name also lists.
            if named_decay is not None:
                raise InputError(f"method {raw!r}: two decay schedules ({named_decay!r}, {mod!r}); name one")
            named_decay = mod
            decay = "normalised" if mod == "normalized" else mod
        elif count is not None:
            if named_count is not None:
                raise InputError(f"method {raw!r}: two waypoint counts ({named_count!r}, {mod!r}); name one")
            named_count = mod
            wps = count
        else:
            raise InputError(f"method {raw!r}: {mod!r} is neither a decay schedule ({', '.join(DECAYS)}) "
                             "nor a waypoint count (wpN, wpall)")
    out = []
    for a in alphas:
        if not 0 < a <= 1:
            raise InputError(f"method {raw!r}: alpha {number_name(a)} is outside (0, 1]")
        plain = not at and not mods and not sweep
        name = "mmp-astar" if plain else "/".join([f"mmp-astar@{number_name(a)}", *mods])
        out.append(Method(name, "mmp-astar", a, decay=decay, guide_waypoints=wps))
    return out


def parse_methods(text: str, *, alpha: float, sweep: bool, pareto: bool = False,
                  decay: Optional[str] = None) -> List[Method]:
    decay = DEFAULT_DECAY if decay is None else decay
    if pareto:
        text = ",".join(t for t in (PARETO_METHODS, text) if t)
    methods: List[Method] = []
    for raw in [m.strip() for m in text.split(",") if m.strip()]:
        if raw == "astar":
            methods.append(Method("astar", "astar"))
        elif raw == "llm-astar":
            methods.append(Method("llm-astar", "llm-astar"))
        elif raw.startswith("llm-astar/"):
            counts = [_waypoint_count(mod) for mod in raw.split("/")[1:]]
            if len(counts) != 1 or counts[0] is None:
                raise InputError(f"method {raw!r}: llm-astar takes one waypoint count (llm-astar/wpN, "
                                 "llm-astar/wpall) and no decay schedule (it is alpha 1)")
            methods.append(Method(raw, "llm-astar", guide_waypoints=counts[0]))
        elif raw == "mmp-astar" and sweep:
            methods.extend(Method(f"mmp-astar@{number_name(a)}", "mmp-astar", a, decay=decay) for a in ALPHA_SWEEP)
        elif raw.startswith("mmp-astar"):
            # --alpha-sweep sweeps every mmp-astar name that names no alpha
            # (mmp-astar/wp2 too), as --alpha is the alpha of those names.
            methods.extend(_mmp_methods(raw, alpha, decay, sweep=sweep))
        elif raw.startswith("wastar"):
            head, colon, weights = raw.partition(":")
            if head != "wastar":  # "wastarXYZ:2" is not wastar:2
                raise InputError(f"unknown method {raw!r} ({METHOD_NAMES})")
            if not colon:
                raise InputError(f"method {raw!r}: use wastar:W with a number W >= 1")
            for w in _sweep_values(raw, weights, "the weight"):
                if not w >= 1:
                    raise InputError(f"method {raw!r}: the weight must be >= 1")
                methods.append(Method(f"wastar:{number_name(w)}", "wastar", 1.0, w))
        elif raw in POLYLINE_METHODS:
            methods.append(Method(raw, raw))
        else:
            raise InputError(f"unknown method {raw!r} ({METHOD_NAMES})")
    if not methods:
        raise InputError("--methods lists no method")
    methods = list(dict.fromkeys(methods))
    refuse_name_clashes(methods)
    return methods


def refuse_name_clashes(methods: Sequence[Method]) -> None:
    """Rows are grouped by method name in the summary: two different methods
    under one name would be merged into one line, so that is refused."""
    seen: Dict[str, Method] = {}
    for m in methods:
        other = seen.setdefault(m.name, m)
        if other != m:
            raise InputError(f"two different methods are both named {m.name!r}; drop one of them")


def guide_settings(methods: Sequence[Method]) -> List[Optional[int]]:
    """The distinct coarse-guide waypoint counts the methods need (None = the
    guide's default): one guidance per count and query."""
    return list(dict.fromkeys(m.guide_waypoints for m in methods if m.kind not in ("astar", "wastar")))


def path_valid(scene, path: Sequence[Point], diagonal: str = "always",
               start: Optional[Point] = None, goal: Optional[Point] = None) -> bool:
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


def polyline(scene: Scene, points: Sequence[Point]) -> Tuple[bool, float]:
    """(valid, length) of the straight polyline through the points."""
    length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))
    valid = all(_core.segment_free(scene.grid, a, b) for a, b in zip(points, points[1:]))
    return valid, length


# ------------------------------------------------------------------ running


def run_item(item: Item, methods: Sequence[Method], planner, search_options: dict) -> List[dict]:
    """Every method on one query; one guidance (LLM + VLM) shared by all
    methods of one guide setting. ``planner``: a Planner, or a dict
    {guide_waypoints: Planner} (see ``guide_settings``)."""
    rows: List[dict] = []
    planners = planner if isinstance(planner, dict) else {None: planner}
    guidances = {}
    for key in guide_settings(methods):
        guidances[key] = planners[key].guide(item.scene, item.start, item.goal)
    for m in methods:
        guidance = None if m.kind in ("astar", "wastar") else guidances[m.guide_waypoints]
        row = {"group": item.group, "query": item.name, "map": item.map_id, "method": m.name, "alpha": m.alpha,
               "compat": search_options.get("compat") or "off",
               "decay": m.decay if m.kind == "mmp-astar" else ""}
        if guidance is None:  # A*, weighted A*: no model stage, no guide work
            row.update(guide_operations=0, guide_build_operations=0, model_ms=0.0, fallbacks="")
        else:
            # What the stages cost and said; LLM-A* never sees the VLM.
            llm_only = m.kind == "llm-astar"
            llm_s, vlm_s = guidance.timings.get("llm_s", 0.0), guidance.timings.get("vlm_s", 0.0)
            row.update(guide_operations=guidance.guide_operations,
                       guide_build_operations=guidance.guide_build_operations,
                       model_ms=1000.0 * (llm_s if llm_only else llm_s + vlm_s),
                       fallbacks="; ".join(f for f in guidance.fallbacks if not (llm_only and f.startswith("vlm"))))
        if m.kind in POLYLINE_METHODS:
            # Without a VLM, search_waypoints are the LLM's (the VLM slot kept all).
            pts = guidance.llm_waypoints if m.kind == "llm-only" else guidance.search_waypoints
            valid, length = polyline(item.scene, [item.start, *pts, item.goal])
            row.update(found=valid, valid=valid, length=length, operations="", storage="", expansions="",
                       waypoints=len(pts), search_ms=0.0)
            rows.append(row)
            continue
        waypoints: List[Point] = []
        options = dict(search_options)
        if m.kind == "llm-astar":
            waypoints = guidance.llm_waypoints
        elif m.kind == "mmp-astar":
            waypoints = guidance.search_waypoints
            options["decay"] = m.decay
        elif m.kind == "wastar":
            options["weight"] = m.weight
        if m.kind in ("astar", "wastar"):
            options.pop("compat", None)  # compat changes LLM-A* / MMP-A* only; A* is A*
        r = _core.search_grid(item.scene.grid, item.start, item.goal, list(waypoints), alpha=m.alpha, **options)
        # The benchmark's own check of the answer, independent of the search.
        valid = r.found and path_valid(item.scene, r.path, options.get("diagonal", "always"), item.start, item.goal)
        row.update(found=r.found, valid=valid, length=r.length if r.found else "", operations=r.operations,
                   storage=r.storage, expansions=r.expansions, waypoints=len(r.waypoints) - 2,
                   search_ms=1000.0 * r.wall_time_s)
        rows.append(row)
    return rows


# ------------------------------------------------------------------ metrics


def geometric_mean(values: Iterable[float]) -> Optional[float]:
    vals = [v for v in values]
    if not vals:
        return None
    if any(v <= 0 for v in vals):
        raise ValueError("geometric mean needs positive values")
    return math.exp(sum(math.log(v) for v in vals) / len(vals))


def arithmetic_mean(values: Iterable[float]) -> Optional[float]:
    vals = list(values)
    return sum(vals) / len(vals) if vals else None


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def per_query_ratios(rows: Sequence[dict]) -> Dict[str, Dict[Tuple[str, str], dict]]:
    """method -> (group, query) -> {ops, storage, length, valid, failed} with the
    ratios against A* on the same query (None where undefined)."""
    def key_of(r):
        return (r["group"], r.get("qid") or r["query"])

    astar = {key_of(r): r for r in rows if r["method"] == "astar"}
    # Queries of this run on each map, per method: what a guide's one-off map
    # build is shared by in this run (ops_all).
    per_map: Dict[tuple, int] = {}
    for r in rows:
        m = (r["method"], r.get("map") or key_of(r))
        per_map[m] = per_map.get(m, 0) + 1
    out: Dict[str, Dict[Tuple[str, str], dict]] = {}
    for r in rows:
        key = key_of(r)
        base = astar.get(key)
        entry = {"valid": bool(r["valid"]), "failed": not r["valid"], "ops": None, "ops_total": None,
                 "ops_all": None, "build": None, "storage": None, "length": None, "search_ms": r["search_ms"],
                 "model_ms": r["model_ms"]}
        if base is not None:
            if _is_num(r["operations"]) and base["operations"]:
                entry["ops"] = 100.0 * r["operations"] / base["operations"]
                entry["ops_total"] = 100.0 * (r["operations"] + r["guide_operations"]) / base["operations"]
                # The map's one-off guide build, against one A* search on it (paid once per map).
                build = r.get("guide_build_operations") or 0
                entry["build"] = 100.0 * build / base["operations"]
                # Everything this run spent on the query: the build shared by its queries on the map.
                shared = build / per_map[(r["method"], r.get("map") or key)]
                entry["ops_all"] = 100.0 * (r["operations"] + r["guide_operations"] + shared) / base["operations"]
            if _is_num(r["storage"]) and base["storage"]:
                entry["storage"] = 100.0 * r["storage"] / base["storage"]
            if r["valid"] and base["valid"] and _is_num(r["length"]) and base["length"]:
                entry["length"] = 100.0 * r["length"] / base["length"]
            elif r["valid"] and base["valid"] and base["length"] == 0 and r["length"] == 0:
                entry["length"] = 100.0
        out.setdefault(r["method"], {})[key] = entry
    return out


def summarize(rows: Sequence[dict]) -> dict:
    """{method: {group: stats, "overall": stats}} with both kinds of means."""
    ratios = per_query_ratios(rows)
    groups = list(dict.fromkeys(r["group"] for r in rows))
    summary: dict = {}
    for method, per_query in ratios.items():
        by_group: dict = {}
        for g in groups:
            entries = [e for (gg, _), e in per_query.items() if gg == g]
            if entries:
                by_group[g] = _stats(entries)
        overall = _stats(list(per_query.values()))
        # The authors' code: arithmetic mean over groups of arithmetic group means.
        for metric in ("ops", "storage", "length"):
            means = [s[f"{metric}_mean"] for s in by_group.values() if s[f"{metric}_mean"] is not None]
            overall[f"{metric}_mean_of_groups"] = arithmetic_mean(means)
        by_group["overall"] = overall
        summary[method] = by_group
    return summary


def _stats(entries: Sequence[dict]) -> dict:
    out = {"queries": len(entries), "failures": sum(e["failed"] for e in entries),
           "valid_ratio": 100.0 * sum(e["valid"] for e in entries) / len(entries)}
    for metric in ("ops", "ops_total", "ops_all", "storage", "length", "build"):
        vals = [e[metric] for e in entries if e.get(metric) is not None]
        out[f"{metric}_geo"] = geometric_mean(vals) if vals and all(v > 0 for v in vals) else None
        out[f"{metric}_mean"] = arithmetic_mean(vals)
        out[f"{metric}_n"] = len(vals)
    out["search_ms"] = arithmetic_mean(e["search_ms"] for e in entries)
    out["model_ms"] = arithmetic_mean(e["model_ms"] for e in entries)
    return out


# ------------------------------------------------------------------ report


def _pct(v: Optional[float]) -> str:
    return "n/a" if v is None else f"{v:.1f}"


def report_markdown(summary: dict, *, title: str, command: str, machine: str, compat: str = "off") -> str:
    methods = list(summary)
    groups = [g for g in next(iter(summary.values())) if g != "overall"] if summary else []
    lines = [f"# {title}", "", f"Command: `{command}`", "", f"Machine: {machine}", "",
             f"Compat mode: {compat} (SPEC section 5; off = our one cell model)", "",
             "Ratios are method / A* x 100 per query (lower is better for operations and storage); "
             "`geo` is the geometric mean of per-query ratios (the paper's text), `mean of groups` the "
             "arithmetic mean of group means (the authors' code). `ops + guide` adds the per-query search work "
             "of offline guide providers (`coarse`); `guide build per map` is the one-off work of building "
             "the guide's map abstraction (reused by every query on that map), as % of one A* search on "
             "the map (column `guide_build_operations` of results.csv); `all work` adds to ops + guide that build "
             "shared by this run's queries on the map (what this run really spent per query). "
             "Relative path length counts queries where both A* and "
             "the method found a valid path. Polyline baselines do no search: their operation and "
             "storage ratios are n/a.", "",
             "## Overall", "",
             "| method | operation ratio (geo) | ops + guide (geo) | guide build per map (mean) | all work (geo) "
             "| storage ratio (geo) | relative path length (geo) "
             "| valid path ratio | failures | operation ratio (mean of groups) | storage ratio (mean of groups) "
             "| search ms | model ms |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in methods:
        s = summary[m]["overall"]
        build = s.get("build_mean")
        lines.append(f"| {m} | {_pct(s['ops_geo'])} | {_pct(s['ops_total_geo'])} | "
                     f"{'-' if not build else _pct(build)} | {_pct(s.get('ops_all_geo'))} | {_pct(s['storage_geo'])} | "
                     f"{_pct(s['length_geo'])} | {s['valid_ratio']:.1f} | {s['failures']}/{s['queries']} | "
                     f"{_pct(s['ops_mean_of_groups'])} | {_pct(s['storage_mean_of_groups'])} | "
                     f"{s['search_ms']:.2f} | {s['model_ms']:.1f} |")
    for metric, label in (("ops_geo", "Operation ratio (geo)"), ("storage_geo", "Storage ratio (geo)"),
                          ("length_geo", "Relative path length (geo)"), ("valid_ratio", "Valid path ratio")):
        lines += ["", f"## {label} by group", "", "| method | " + " | ".join(groups) + " |",
                  "|---|" + "---|" * len(groups)]
        for m in methods:
            cells = [_pct(summary[m][g][metric]) if g in summary[m] else "n/a" for g in groups]
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    from .pareto import markdown as pareto_markdown

    lines += ["", pareto_markdown(summary).rstrip("\n")]
    return "\n".join(lines) + "\n"


def write_csv(rows: Sequence[dict], path: Path) -> None:
    import io

    from .files import atomic_write_text

    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else ("" if v is None else v))
                    for k, v in r.items() if k in CSV_COLUMNS})
    atomic_write_text(path, buf.getvalue())


def _save_figure(fig, path: Path) -> None:
    import io

    from .files import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())


def write_plots(summary: dict, out: Path) -> List[str]:
    """Operation/storage ratio by group and the alpha sweep, if matplotlib is installed."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    written = []
    groups = [g for g in next(iter(summary.values())) if g != "overall"]
    for metric, fname in (("ops_geo", "operation_ratio_by_group.png"), ("storage_geo", "storage_ratio_by_group.png")):
        fig, ax = plt.subplots(figsize=(7, 4))
        for m, by in summary.items():
            ys = [by[g][metric] if g in by and by[g][metric] is not None else float("nan") for g in groups]
            ax.plot(groups, ys, marker="o", label=m)
        ax.axhline(100, color="gray", lw=0.8)
        ax.set_ylabel(metric.replace("_geo", " ratio (%) vs A*"))
        ax.legend(fontsize=7)
        fig.tight_layout()
        _save_figure(fig, out / fname)
        plt.close(fig)
        written.append(fname)
    # The sweep is the plain mmp-astar@A rows; mmp-astar@A/wp2 and the like are other series.
    sweep = sorted((float(m.split("@")[1]), by["overall"]) for m, by in summary.items()
                   if m.startswith("mmp-astar@") and "/" not in m)
    if sweep:
        fig, ax = plt.subplots(figsize=(7, 4))
        xs = [a for a, _ in sweep]
        ax.bar(xs, [s["ops_geo"] or 0 for _, s in sweep], width=0.06, label="operation ratio")
        ax2 = ax.twinx()
        ax2.plot(xs, [s["length_geo"] or float("nan") for _, s in sweep], color="C1", marker="o",
                 label="relative path length")
        ax.set_xlabel("alpha")
        ax.set_ylabel("operation ratio (%)")
        ax2.set_ylabel("relative path length (%)")
        fig.tight_layout()
        _save_figure(fig, out / "alpha_sweep.png")
        plt.close(fig)
        written.append("alpha_sweep.png")
    return written


# What `mmp bench` writes into --out (and so all that --force replaces); the
# response cache is kept: its replies were paid for.
BENCH_OUTPUTS = ("results.jsonl", "run.json", "report.md", "results.csv", "summary.json",
                 "operation_ratio_by_group.png", "storage_ratio_by_group.png", "alpha_sweep.png",
                 "pareto_ops.png", "pareto_storage.png", "pareto_all.png",
                 "robustness.json", "robustness.md")


@dataclass
class OutDir:
    """A benchmark's --out folder, locked for this command (results.OutLock)."""

    path: Path
    created: bool      # this command made the folder
    fresh: bool        # it held nothing before this command (made, or empty)
    lock: Any          # results.OutLock; release() when the command ends


def prepare_out_dir(path: str, *, force: bool = False, resume: bool = False) -> OutDir:
    """The --out folder, locked before anything in it is read or changed. A
    folder that holds anything needs --resume (to continue the run in it) or
    --force (to replace this command's own files in it; nothing else there is
    touched). A lock file left by a killed command counts as nothing."""
    from .results import LOCK_FILE, RUN_FILE, OutLock

    if resume and force:
        raise InputError("--resume and --force are exclusive: --resume continues the run in --out, "
                         "--force starts it over")
    out = Path(path).expanduser()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {path}: exists and is not a folder")
    if resume:
        if not out.is_dir():
            raise InputError(f"--resume: {path} holds no run to resume (no such folder)")
        lock = OutLock(out, "bench --resume")
        if not os.path.lexists(out / RUN_FILE):
            lock.release()
            raise InputError(f"--resume: {path} holds no run to resume (no run.json)")
        return OutDir(out, False, False, lock)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {path}: cannot create the folder ({exc.strerror})") from None
    lock = OutLock(out, "bench")
    try:
        others = [p.name for p in out.iterdir() if p.name != LOCK_FILE]
        if others and not force:
            hint = "--resume to continue the run in it, or " if RUN_FILE in others else ""
            raise InputError(f"--out {path}: folder is not empty (use {hint}--force to replace the report files)")
        for name in BENCH_OUTPUTS if others else ():
            try:
                (out / name).unlink()   # a link planted at the name is removed, never followed
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise InputError(f"--out {path}: cannot replace {name} ({exc.strerror})") from None
    except BaseException:
        lock.release()
        raise
    return OutDir(out, created, not others, lock)


def check_apart(out: str, dataset: str) -> None:
    """Refuse an --out inside the dataset (its files would be read as queries
    by later runs, or a group replaced) and a dataset inside --out."""
    o = Path(out).expanduser().resolve()
    d = Path(dataset).expanduser().resolve()
    if o == d or d in o.parents:
        raise InputError(f"--out {out} is inside the dataset {dataset}: choose a folder outside it")
    if o in d.parents:
        raise InputError(f"--dataset {dataset} is inside --out {out}: choose an --out outside the dataset")


def dataset_fingerprint(path: str) -> str:
    """SHA-256 over a dataset's query files (relative path and bytes): a resumed
    run must read the same queries."""
    import hashlib

    root = Path(path)
    h = hashlib.sha256()
    files = _query_files(root) if root.is_dir() else [root]
    for f in files:
        h.update(str(f.relative_to(root) if root.is_dir() else f.name).encode("utf-8", "surrogateescape") + b"\0")
        try:
            h.update(f.read_bytes())
        except OSError:
            h.update(b"<unreadable>")
        h.update(b"\0")
    return h.hexdigest()


def machine_note() -> str:
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}"


def skipped_markdown(error_rows: Sequence[dict], total: int, limit: int = 50) -> str:
    """The report's section on queries that gave no result: a count per reason, then each one."""
    if not error_rows:
        return ""
    counts: Dict[str, int] = {}
    for r in error_rows:
        counts[r["reason"]] = counts.get(r["reason"], 0) + 1
    lines = ["", "## Skipped queries", "",
             f"{len(error_rows)} of {total} queries gave no result and are left out of every table above.", "",
             "| reason | queries |", "|---|---|"]
    lines += [f"| {reason} | {n} |" for reason, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]
    lines += ["", "| query | reason | error |", "|---|---|---|"]
    for r in error_rows[:limit]:
        lines.append(f"| {r['qid']} | {r['reason']} | {str(r['error']).replace('|', '/')} |")
    if len(error_rows) > limit:
        lines.append(f"| ... | | {len(error_rows) - limit} more in results.jsonl |")
    return "\n".join(lines) + "\n"


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def write_outputs(rows: List[dict], out: Path, *, title: str, command: str, note: str = "") -> dict:
    """report.md, results.csv, summary.json and the plots, all from the rows of
    the results stream (``error`` rows are the skipped queries)."""
    from .files import atomic_write_text

    results = [r for r in rows if not r.get("error")]
    errors = [r for r in rows if r.get("error")]
    summary = summarize(results) if results else {}
    write_csv(rows, out / "results.csv")
    # Strict JSON: a value no row can make finite is null, never a bare NaN.
    atomic_write_text(out / "summary.json", json.dumps(_finite(summary), indent=1, sort_keys=True, allow_nan=False))
    queries = len({r["qid"] for r in rows}) if rows and "qid" in rows[0] else len(rows)
    compat = ", ".join(sorted({r.get("compat") or "off" for r in results})) or "off"
    md = report_markdown(summary, title=title, command=command, machine=machine_note(), compat=compat)
    if note:
        md = md.replace("\n\nMachine:", f"\n\n{note}\n\nMachine:", 1)
    atomic_write_text(out / "report.md", md + skipped_markdown(errors, queries))
    plots = []
    if summary:
        from .pareto import write_plots as pareto_plots

        plots = write_plots(summary, out) + pareto_plots(summary, out)
    return {"summary": summary, "plots": plots}


# ------------------------------------------------------------------ robustness (Proposition 3)

def robustness_markdown(table: Sequence[dict], *, command: str, machine: str) -> str:
    lines = ["# Robustness to waypoint errors (Proposition 3)", "", f"Command: `{command}`", "",
             f"Machine: {machine}", "",
             "Oracle waypoints are the corners of a taut optimal path, each corrupted with probability "
             "`rate` (see `python/mmp_astar/oracles.py`). Ratios vs A* x 100, geometric means over queries.",
             "", "| error | rate | method | operation ratio | storage ratio | relative path length | valid |",
             "|---|---|---|---|---|---|---|"]
    for t in table:
        if t["method"] == "astar":
            continue
        lines.append(f"| {t['kind']} | {t['rate']:g} | {t['method']} | {_pct(t['ops_geo'])} | "
                     f"{_pct(t['storage_geo'])} | {_pct(t['length_geo'])} | {t['valid_ratio']:.1f} |")
    return "\n".join(lines) + "\n"
