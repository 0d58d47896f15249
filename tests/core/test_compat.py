"""Compatibility mode llm-astar (docs/design.md section 5): one hand-built map per rule,
with counts traced by hand from the published code's rules (the traces are in
the comments), next to what the default cell model gives on the same map."""

import functools
import json
import math
import random
import subprocess

import pytest

import mmp_astar
from mmp_astar import InputError
from mmp_astar.search import llm_astar_waypoints

from reference_search import llm_astar_blocked, llm_astar_targets, reference_search
from run_helpers import mmp_plan_binary

# These tests pin the paper's rules and counts: reference mode (the library's
# default is fast, docs/design.md 5.3).
search = functools.partial(mmp_astar.search, mode="reference")
search_batch = functools.partial(mmp_astar.search_batch, mode="reference")
Searcher = functools.partial(mmp_astar.Searcher, mode="reference")

SQRT2 = math.sqrt(2)


def write_map(tmp_path, name, width, height, horizontal=(), vertical=(), start=None, goal=None):
    doc = {
        "range_x": [0, width],
        "range_y": [0, height],
        "horizontal_barriers": [list(b) for b in horizontal],
        "vertical_barriers": [list(b) for b in vertical],
    }
    if start is not None:
        doc.update(start=list(start), goal=list(goal))
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(doc))
    return str(path)


def both_modes(path):
    return mmp_astar.load_map(path), mmp_astar.load_map(path, compat="llm-astar")


# ---------------------------------------------------------------- rule 1


@pytest.mark.parametrize("barrier", [{"horizontal": [[1, 2, 2]]}, {"vertical": [[2, 1, 1]]}])
def test_rule1_point_barrier_is_absent(tmp_path, barrier):
    # 5 x 3 map: the border leaves one free row y = 1, x = 1..3; the point
    # barrier sits on (2, 1) between start (1, 1) and goal (3, 1).
    path = write_map(tmp_path, "point", 5, 3, start=(1, 1), goal=(3, 1), **barrier)
    default, compat = both_modes(path)
    assert default.occupancy[1, 2] and not compat.occupancy[1, 2]
    # The file's barrier lists are kept as given (the text an LLM reads).
    assert (compat.horizontal_barriers, compat.vertical_barriers) == (
        default.horizontal_barriers,
        default.vertical_barriers,
    )
    assert (default.compat, compat.compat) == ("off", "llm-astar")

    # Default: pop (1, 1), generate its 8 neighbours (storage 1 + 8), all blocked.
    r = search(default, (1, 1), (3, 1))
    assert (r.found, r.operations, r.storage) == (False, 1, 9)
    # Compat: pop (1, 1) [storage 9, only (2, 1) free]; pop (2, 1): new
    # (3, 2), (3, 1), (3, 0) [storage 12]; pop the goal (3, 1): 3 operations.
    r = search(compat, (1, 1), (3, 1), compat="llm-astar")
    assert (r.found, r.operations, r.storage, r.length) == (True, 3, 12, 2.0)
    assert r.path == [(1, 1), (2, 1), (3, 1)]


def test_rule1_keeps_barriers_of_positive_length(tmp_path):
    path = write_map(tmp_path, "long", 7, 5, horizontal=[[2, 1, 3]], vertical=[[5, 1, 2]])
    default, compat = both_modes(path)
    assert (default.occupancy == compat.occupancy).all()


# ---------------------------------------------------------------- rule 3


def corner_map(tmp_path):
    # 7 x 4: free cells x = 1..5, y = 1..2; the vertical barrier [4, 1, 2]
    # walls off column 4. Query (3, 1) -> (1, 2).
    return write_map(tmp_path, "corner", 7, 4, vertical=[[4, 1, 2]], start=(3, 1), goal=(1, 2))


def test_rule3_empty_target_list_keeps_the_goal_as_target(tmp_path):
    scene = mmp_astar.load_map(corner_map(tmp_path), compat="llm-astar")
    # A* (f = g + h): pop (3, 1) [storage 9]; (2, 1) and (2, 2) tie at
    # 1 + sqrt2, the smaller y wins: pop (2, 1), new (1, 1), (1, 2), (1, 0)
    # [storage 12]; (1, 2) at f = 1 + sqrt2 beats (2, 2) on x: pop the goal.
    a = search(scene, (3, 1), (1, 2), compat="llm-astar")  # no waypoint list: A*
    assert (a.operations, a.storage) == (3, 12)
    # LLM-A* with nothing left (f = g + 2h): (2, 2) at sqrt2 + 2 beats (2, 1)
    # at 1 + 2 sqrt2: pop (2, 2), new (1, 2), (1, 3), (2, 3), (3, 3), (1, 1)
    # [storage 14]; pop the goal (1, 2) at f = 1 + sqrt2.
    r = search(scene, (3, 1), (1, 2), waypoints=[], compat="llm-astar")
    assert (r.operations, r.storage, r.target_switches) == (3, 14, 0)
    assert r.waypoints == [(3, 1), (1, 2)] and r.length == pytest.approx(1 + SQRT2)
    # The default mode runs plain A* then.
    d = search(scene.occupancy, (3, 1), (1, 2), waypoints=[])
    assert (d.operations, d.storage) == (3, 12)


def test_rule3_alpha_does_not_matter_without_waypoints(tmp_path):
    scene = mmp_astar.load_map(corner_map(tmp_path), compat="llm-astar")
    # k stays 0 (the target is the goal): alpha^0 = 1 for every alpha.
    r = search(scene, (3, 1), (1, 2), waypoints=[], alpha=0.3, compat="llm-astar")
    assert (r.operations, r.storage) == (3, 14)


# ---------------------------------------------------------------- rule 2


def test_rule2_waypoint_in_the_first_free_column_is_dropped(tmp_path):
    # The corner map with waypoint (1, 1): x = 1 is outside 1 < x < W-2.
    path = corner_map(tmp_path)
    default, compat = both_modes(path)
    # Compat: dropped, nothing left: the f = g + 2h trace above (3 ops, 14 storage).
    r = search(compat, (3, 1), (1, 2), waypoints=[(1, 1)], compat="llm-astar")
    assert r.waypoints == [(3, 1), (1, 2)] and r.dropped_waypoints == [(1, 1)]
    assert (r.operations, r.storage) == (3, 14)
    # Default: (1, 1) is free, a target. Pop (3, 1) [storage 9]; (2, 1) is
    # best (1 + (sqrt2 + 1)): pop it; its first neighbour (1, 1) is the target:
    # switch to the goal, then new (1, 1), (1, 2), (1, 0) [storage 12]; pop the
    # goal (1, 2) at f = 1 + sqrt2.
    r = search(default, (3, 1), (1, 2), waypoints=[(1, 1)])
    assert r.waypoints == [(3, 1), (1, 1), (1, 2)] and r.dropped_waypoints == []
    assert (r.operations, r.storage, r.target_switches) == (3, 12, 1)


def end_cell_map(tmp_path):
    # 6 x 6; the vertical barrier [2, 2, 3] blocks (2, 2) and (2, 3); its end
    # cell (2, 3) is inside 1 < x < 4, 1 < y < 4 and not in the published
    # obstacle set (range(2, 3) holds y = 2 only). Query (4, 2) -> (3, 1).
    return write_map(tmp_path, "endcell", 6, 6, vertical=[[2, 2, 3]], start=(4, 2), goal=(3, 1))


def test_rule2_waypoint_on_a_barrier_end_cell_stays_a_target(tmp_path):
    default, compat = both_modes(end_cell_map(tmp_path))
    # Compat: target list [(4, 2), (2, 3), (3, 1)]. Pop (4, 2) [storage 9];
    # (3, 2) is best (1 + (1 + sqrt2)): pop it; (2, 2) is generated [10], then
    # (2, 3), the target: switch to the goal (the search cannot enter (2, 3),
    # the switch comes first) [11], then new (2, 1) [12]; pop the goal (3, 1).
    r = search(compat, (4, 2), (3, 1), waypoints=[(2, 3)], compat="llm-astar")
    assert r.waypoints == [(4, 2), (2, 3), (3, 1)] and r.dropped_waypoints == []
    assert (r.operations, r.storage, r.target_switches) == (3, 12, 1)
    assert [(s.operation, s.expanded, s.reached) for s in r.switches] == [(2, (3, 2), (2, 3))]
    # Default: (2, 3) is blocked and dropped: plain A* pops (4, 2) [storage 9],
    # then the goal (3, 1) at f = sqrt2.
    r = search(default, (4, 2), (3, 1), waypoints=[(2, 3)])
    assert r.dropped_waypoints == [(2, 3)]
    assert (r.operations, r.storage) == (2, 9)


def test_rule2_filter_keeps_the_list_as_the_model_gave_it(tmp_path):
    scene = mmp_astar.load_map(write_map(tmp_path, "open", 12, 10, horizontal=[[5, 3, 6]]), compat="llm-astar")
    s, g = (3, 3), (8, 7)
    # Barrier [5, 3, 6]: (3..5, 5) are in the obstacle set, (6, 5) is not.
    given = [s, (4, 4), (4, 4), g, (5, 5), (6, 5), s, (9, 7), (1, 4), (4, 8), (10, 4), (4, 1), g]
    kept, dropped = llm_astar_waypoints(scene, s, g, given)
    # The leading start and the trailing goal are the list's own ends; the
    # duplicate, the inner goal and start stay; (5, 5) is in the obstacle
    # set; x = 1, y = 8 = H-2, x = 10 = W-2, y = 1 lie outside the interior.
    assert kept == [(4, 4), (4, 4), g, (6, 5), s, (9, 7)]
    assert dropped == [(5, 5), (1, 4), (4, 8), (10, 4), (4, 1)]
    # No start first / goal last in the list: the search adds them.
    assert llm_astar_waypoints(scene, s, g, [(4, 4)]) == ([(4, 4)], [])
    assert llm_astar_waypoints(scene, s, g, [g, s]) == ([g, s], [])
    # A list of only the start (or only the goal) leaves nothing between them.
    assert llm_astar_waypoints(scene, s, g, [s]) == ([], [])
    assert llm_astar_waypoints(scene, s, g, [g]) == ([], [])


def test_rule2_inner_goal_ends_the_switching(tmp_path):
    # [start, goal, w, goal]: once the target is the goal it never switches.
    scene = mmp_astar.load_map(write_map(tmp_path, "open", 12, 10), compat="llm-astar")
    r = search(scene, (3, 3), (8, 7), waypoints=[(8, 7), (4, 6)], compat="llm-astar")
    assert r.waypoints == [(3, 3), (8, 7), (4, 6), (8, 7)] and r.target_switches == 0


def test_rule2_reversed_barrier_is_not_in_the_obstacle_set(tmp_path):
    # range(6, 3) is empty: the published filter keeps waypoints on it,
    # while its segment test (and our cell model) still blocks the cells.
    scene = mmp_astar.load_map(write_map(tmp_path, "rev", 12, 10, horizontal=[[5, 6, 3]]), compat="llm-astar")
    assert scene.occupancy[5, 3:7].all()
    assert llm_astar_waypoints(scene, (3, 3), (8, 7), [(4, 5)]) == ([(4, 5)], [])


def test_compat_on_arrays_uses_blocked_cells_as_the_obstacle_set():
    import numpy as np

    occ = np.zeros((8, 8), bool)
    occ[4, 4] = True
    kept, dropped = llm_astar_waypoints(occ, (2, 2), (5, 5), [(4, 4), (3, 4)])
    assert (kept, dropped) == ([(3, 4)], [(4, 4)])


# ---------------------------------------------------------------- the mode is never mixed silently


def test_scene_loaded_in_another_mode_is_refused(tmp_path):
    default, compat = both_modes(end_cell_map(tmp_path))
    with pytest.raises(InputError, match="loaded with compat 'off'"):
        search(default, (4, 2), (3, 1), waypoints=[], compat="llm-astar")
    with pytest.raises(InputError, match="loaded with compat 'llm-astar'"):
        search(compat, (4, 2), (3, 1))
    with pytest.raises(InputError, match="compat mode 'bogus'"):
        mmp_astar.load_maps(end_cell_map(tmp_path), compat="bogus")


def test_batch_equals_single_in_compat_mode(tmp_path):
    scene = mmp_astar.load_map(end_cell_map(tmp_path), compat="llm-astar")
    queries = [((4, 2), (3, 1), [(2, 3)]), ((4, 2), (3, 1), [(1, 1)]), ((3, 3), (3, 1), [])]
    batch = search_batch(scene, queries, threads=2, compat="llm-astar")
    for (s, g, ws), b in zip(queries, batch):
        one = search(scene, s, g, waypoints=ws, compat="llm-astar")
        assert (b.operations, b.storage, b.waypoints, b.dropped_waypoints) == (
            one.operations,
            one.storage,
            one.waypoints,
            one.dropped_waypoints,
        )


# ---------------------------------------------------------------- the flags, and the mode in every output


def run_mmp(*args):
    from run_helpers import mmp

    proc = mmp(*args, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def test_mmp_plan_compat_flag(tmp_path):
    binary = mmp_plan_binary()
    path = end_cell_map(tmp_path)

    def plan(*extra):
        cmd = [binary, "--map", path, "--mode", "reference", *extra]  # the reference counts below
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    off = plan("--waypoints", "2,3")
    assert off["compat"] == "off" and (off["operations"], off["storage"]) == (2, 9)
    on = plan("--waypoints", "2,3", "--compat", "llm-astar")
    assert on["compat"] == "llm-astar" and (on["operations"], on["storage"]) == (3, 12)
    assert on["waypoints"] == [[4, 2], [2, 3], [3, 1]]
    # An empty --waypoints is LLM-A* with nothing left: f = g + 2h; no flag is A*.
    corner = corner_map(tmp_path)
    empty = subprocess.run(
        [binary, "--map", corner, "--waypoints", "1,1", "--compat", "llm-astar", "--mode", "reference"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    doc = json.loads(empty.stdout)
    assert (doc["storage"], doc["dropped_waypoints"]) == (14, [[1, 1]])
    astar = json.loads(
        subprocess.run(
            [binary, "--map", corner, "--compat", "llm-astar", "--mode", "reference"],
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout
    )
    assert astar["storage"] == 12
    bad = subprocess.run([binary, "--map", path, "--compat", "LLM-A*"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "compat mode 'LLM-A*'" in bad.stderr


def test_mmp_plan_cli_compat_json(tmp_path):
    path = write_map(tmp_path, "point", 5, 3, horizontal=[[1, 2, 2]], start=(1, 1), goal=(3, 1))
    rc, out, err = run_mmp("plan", "--map", path, "--method", "astar", "--json")
    assert rc == 3, err  # no path: exit 3, the JSON still printed
    doc = json.loads(out)
    assert doc["compat"] == "off" and doc["found"] is False
    rc, out, err = run_mmp("plan", "--map", path, "--method", "astar", "--compat", "llm-astar", "--json")
    doc = json.loads(out)
    assert doc["compat"] == "llm-astar" and (doc["found"], doc["operations"], doc["storage"]) == (True, 3, 12)
    # LLM-A* with a waypoint the filter drops: the goal stays the target.
    rc, out, err = run_mmp(
        "plan",
        "--map",
        end_cell_map(tmp_path),
        "--method",
        "llm-astar",
        "--waypoints",
        "2,3",
        "--compat",
        "llm-astar",
        "--json",
    )
    doc = json.loads(out)
    assert rc == 0 and doc["waypoints"] == [[4, 2], [2, 3], [3, 1]] and doc["operations"] == 3


def test_mmp_bench_records_the_mode(tmp_path):
    folder = tmp_path / "data" / "level_1"
    folder.mkdir(parents=True)
    write_map(folder, "query_0", 5, 3, horizontal=[[1, 2, 2]], start=(1, 1), goal=(3, 1))
    for mode in ("off", "llm-astar"):
        out = tmp_path / f"out-{mode}"
        rc, _, err = run_mmp(
            "bench", "--dataset", str(tmp_path / "data"), "--methods", "astar", "--compat", mode, "--out", str(out)
        )
        assert rc == 0, err
        import csv

        with open(out / "results.csv") as fh:
            rows = list(csv.DictReader(fh))
        assert [r["compat"] for r in rows] == [mode]
        assert rows[0]["found"] == ("True" if mode == "llm-astar" else "False")
        assert f"Compat mode: {mode}" in (out / "report.md").read_text()


# ---------------------------------------------------------------- the 1000 LLM-A* queries


def fixed_waypoints(rng, env, start, goal):
    """0-4 model waypoints, drawn so that every rule 2 case occurs: barrier end
    cells, the first and last free columns and rows, zero-length barrier cells,
    random cells (some blocked), duplicates and copies of start or goal."""
    width, height = env["range_x"][1], env["range_y"][1]
    ends = [(b, y) for y, a, b in env["horizontal_barriers"]] + [(x, b) for x, a, b in env["vertical_barriers"]]
    points = [(a, y) for y, a, b in env["horizontal_barriers"] if a == b]
    points += [(x, a) for x, a, b in env["vertical_barriers"] if a == b]
    out = []
    for _ in range(rng.choice([0, 1, 2, 3, 4])):
        kind = rng.random()
        if kind < 0.4 or (kind < 0.85 and not ends):
            out.append((rng.randint(1, width - 2), rng.randint(1, height - 2)))
        elif kind < 0.65:
            out.append(rng.choice(ends))
        elif kind < 0.85:
            edge = rng.choice([(1, None), (width - 2, None), (None, 1), (None, height - 2)])
            out.append(
                (
                    edge[0] if edge[0] is not None else rng.randint(2, width - 3),
                    edge[1] if edge[1] is not None else rng.randint(2, height - 3),
                )
            )
        elif kind < 0.9 and points:
            out.append(rng.choice(points))
        else:
            out.append(rng.choice([start, goal] + out) if out else start)
    return out


def test_llm_astar_dataset_in_compat_mode_matches_the_reference(dataset_path, dataset_raw):
    """All 1000 queries, A*, LLM-A* and MMP-A* at alpha 0.7 and 0.9, with fixed
    waypoints: operations, storage, length, path, target list and switches equal
    tests/support/reference_search.py with the compat rules built from the raw JSON."""
    scenes = mmp_astar.load_maps(str(dataset_path), compat="llm-astar")
    default = mmp_astar.load_maps(str(dataset_path))
    rng = random.Random(13)
    compared = 0
    seen = dict(end_cell_target=0, edge_dropped=0, nothing_left=0, zero_length_matters=0, switches=0)
    for env, scene, plain in zip(dataset_raw, scenes, default):
        blocked = llm_astar_blocked(env)
        assert blocked == {(x, y) for y, x in zip(*scene.occupancy.nonzero())}
        width, height = scene.width, scene.height
        for q in scene.queries:
            nodes = fixed_waypoints(rng, env, q.start, q.goal)
            ref = reference_search(blocked, q.start, q.goal)
            got = search(scene, q.start, q.goal, compat="llm-astar")
            assert (got.operations, got.storage, got.length, got.path) == (
                ref["operations"],
                ref["storage"],
                ref["length"],
                ref["path"],
            ), (scene.name, q)
            base = search(plain, q.start, q.goal)
            seen["zero_length_matters"] += (base.operations, base.storage) != (got.operations, got.storage)
            compared += 1
            targets = llm_astar_targets(env, q.start, q.goal, nodes)
            for alpha in (1.0, 0.7, 0.9):
                ref = reference_search(blocked, q.start, q.goal, targets, alpha, compat=True)
                got = search(scene, q.start, q.goal, waypoints=nodes, alpha=alpha, compat="llm-astar")
                assert (got.operations, got.storage, got.length, got.path) == (
                    ref["operations"],
                    ref["storage"],
                    ref["length"],
                    ref["path"],
                ), (scene.name, q, nodes, alpha)
                assert got.waypoints == targets
                assert [(s.operation, s.expanded, s.reached) for s in got.switches] == ref["switches"]
                compared += 1
            inner = targets[1:-1]
            seen["end_cell_target"] += any(w in blocked for w in inner)
            seen["edge_dropped"] += any(w[0] in (1, width - 2) or w[1] in (1, height - 2) for w in nodes)
            seen["nothing_left"] += not inner
            seen["switches"] += got.target_switches > 0
    assert compared == 4000
    # Every rule was exercised on the dataset, not only on the hand-built maps.
    assert all(v >= 20 for v in seen.values()), seen
