"""Synthetic waypoint oracles for the robustness experiment."""

import pytest

import mmp_astar
from mmp_astar.guidance.oracles import OracleLLM, parse_oracle_spec, taut_waypoints


def test_taut_waypoints_keep_line_of_sight_and_optimal_length(dataset_path):
    scenes = mmp_astar.load_maps(str(dataset_path))
    for scene in scenes[:20]:
        for q in scene.queries:
            r = mmp_astar.search(scene.grid, q.start, q.goal)
            wps = taut_waypoints(scene.grid, r.path)
            chain = [q.start, *wps, q.goal]
            assert all(mmp_astar.segment_free(scene.grid, a, b) for a, b in zip(chain, chain[1:]))
            assert all(p in r.path for p in wps)
            # Pulling taut never lengthens the route.
            import math

            poly = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(chain, chain[1:]))
            assert poly <= r.length + 1e-9


def test_oracle_error_kinds(dataset_path):
    scene = mmp_astar.load_map(str(dataset_path), 7)
    s, g, _ = scene.queries[2]
    exact = OracleLLM("exact", 0.0).propose(scene, s, g).waypoints
    assert exact and OracleLLM("displaced", 0.0).propose(scene, s, g).waypoints == exact
    moved = OracleLLM("displaced", 1.0).propose(scene, s, g).waypoints
    assert all(not scene.occupancy[y, x] for x, y in moved)
    assert moved != exact
    dead = OracleLLM("deadend", 1.0, radius=4).propose(scene, s, g).waypoints
    r = mmp_astar.search(scene.grid, s, g)
    assert all(min(max(abs(x - px), abs(y - py)) for px, py in r.path) >= 4 for x, y in dead)
    # Deterministic.
    assert (
        OracleLLM("deadend", 0.5).propose(scene, s, g).waypoints
        == OracleLLM("deadend", 0.5).propose(scene, s, g).waypoints
    )


def test_oracle_spec_errors():
    assert parse_oracle_spec("oracle:shuffled:0.25").rate == 0.25
    for bad in ("oracle:nope:0.5", "oracle:deadend", "oracle:deadend:x", "oracle:deadend:1.5"):
        with pytest.raises(mmp_astar.InputError):
            parse_oracle_spec(bad)


def test_an_oracle_does_not_know_the_pipeline_that_calls_it():
    # The stage types live in mmp_astar.stages, below both: proposing must not
    # import the pipeline (they imported each other before).
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, mmp_astar\n"
        "from mmp_astar.guidance.oracles import OracleLLM\n"
        "scene = mmp_astar.Scene.from_array(np.zeros((12, 12), bool))\n"
        "p = OracleLLM('displaced', 0.5).propose(scene, (1, 1), (10, 9))\n"
        "print(type(p).__module__, 'mmp_astar.guidance.planner' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.split() == ["mmp_astar.guidance.stages", "False"]
