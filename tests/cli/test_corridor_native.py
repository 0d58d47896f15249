"""mmp_plan --corridor (cpp/apps/mmp_plan/plan_run.cpp, design.md section 5.8) against
`mmp plan --method corridor:W/ringN/blockB --json` and `mmp bench`: real
processes on the same map and query give the same path, operations and guide
counts, since both call the one corridor of the core (coarse_route.hpp)."""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pytest

from repo_paths import REPO
from run_helpers import mmp, mmp_plan_binary, rows_of

ROOMS = REPO / "examples" / "rooms.yaml"
MAZE = REPO / "examples" / "maze.map"
DEMO = REPO / "examples" / "demo_scene.json"
ENV = REPO / "datasets" / "llm_astar" / "environment_50_30.json"
NOTE = re.compile(r"corridor: (\d+) of \d+ \(block, component\) nodes, block (\d+), route (\d+) nodes \+ ring (\d+)")


def native(*args):
    # Reference mode, as mmp bench searches (mmp_plan's default is fast).
    proc = subprocess.run(
        [mmp_plan_binary(), "--mode", "reference", *map(str, args)], capture_output=True, text=True, timeout=60
    )
    return proc


def native_json(*args):
    proc = native(*args)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


CASES = [
    # map, extra query flags, weight, ring, block
    (DEMO, [], 1.0, 0, 3),
    (MAZE, ["--start", "1,1", "--goal", "61,61"], 1.35, 0, 5),
    (MAZE, ["--start", "41,29", "--goal", "53,56"], 1.0, 1, 6),
    (ROOMS, ["--start", "5,5", "--goal", "70,50"], 1.0, 2, 4),
    (ROOMS, ["--frame", "world", "--start=-1.7,-1.2", "--goal", "1.5,1.0"], 1.2, 1, 3),
]


@pytest.mark.parametrize("path, query, weight, ring, block", CASES)
def test_same_path_and_counts_as_mmp_plan(path, query, weight, ring, block):
    proc = mmp("plan", "--map", path, *query, "--method", f"corridor:{weight:g}/ring{ring}/block{block}", "--json")
    assert proc.returncode == 0, proc.stderr
    py = json.loads(proc.stdout)
    doc = native_json("--map", path, *query, "--corridor", "--weight", weight, "--ring", ring, "--block", block)
    for key in ("found", "path", "length", "operations", "storage", "expansions", "start", "goal", "diagonal"):
        assert doc[key] == py[key], key
    assert doc["guide_operations"] == py["guide_operations"] > 0
    assert doc["guide_build_operations"] == py["guide_build_operations"] > 0
    if "path_world" in py:
        assert np.allclose(doc["path_world"], py["path_world"], rtol=0, atol=1e-12)
    allowed, blk, route, rng = map(int, NOTE.search(" ".join(py["notes"])).groups())
    assert (blk, rng) == (block, ring)
    assert doc["corridor"] == {
        "weight": weight,
        "ring": ring,
        "block": block,
        "route_nodes": route,
        "allowed_nodes": allowed,
        "fallback": py["corridor_fallback"],
    }


def test_defaults_are_ring_0_block_3_weight_1():
    doc = native_json("--map", MAZE, "--start", "1,1", "--goal", "61,61", "--corridor")
    assert {k: doc["corridor"][k] for k in ("weight", "ring", "block")} == {"weight": 1.0, "ring": 0, "block": 3}
    spelled = native_json(
        "--map", MAZE, "--start", "1,1", "--goal", "61,61", "--corridor", "--weight", "1", "--ring", "0", "--block", "3"
    )
    spelled.pop("wall_time_s"), doc.pop("wall_time_s")
    assert spelled == doc
    # Without --corridor the JSON is as before: no corridor fields.
    plain = native_json("--map", MAZE, "--start", "1,1", "--goal", "61,61")
    assert not {"corridor", "guide_operations", "guide_build_operations"} & set(plain)


def test_twenty_llm_astar_queries_match_the_bench(tmp_path):
    """20 queries on 20 maps of environment_50_30.json: one bench run of the
    corridor method, one mmp_plan call per query on the same list."""
    maps = json.loads(ENV.read_text())
    picked = []
    for i in range(20):
        env = dict(maps[5 * i])
        env["start_goal"] = [env["start_goal"][i % len(env["start_goal"])]]
        picked.append(env)
    data = tmp_path / "env20.json"
    data.write_text(json.dumps(picked))
    out = tmp_path / "out"
    method = "corridor:1.1/ring1/block3"
    proc = mmp("bench", "--dataset", data, "--methods", method, "--llm", "coarse", "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = [r for r in rows_of(out) if r["method"] == method]
    assert len(rows) == 20
    fallbacks = 0
    for q, row in enumerate(sorted(rows, key=lambda r: r["index"])):
        doc = native_json("--map", data, "--query-index", q, "--corridor", "--weight", "1.1", "--ring", "1")
        for key in ("found", "length", "operations", "storage", "expansions", "guide_operations"):
            assert doc[key] == row[key], (q, key)
        assert doc["guide_build_operations"] == row["guide_build_operations"] > 0
        assert doc["corridor"]["fallback"] == row["corridor_fallback"]
        fallbacks += row["corridor_fallback"]
    assert fallbacks < 20


@pytest.mark.parametrize(
    "args, words",
    [
        (["--corridor", "--waypoints", "10,10"], "drop --waypoints"),
        (["--corridor", "--waypoints", ""], "drop --waypoints"),
        (["--ring", "1"], "--ring is a setting of --corridor"),
        (["--block", "4"], "--block is a setting of --corridor"),
        (["--corridor", "--ring", "101"], "--ring '101' is not an integer in 0..100"),
        (["--corridor", "--block", "0"], "--block '0' is not an integer in 1..256"),
        (["--corridor", "--ring", "x"], "--ring 'x'"),
        (["--corridor", "--weight", "0.5"], "weight"),
    ],
)
def test_refused_in_one_line(args, words):
    proc = native("--map", MAZE, "--start", "1,1", "--goal", "61,61", *args)
    assert proc.returncode == 2 and proc.stdout == ""
    assert words in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
