"""The coarse guide's memory guard against the block side (the core's
``abstraction_bytes``, which the guide and ``mmp_plan --corridor`` refuse a
map by), a corridor query whose start and goal are in different components
(answered not found without a search, checked against a breadth-first
reach), and values in mmp_plan's messages (%g, not %f)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections import deque

import numpy as np
import pytest

import mmp_astar
from mmp_astar import InputError, _core
from mmp_astar.bench.datasets import Item
from mmp_astar.bench.query import item_rows
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.planner import DEFAULT_DECAY, Method
from test_corridor import moves

from run_helpers import mmp_plan_binary

MIB = 1 << 20

# ------------------------------------------------------------------ the memory guard

PEAK = r"""
import json, sys
import numpy as np
from mmp_astar.guidance.offline.coarse import CoarseGuide

side, block, limit = map(int, sys.argv[1:4])
occ = np.zeros((side, side), dtype=bool)
def status(field):
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
base = status("VmRSS")
open("/proc/self/clear_refs", "w").write("5")
try:
    CoarseGuide(block=block, memory_limit=limit).propose(occ, (1, 1), (side - 2, side - 3))
    refused = None
except Exception as exc:
    refused = f"{type(exc).__name__}: {exc}"
print(json.dumps({"grew": status("VmHWM") - base, "refused": refused}))
"""


def build_in_child(side, block, limit):
    proc = subprocess.run(
        [sys.executable, "-c", PEAK, str(side), str(block), str(limit)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_the_bound_scales_with_the_block_side():
    per_cell = [_core.abstraction_bytes(1000, 1000, b) / 1e6 for b in (1, 2, 3, 6, 16, 256)]
    assert per_cell == sorted(per_cell, reverse=True)
    assert per_cell[0] >= 187 and per_cell[-1] >= 15  # the open map's block 1, the checkerboard's any block
    assert _core.abstraction_bytes(0, 5, 1) == 0


@pytest.mark.skipif(not os.path.exists("/proc/self/clear_refs"), reason="reads the peak RSS of /proc")
def test_a_build_over_the_limit_is_refused_before_it_grows():
    """Block 1 on a 2048^2 open map took 667 MiB past a 256 MiB limit (the
    guard assumed 16 bytes a cell at every block side): refused now, with
    the memory hardly grown; block 6 on the same map fits and is built."""
    big = build_in_child(2048, 1, 256 * MIB)
    assert big["refused"] is not None and "in blocks of 1" in big["refused"], big
    assert big["refused"].startswith("InputError: the coarse guide: the block abstraction needs about")
    assert big["grew"] < 64 * MIB, big
    fits = build_in_child(2048, 6, 256 * MIB)
    assert fits["refused"] is None and fits["grew"] <= _core.abstraction_bytes(2048, 2048, 6), fits


# The sanitized stage (scripts/test.sh preloads ASan) adds shadow memory and
# redzones to every allocation, and ASan cannot start under ulimit -v: memory
# figures there are ASan's, not the build's.
UNDER_ASAN = "libasan" in os.environ.get("LD_PRELOAD", "")


@pytest.mark.skipif(not os.path.exists("/proc/self/clear_refs"), reason="reads the peak RSS of /proc")
@pytest.mark.skipif(UNDER_ASAN, reason="measures memory: under ASan the figures are the sanitizer's")
@pytest.mark.parametrize("block", [1, 2, 3, 6])
def test_a_build_stays_within_the_bound_it_is_checked_by(block):
    got = build_in_child(512, block, 1 << 40)
    assert got["refused"] is None and got["grew"] <= _core.abstraction_bytes(512, 512, block), got


@pytest.mark.skipif(UNDER_ASAN, reason="ulimit -v: ASan cannot reserve its shadow memory under it")
def test_mmp_plan_corridor_applies_the_same_guard(tmp_path):
    """Under an address-space limit (what the process may take) mmp_plan
    built the block-1 abstraction whatever it might need (no guard); the
    same bound as the guide's refuses it now before any work, exit 2, and a
    block-6 corridor that fits still runs."""
    side = 2048
    pgm = tmp_path / "open.pgm"
    pgm.write_bytes(b"P5 %d %d 255\n" % (side, side) + b"\xff" * (side * side))
    (tmp_path / "open.yaml").write_text("image: open.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    flags = [str(tmp_path / "open.yaml"), "--start", "1,1", "--goal", f"{side - 2},{side - 3}", "--corridor"]
    limit_kib = 700 * 1024  # ~700 MiB of address space: the map and the search fit, block 1 (~870 MiB) does not
    run = lambda *extra: subprocess.run(  # noqa: E731
        ["bash", "-c", f'ulimit -v {limit_kib} && exec "$@"', "-", mmp_plan_binary(), "--map", *flags, *extra],
        capture_output=True,
        text=True,
        timeout=300,
    )
    refused = run("--block", "1")
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr.startswith("mmp_plan: error: the block abstraction needs about ")
    assert f"for this {side} x {side} map in blocks of 1" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    fits = run("--block", "6")
    assert fits.returncode == 0 and json.loads(fits.stdout)["found"], fits.stderr


# ------------------------------------------------------------------ no route: not found, not searched


def reach(occ, start, diagonal):
    """Every cell a breadth-first walk of the move rule reaches from start."""
    seen = {start}
    todo = deque([start])
    while todo:
        x, y = todo.popleft()
        for n, _ in moves(occ, x, y, diagonal):
            if n not in seen:
                seen.add(n)
                todo.append(n)
    return seen


def walled_map(rng, h=24, w=36):
    """Random blocked cells and two walls, each with a gap or none."""
    occ = rng.random((h, w)) < 0.2
    x = int(rng.integers(8, w - 8))
    y = int(rng.integers(6, h - 6))
    occ[:, x] = True
    occ[y, :] = True
    for _ in range(int(rng.integers(0, 2))):
        occ[int(rng.integers(0, h)), x] = False
    for _ in range(int(rng.integers(0, 2))):
        occ[y, int(rng.integers(0, w))] = False
    return occ


@pytest.mark.parametrize("diagonal", ["always", "no-corner-cut", "never"])
def test_a_corridor_query_without_a_route_is_not_found_at_once(diagonal):
    rng = np.random.default_rng(11)
    method = Method("corridor:1/ring0/block3", "corridor", 1.0, 1.0, DEFAULT_DECAY, None, 0, 3)
    apart = together = 0
    for m in range(12):
        occ = walled_map(rng)
        scene = mmp_astar.Scene.from_array(occ, name=f"w{m}")
        guide = CoarseGuide(diagonal=diagonal)
        stages = (guide, None)
        free = [(int(x), int(y)) for y, x in np.argwhere(~occ)]
        for q in range(6):
            start, goal = (free[int(i)] for i in rng.choice(len(free), 2, replace=False))
            item = Item("g", f"w{m}q{q}", scene, start, goal, qid=f"g/w{m}q{q}", map_id=f"w{m}")
            (row,) = item_rows(item, [method], stages, {"diagonal": diagonal})
            corridor = guide.corridor(scene, start, goal, 0, 3)
            if goal in reach(occ, start, diagonal):
                together += 1
                assert row["found"] and corridor.route_nodes > 0
                continue
            apart += 1
            assert corridor.route_nodes == 0
            assert not row["found"] and not row["corridor_fallback"], row
            assert row["operations"] == 0 and row["storage"] == 0  # no search at all
            assert row["guide_operations"] == corridor.guide_operations > 0  # the guide's work is counted
            assert "corridor cut" not in (row.get("fallbacks") or "")
    assert apart >= 10 and together >= 10  # both kinds were tried


def test_a_guide_with_fewer_moves_than_the_search_does_not_answer_for_it():
    """A guide built for the rule never knows nothing of a diagonal gap: the
    search under always still searches (and finds the path through it)."""
    occ = np.zeros((12, 12), bool)
    occ[6, :] = True
    occ[:, 6] = True
    occ[6, 6] = False  # the walls cross at a free cell: (5, 5) -> (6, 6) -> (7, 7) diagonally only
    occ[5, 6] = occ[6, 5] = occ[7, 6] = occ[6, 7] = True
    scene = mmp_astar.Scene.from_array(occ, name="x")
    guide = CoarseGuide(diagonal="never")
    item = Item("g", "x", scene, (2, 2), (9, 9), qid="g/x", map_id="x")
    method = Method("corridor:1/ring0/block3", "corridor", 1.0, 1.0, DEFAULT_DECAY, None, 0, 3)
    (row,) = item_rows(item, [method], (guide, None), {"diagonal": "always"})
    assert guide.corridor(scene, (2, 2), (9, 9), 0, 3).route_nodes == 0
    assert row["found"] and row["corridor_fallback"]


def test_mmp_plan_corridor_answers_a_query_without_a_route_at_once(tmp_path):
    rng = np.random.default_rng(5)
    tried = 0
    for m in range(6):
        occ = walled_map(rng)
        h, w = occ.shape
        rows = "".join("".join("@" if b else "." for b in row) + "\n" for row in occ)
        (tmp_path / f"m{m}.map").write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n{rows}")
        free = [(int(x), int(y)) for y, x in np.argwhere(~occ)]
        for _ in range(4):
            start, goal = (free[int(i)] for i in rng.choice(len(free), 2, replace=False))
            proc = subprocess.run(
                [mmp_plan_binary(), "--map", tmp_path / f"m{m}.map", "--start", "%d,%d" % start]
                + ["--goal", "%d,%d" % goal, "--corridor", "--diagonal", "never"],
                capture_output=True,
                text=True,
                timeout=60,
            )
            doc = json.loads(proc.stdout)
            connected = goal in reach(occ, start, "never")
            assert doc["found"] == connected
            assert proc.returncode == (0 if connected else 3), proc.stderr  # 3: no path
            if not connected:
                tried += 1
                assert doc["operations"] == 0 and doc["corridor"]["route_nodes"] == 0
                assert doc["corridor"]["fallback"] is False and doc["guide_operations"] > 0
    assert tried >= 4


# ------------------------------------------------------------------ %g in mmp_plan's messages


@pytest.mark.parametrize(
    "flags, says",
    [
        (["--weight", "1e-308"], "heuristic weight 1e-308 must be a finite number >= 1"),
        (["--weight", "0.9999999"], "heuristic weight 0.9999999 must be"),
        (["--waypoints", "5,5", "--alpha", "-1e-300"], "alpha -1e-300 is outside (0, 1]"),
        (["--waypoints", "5,5", "--alpha", "1.0000001"], "alpha 1.0000001 is outside (0, 1]"),
    ],
)
def test_mmp_plan_prints_values_in_its_messages_as_they_were_given(flags, says):
    from conftest import REPO

    proc = subprocess.run(
        [mmp_plan_binary(), "--map", REPO / "examples" / "demo_scene.json", *flags],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and proc.stderr.startswith(f"mmp_plan: error: {says}"), proc.stderr
    assert len(proc.stderr.splitlines()) == 1


def test_no_route_result_checks_its_input_as_the_search_does():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    grid = _core.Grid(occ)
    r = _core.unreachable_result(grid, (0, 0), (4, 4))
    assert (r.found, r.operations, r.storage, r.corridor, r.corridor_fallback, list(r.path)) == (
        False,
        0,
        0,
        True,
        False,
        [],
    )
    with pytest.raises(InputError, match=r"goal \(2, 2\) is on a blocked cell"):
        _core.unreachable_result(grid, (0, 0), (2, 2))
    assert math.isfinite(r.length)
