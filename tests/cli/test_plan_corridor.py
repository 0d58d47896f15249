"""`mmp plan --method corridor[:W][/ringN][/blockB]`: one query in the offline
coarse guide's block corridor (design.md section 5.8) from the command line,
in real `mmp` processes. Expected lengths come from a plain Dijkstra on the
corridor's cells (reference_corridor.corridor_dijkstra) or networkx on the full
map; world coordinates and picture pixels are worked out here from the map
file's numbers and the label array."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

import mmp_astar
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import CORRIDOR_GUIDE
from mmp_astar.maps import demo_scene_path
from mmp_astar.render import CLOSED, CORRIDOR, FREE, GOAL, OPEN, START, WALL

from reference_corridor import STEPS, corridor_dijkstra, full_map_length
from repo_paths import REPO
from run_helpers import mmp

ROOMS = REPO / "examples" / "rooms.yaml"
MAZE = REPO / "examples" / "maze.map"
SCEN = REPO / "examples" / "maze.map.scen"
DEMO = demo_scene_path()

# The fields `mmp plan --json` gives every method (PlanResult.to_dict; `cost` beside `length`):
# the corridor carries them all, and the other methods nothing more.
RECORD_FIELDS = {
    "method", "found", "path", "length", "cost", "operations", "storage", "expansions", "peak_open", "target_switches",
    "waypoints", "llm_waypoints", "vlm_selected", "dropped_waypoints", "fallbacks", "guide_operations",
    "guide_build_operations", "alpha", "decay", "compat", "llm", "vlm", "timings", "usage", "replies", "notes",
    "calls", "stopped", "heuristic",
}  # fmt: skip
CORRIDOR_FIELDS = {"weight", "ring", "block", "corridor_fallback"}
WORLD_FIELDS = {"length_world", "resolution"}  # every record on a map with a world frame (ROOMS has one)


def plan_json(*args, cwd=None, status=0):
    proc = mmp("plan", *args, "--json", cwd=cwd)
    assert proc.returncode == status, proc.stderr
    return json.loads(proc.stdout)


def expected_corridor(path, start, goal, ring, block, diagonal, route_table=False, **load):
    """The scene and the corridor the coarse guide gives this query (the
    library call, in this process)."""
    scene = mmp_astar.load_maps(str(path), **load)[0]
    corridor = CoarseGuide(diagonal=diagonal, route_table=route_table).corridor(
        scene, start, goal, ring=ring, block=block
    )
    return scene, corridor


def legal_path(occ, path, diagonal):
    """Every step a move of docs/design.md section 3.2 between free cells."""
    h, w = occ.shape
    for (x0, y0), (x1, y1) in zip(path, path[1:]):
        dx, dy = x1 - x0, y1 - y0
        if (dx, dy) not in STEPS or not (0 <= x1 < w and 0 <= y1 < h) or occ[y1, x1]:
            return False
        if dx and dy and (diagonal == "never" or (diagonal == "no-corner-cut" and (occ[y0, x1] or occ[y1, x0]))):
            return False
    return all(not occ[y, x] for x, y in path)


def step_length(path):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:]))


# ------------------------------------------------------------------ the path: Dijkstra on the corridor's cells

CASES = [
    # map, start, goal, --method, weight, ring, block
    (ROOMS, (5, 5), (70, 50), "corridor", 1.0, 0, 3),
    (ROOMS, (5, 5), (70, 50), "corridor:1/ring2/block4", 1.0, 2, 4),
    (ROOMS, (74, 3), (3, 55), "corridor:1.2/ring1", 1.2, 1, 3),
    (MAZE, (1, 1), (61, 61), "corridor", 1.0, 0, 3),
    (MAZE, (41, 29), (53, 56), "corridor/block6/ring1", 1.0, 1, 6),
    (MAZE, (1, 1), (61, 61), "corridor:1.35/ring0/block5", 1.35, 0, 5),
    (DEMO, (4, 55), (95, 4), "corridor:1/ring1", 1.0, 1, 3),
]


@pytest.mark.parametrize("path, start, goal, method, weight, ring, block", CASES)
def test_length_is_dijkstra_inside_the_corridor(path, start, goal, method, weight, ring, block):
    doc = plan_json("--map", path, "--start", "%d,%d" % start, "--goal", "%d,%d" % goal, "--method", method)
    diagonal = "always" if path.suffix == ".json" else "no-corner-cut"  # the map's convention (ROS, MovingAI)
    assert doc["diagonal"] == diagonal
    scene, corridor = expected_corridor(path, start, goal, ring, block, diagonal)
    occ = np.asarray(scene.occupancy, bool)
    labels, allowed = corridor.label_array, set(corridor.allowed)
    inside, _ = corridor_dijkstra(occ, labels, allowed, start, goal, diagonal)
    assert math.isfinite(inside)  # these queries' corridors hold a path
    path_cells = [tuple(p) for p in doc["path"]]
    assert doc["found"] and not doc["corridor_fallback"] and doc["fallbacks"] == []
    assert path_cells[0] == start and path_cells[-1] == goal and legal_path(occ, path_cells, diagonal)
    assert all(labels[y, x] in allowed for x, y in path_cells)  # never left the corridor
    assert doc["length"] == pytest.approx(step_length(path_cells), abs=1e-9)
    if weight == 1.0:  # A* with a consistent heuristic: the corridor's optimum
        assert doc["length"] == pytest.approx(inside, abs=1e-9)
    else:  # weighted A*: within the weight of it
        assert inside - 1e-9 <= doc["length"] <= weight * inside + 1e-9
    assert (doc["weight"], doc["ring"], doc["block"]) == (weight, ring, block)
    assert doc["guide_operations"] == corridor.guide_operations
    assert doc["guide_build_operations"] == corridor.guide_build_operations


def test_a_walled_off_goal_is_not_found_without_a_search(tmp_path):
    """No coarse route: start and goal are in different components (networkx
    agrees), so the query is answered not found at once: no corridor search
    and no second one on the full map (both ran before); the guide's route
    search is still counted."""
    rows = ["." * 30 for _ in range(20)]
    rows = [r[:14] + "@" + r[15:] for r in rows]  # a wall from top to bottom at x = 14
    grid = tmp_path / "walled.map"
    grid.write_text("type octile\nheight 20\nwidth 30\nmap\n" + "\n".join(rows) + "\n")
    doc = plan_json("--map", grid, "--start", "2,10", "--goal", "27,10", "--method", "corridor/ring1", status=3)
    occ = np.asarray(mmp_astar.load_maps(str(grid))[0].occupancy, bool)
    assert math.isinf(full_map_length(occ, (2, 10), (27, 10), "no-corner-cut"))
    assert not doc["found"] and doc["corridor_fallback"] is False and doc["fallbacks"] == []
    assert doc["operations"] == 0 and doc["guide_operations"] > 0
    assert any("no coarse route" in n for n in doc["notes"])
    text = mmp("plan", "--map", grid, "--start", "2,10", "--goal", "27,10", "--method", "corridor/ring1")
    assert text.returncode == 3 and "corridor fallback no" in text.stdout, text.stdout  # no path: exit 3


def test_route_table_serves_the_corridor():
    """--route-table as for bench: the guide's route comes from the table,
    whose build the query's map build carries."""
    start, goal = (5, 5), (70, 50)
    doc = plan_json("--map", ROOMS, "--start", "5,5", "--goal", "70,50", "--method", "corridor/ring1", "--route-table")
    scene, table = expected_corridor(ROOMS, start, goal, 1, 3, "no-corner-cut", route_table=True)
    _, plain = expected_corridor(ROOMS, start, goal, 1, 3, "no-corner-cut")
    assert doc["guide_build_operations"] == table.guide_build_operations > plain.guide_build_operations
    assert doc["guide_operations"] == table.guide_operations
    occ = np.asarray(scene.occupancy, bool)
    inside, _ = corridor_dijkstra(occ, table.label_array, set(table.allowed), start, goal, "no-corner-cut")
    assert doc["length"] == pytest.approx(inside, abs=1e-9)


# ------------------------------------------------------------------ the record and the text


def test_json_carries_the_other_methods_fields_and_the_corridors():
    args = ["--map", ROOMS, "--start", "5,5", "--goal", "70,50"]
    doc = plan_json(*args, "--method", "corridor:1.2/block4", "--compare")
    assert set(doc) == (
        RECORD_FIELDS
        | CORRIDOR_FIELDS
        | {"map", "width", "height", "start", "goal", "baselines", "path_world", "diagonal", "mode"}
        | WORLD_FIELDS
    )
    assert doc["method"] == "corridor:1.2/ring0/block4" and doc["llm"] == "coarse" and doc["vlm"] == "none"
    assert (doc["weight"], doc["ring"], doc["block"], doc["corridor_fallback"]) == (1.2, 0, 4, False)
    # --compare: A*, LLM-A*, MMP-A* beside it, their records as on main (no corridor field).
    assert list(doc["baselines"]) == ["astar", "llm-astar", "mmp-astar"]
    for name, base in doc["baselines"].items():
        assert set(base) == (RECORD_FIELDS | WORLD_FIELDS) - {"path"}, name
    alone = plan_json(*args, "--method", "astar")
    assert set(alone) == RECORD_FIELDS | WORLD_FIELDS | {
        "map",
        "width",
        "height",
        "start",
        "goal",
        "path_world",
        "diagonal",
        "mode",
    }
    assert doc["baselines"]["astar"]["operations"] == alone["operations"]
    assert doc["baselines"]["astar"]["length"] == pytest.approx(alone["length"])
    # On this map the corridor's search is far cheaper than A*'s, and no shorter than the optimum.
    assert doc["operations"] < alone["operations"] / 2
    assert doc["length"] >= alone["length"] - 1e-9


def test_text_names_the_setting_and_the_counts():
    args = ["--map", MAZE, "--start", "1,1", "--goal", "61,61", "--method", "corridor:1.2/ring1/block6"]
    doc = plan_json(*args)
    proc = mmp("plan", *args)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    row = next(line for line in lines if line.startswith("corridor:1.2/ring1/block6 "))
    assert row.split()[1:] == [
        "yes",
        f"{doc['length']:.2f}",
        str(doc["operations"]),
        str(doc["storage"]),
        str(doc["guide_operations"]),
        str(doc["guide_build_operations"]),
    ]
    assert (
        f"corridor (weight 1.2, ring 1, block 6): operations {doc['operations']}, "
        f"guide operations {doc['guide_operations']}, map build {doc['guide_build_operations']}, "
        "corridor fallback no"
    ) in lines
    assert not any(line.startswith(("LLM (", "target list used")) for line in lines)  # no waypoints here


# ------------------------------------------------------------------ ROS world frame, MovingAI scenarios


def test_ros_world_frame_gives_path_world():
    """rooms.yaml: resolution 0.05, origin (-2, -1.5), 60 rows; row 0 is the top."""
    res, ox, oy, rows = 0.05, -2.0, -1.5, 60
    doc = plan_json(
        "--map", ROOMS, "--frame", "world", "--start", "-1.7,-1.2", "--goal", "1.5,1.0", "--method", "corridor:1/ring1"
    )
    start = (math.floor((-1.7 - ox) / res), rows - 1 - math.floor((-1.2 - oy) / res))
    goal = (math.floor((1.5 - ox) / res), rows - 1 - math.floor((1.0 - oy) / res))
    assert (tuple(doc["start"]), tuple(doc["goal"])) == (start, goal)
    want = [[ox + (x + 0.5) * res, oy + (rows - 1 - y + 0.5) * res] for x, y in doc["path"]]
    assert np.allclose(doc["path_world"], want, atol=1e-9)
    scene, corridor = expected_corridor(ROOMS, start, goal, 1, 3, "no-corner-cut")
    inside, _ = corridor_dijkstra(
        np.asarray(scene.occupancy, bool), corridor.label_array, set(corridor.allowed), start, goal, "no-corner-cut"
    )
    assert doc["found"] and doc["length"] == pytest.approx(inside, abs=1e-9)


def test_movingai_scenario_query_with_compare():
    """maze.map.scen query 3: the scenario's own start and goal, its reference
    length checked against A* (which --compare runs beside the corridor)."""
    line = SCEN.read_text().splitlines()[1 + 3].split("\t")
    start, goal, optimal = (int(line[4]), int(line[5])), (int(line[6]), int(line[7])), float(line[8])
    doc = plan_json("--map", SCEN, "--query-index", "3", "--method", "corridor/ring1", "--compare")
    assert (tuple(doc["start"]), tuple(doc["goal"])) == (start, goal)
    assert doc["reference_length"] == optimal and doc["reference_check"] == "match"
    scene, corridor = expected_corridor(SCEN, start, goal, 1, 3, "no-corner-cut")
    inside, _ = corridor_dijkstra(
        np.asarray(scene.occupancy, bool), corridor.label_array, set(corridor.allowed), start, goal, "no-corner-cut"
    )
    assert doc["length"] == pytest.approx(inside, abs=1e-9) and doc["length"] >= optimal - 1e-6


# ------------------------------------------------------------------ refusals


def bench_message(spelling):
    """What mmp bench says of the same spelling (the one grammar's message)."""
    proc = mmp("bench", "--dataset", SCEN, "--methods", spelling, "--dry-run")
    assert proc.returncode == 2
    return proc.stderr.strip().removeprefix("mmp: error: ")


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--method", "corridor:1:1.2"], "is a sweep or a list (corridor:1/ring0/block3, corridor:1.2/ring0/block3)"),
        (["--method", "corridor:1.1:1.2/ring1"], "is a sweep or a list"),
        (["--method", "corridor/ring101"], "bench"),
        (["--method", "corridor/ring-1"], "bench"),
        (["--method", "corridor/block0"], "bench"),
        (["--method", "corridor/block257"], "bench"),
        (["--method", "corridor/ring1/ring2"], "bench"),
        (["--method", "corridor:0.5"], "bench"),
        (["--method", "corridor:x"], "bench"),
        (["--method", "corridor/wp2"], "bench"),
        (["--method", "corridorX"], "is not one of astar, llm-astar, mmp-astar, corridor[:W][/ringN][/blockB]"),
        (["--method", "corridor", "--llm", "openai:gpt-4o-mini"], CORRIDOR_GUIDE),
        (["--method", "corridor:1.2/ring1", "--compare", "--llm", "openai:gpt-4o-mini"], CORRIDOR_GUIDE),
        (["--method", "corridor", "--llm", "none"], CORRIDOR_GUIDE),
        (["--method", "corridor", "--waypoints", "10,10;40,30"], CORRIDOR_GUIDE),
    ],
)
def test_refused_in_one_line_and_nothing_written(tmp_path, extra, words):
    out = tmp_path / "out"
    out.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "OPENAI_API_KEY"}
    proc = mmp(
        "plan",
        "--map",
        ROOMS,
        "--start",
        "5,5",
        "--goal",
        "70,50",
        *extra,
        "--out-image",
        out / "plan.png",
        "--json",
        cwd=out,
        env=env,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    err = proc.stderr.strip()
    assert "\n" not in err and "Traceback" not in err and err.startswith("mmp")
    if words == "bench":  # the bench grammar's own message, word for word
        words = bench_message(extra[1])
    assert words in err
    assert list(out.iterdir()) == []


def test_the_three_methods_are_as_before():
    """astar, llm-astar, mmp-astar still parse (and mmp-astar is the default);
    an unknown method is still a one-line usage error."""
    for method in ("astar", "llm-astar", "mmp-astar", None):
        args = ["--map", ROOMS, "--start", "5,5", "--goal", "70,50"] + (["--method", method] if method else [])
        assert plan_json(*args)["method"] == (method or "mmp-astar")
    proc = mmp("plan", "--map", ROOMS, "--start", "5,5", "--goal", "70,50", "--method", "dijkstra")
    assert proc.returncode == 2 and "--method" in proc.stderr and "dijkstra" in proc.stderr


# ------------------------------------------------------------------ the picture


def square_centre(img, color):
    """Centre of the topmost solid square of ``color`` (the map's marker; the legend's is below the map)."""
    parts, n = ndimage.label(np.all(img == color, axis=2))
    assert n >= 1
    boxes = ndimage.find_objects(parts)
    i = min(range(n), key=lambda k: boxes[k][0].start)
    ys, xs = np.nonzero(parts == i + 1)
    return xs.mean(), ys.mean()


@pytest.mark.parametrize(
    "path, start, goal, method, ring, block",
    [(ROOMS, (5, 5), (70, 50), "corridor:1.2/ring1", 1, 3), (MAZE, (1, 1), (61, 61), "corridor:2/ring2/block6", 2, 6)],
)
def test_out_image_shades_the_corridors_cells(tmp_path, path, start, goal, method, ring, block):
    png = tmp_path / "plan.png"
    args = ["--map", path, "--start", "%d,%d" % start, "--goal", "%d,%d" % goal, "--method", method]
    doc = plan_json(*args, "--out-image", png)
    assert doc["image"] == str(png)
    diagonal = doc["diagonal"]
    scene, corridor = expected_corridor(path, start, goal, ring, block, diagonal)
    occ = np.asarray(scene.occupancy, bool)
    inside = np.isin(corridor.label_array, corridor.allowed)
    img = np.asarray(Image.open(png).convert("RGB"))
    # Cell -> pixel from the start and goal markers, drawn at their cells' centres.
    (sx, sy), (gx, gy) = square_centre(img, START), square_centre(img, GOAL)
    scale = (gx - sx) / (goal[0] - start[0])
    assert (gy - sy) / (goal[1] - start[1]) == pytest.approx(scale, rel=0.02) and scale > 4
    near = {tuple(p) for p in doc["path"]}
    near |= {(c[0] + dx, c[1] + dy) for c in (start, goal) for dx in range(-2, 3) for dy in range(-2, 3)}
    shaded = explored = outside = 0
    h, w = occ.shape
    for y in range(h):
        for x in range(w):
            if (x, y) in near:
                continue
            px = img[int(round(sy + (y - start[1]) * scale)), int(round(sx + (x - start[0]) * scale))]
            color = tuple(int(v) for v in px)
            if occ[y, x]:
                assert color == WALL, (x, y)
            elif inside[y, x]:
                assert color in (CORRIDOR, OPEN, CLOSED), (x, y, color)  # explored cells drawn over it
                shaded += color == CORRIDOR
                explored += color in (OPEN, CLOSED)
            else:
                assert color == FREE, (x, y, color)  # no corridor shading, nothing searched there
                outside += 1
    # Both show: the corridor's cells under the explored ones, not over them.
    assert shaded > 50 and explored > 50 and outside > 500


def test_compare_picture_shades_only_the_corridor_panel(tmp_path):
    png = tmp_path / "cmp.png"
    plan_json(
        "--map", ROOMS, "--start", "5,5", "--goal", "70,50", "--method", "corridor/ring1", "--compare",
        "--out-image", png,
    )  # fmt: skip
    img = np.asarray(Image.open(png).convert("RGB"))
    cols = np.nonzero(np.all(img == CORRIDOR, axis=2).any(axis=0))[0]
    assert len(cols) > 0 and cols.min() > 0.74 * img.shape[1]  # the fourth of four equal panels
