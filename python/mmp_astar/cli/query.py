"""What `mmp plan` and `mmp render` share: points as the command line writes
them (cells, or metres with ``--frame world``), the query the flags name, and
the picture written (docs/design.md section 9)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from ..errors import InputError
from .parser import one_line

Point = Tuple[int, int]


def parse_point(text: str, what: str) -> Point:
    """``X,Y`` as on the command line (the same parser as ``mmp_plan``)."""
    from ..maps import parse_point as core_parse_point

    return core_parse_point(text, what)


def parse_points(text: str, what: str) -> List[Point]:
    """``X,Y;X,Y;...`` (the same parser as ``mmp_plan``)."""
    from ..maps import parse_points as core_parse_points

    return core_parse_points(text, what)


def parse_world_point(text: str, what: str) -> Tuple[float, float]:
    """``X,Y`` in metres (``--frame world``): two finite numbers (the same
    parser as ``mmp_plan``)."""
    from ..maps import parse_world_point as core_parse_world_point

    return core_parse_world_point(text, what)


def frame_check(scene, path: str) -> None:
    if scene.frame is None:
        raise InputError(
            f"--frame world: {path} has no world frame (only a ROS map YAML with resolution and origin has one)"
        )


def world_cell(scene, text: str, what: str) -> Point:
    """The cell holding ``X,Y`` metres; outside the map: a one-line error naming the flag."""
    point = parse_world_point(text, what)
    try:
        return scene.to_cell(point)
    except InputError as exc:
        raise InputError(f"{what} {text}: {exc}") from None


def points_in_frame(scene, path: str, text: str, what: str, frame: str) -> List[Point]:
    """``--waypoints`` as cells: parsed as cells, or in metres and mapped to
    cells (a point outside the map is an error) with ``--frame world``."""
    if frame != "world":
        return parse_points(text, what)
    frame_check(scene, path)
    return [world_cell(scene, t, what) for t in text.split(";")]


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
    from ..maps import load_maps, locate_query

    scenes = load_maps(path, threshold=threshold, compat=compat, unknown=unknown)
    scene_i, query_i = locate_query([len(s.queries) for s in scenes], map_index, query_index, one_line(path))
    scene = scenes[scene_i]
    has_query = query_i < len(scene.queries)
    if (start is None or goal is None) and not has_query:
        raise InputError(f"{path} has no query: give --start X,Y and --goal X,Y")
    if frame == "world":
        frame_check(scene, path)

    def point(text: Optional[str], what: str, default: Point) -> Point:
        if text is None:
            return default
        return world_cell(scene, text, what) if frame == "world" else parse_point(text, what)

    s = point(start, "--start", scene.queries[query_i].start if has_query else (0, 0))
    g = point(goal, "--goal", scene.queries[query_i].goal if has_query else (0, 0))
    reference = scene.queries[query_i].optimal_length if has_query and start is None and goal is None else None
    return scene, s, g, reference


def write_image(img, path: str) -> None:
    from ..render import to_png_bytes

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise InputError(f"--out-image/--out {path!r}: only .png is written")
    from ..files import atomic_write_bytes

    atomic_write_bytes(target, to_png_bytes(img))  # private temp file + atomic replace
