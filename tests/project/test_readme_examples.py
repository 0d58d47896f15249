"""The README's examples as a reader follows them: every command's
waypoints lie on free cells of its map (a waypoint in a wall is dropped
and the method runs plain A*, which is not what the example shows), and the
Benchmarks section's command-line and Python blocks write different
folders (so the Python block runs after the commands above it). That they
run: test_readme_runs.py."""

from __future__ import annotations

import ast
import re
import shlex

import numpy as np

from mmp_astar.maps import load_map

from readme_sections import python_blocks, readme_benchmark_commands
from repo_paths import REPO


def readme_commands():
    """Every indented `mmp` / `mmp_plan` line of the README, continuation lines joined."""
    text = (REPO / "README.md").read_text().replace("\\\n", " ")
    lines = [line.strip() for line in text.splitlines() if re.match(r" {4}(mmp|mmp_plan) ", line)]
    return [shlex.split(line.split("  #")[0]) for line in lines]


def flag(argv, name):
    for i, token in enumerate(argv):
        if token == name and i + 1 < len(argv):
            return argv[i + 1]
        if token.startswith(name + "="):
            return token.split("=", 1)[1]
    return None


def test_every_readme_waypoint_is_on_a_free_cell_of_its_map():
    checked = 0
    for argv in readme_commands():
        waypoints, map_path = flag(argv, "--waypoints"), flag(argv, "--map")
        if waypoints is None or map_path is None:
            continue
        scene = load_map(str(REPO / map_path))
        occ = np.asarray(scene.occupancy)
        for text in waypoints.split(";"):
            x, y = (float(v) for v in text.split(","))
            if flag(argv, "--frame") == "world":
                x, y = scene.to_cell((x, y))
            x, y = int(x), int(y)
            assert 0 <= x < scene.width and 0 <= y < scene.height, f"{' '.join(argv)}: {text} is off the map"
            assert not occ[y, x], f"{' '.join(argv)}: waypoint {text} is on a blocked cell of {map_path}"
            checked += 1
    assert checked >= 6  # the Use section's plan, render and mmp_plan lines, two waypoints each


def python_folders(block: str):
    """The folders a README Python block writes: generate(kind, n, seed, FOLDER) and evaluate(..., out=FOLDER)."""
    out = set()
    for node in ast.walk(ast.parse(block)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id == "generate" and len(node.args) >= 4 and isinstance(node.args[3], ast.Constant):
                out.add(node.args[3].value)
            for kw in node.keywords:
                if node.func.id == "evaluate" and kw.arg == "out" and isinstance(kw.value, ast.Constant):
                    out.add(kw.value.value)
    return out


def test_the_cli_and_python_benchmark_blocks_write_different_folders():
    cli = {flag(argv, "--out") for argv in readme_benchmark_commands()} - {None}
    text = (REPO / "README.md").read_text()
    benchmarks = text[text.index("### Benchmarks") :]
    python = set().union(*(python_folders(b) for b in python_blocks(benchmarks)[:1]))
    assert "data/complexity" in cli and python, (cli, python)
    assert cli.isdisjoint(python), f"both write {sorted(cli & python)}"
