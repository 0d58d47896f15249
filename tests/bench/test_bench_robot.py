"""`mmp bench --robot-radius ...` (docs/design.md section 14.4): every map of
the dataset inflated as `mmp plan` inflates it, every method searching its
travel costs; rows give ``cost`` and ``clearance`` beside ``length``, checked
against this file's independent sources (a Dijkstra over Nav2's formula
written out in test_plan_costs.py, brute-force distances); run.json records
the robot, a resume with another is refused, the reports show the columns; a
query whose start or goal is in the inflated zone is skipped with its reason
and the run goes on. Real `mmp` processes where the CLI is what is tested.
"""

from __future__ import annotations

import csv
import json
import math
import pickle

import numpy as np
import pytest

import mmp_astar
from mmp_astar.bench import evaluate
from mmp_astar.bench.datasets import load_dataset
from mmp_astar.bench.methods import parse_methods
from mmp_astar.bench.query import plan_item
from mmp_astar.bench.tasks import QueryTask, build_stages, planner_spec, run_task
from mmp_astar.robot import Robot

from reference_costs import dijkstra, nav2_costs, path_cost
from run_helpers import mmp, rows_of

RADIUS, BAND, SCALING = 1.5, 4.0, 0.5
ROBOT = ["--robot-radius", RADIUS, "--inflation-radius", BAND, "--cost-scaling-factor", SCALING]
METHODS = "astar,wastar:1.5,llm-astar,mmp-astar,corridor,corridor:1/ring1/block3,llm-only"
# Two rooms and a wall at x = 20 with a door of rows 8..14: a robot of
# radius 1.5 passes its middle; (19, 4) lies against the wall (clearance 1).
QUERIES = {
    "through_door": ((4, 9), (36, 11)),
    "corner_to_corner": ((3, 3), (37, 20)),
    "back_again": ((35, 4), (5, 19)),
    "at_the_wall": ((19, 4), (36, 11)),
}


def query_file(start, goal):
    return {
        "range_x": [0, 41],
        "range_y": [0, 24],
        "horizontal_barriers": [[12, 4, 12], [16, 28, 36]],
        "vertical_barriers": [[20, 0, 7], [20, 15, 24]],
        "start": list(start),
        "goal": list(goal),
    }


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("robot") / "rooms"
    (root / "rooms").mkdir(parents=True)
    for name, (start, goal) in QUERIES.items():
        (root / "rooms" / f"{name}.json").write_text(json.dumps(query_file(start, goal)))
    return root


def bench(*args, status=0):
    proc = mmp("bench", *args)
    assert proc.returncode == status, proc.stderr
    return proc


def occupancy(dataset, name="through_door"):
    return np.asarray(mmp_astar.load_map(str(dataset / "rooms" / f"{name}.json")).occupancy)


def clearance_of(occ, path):
    """The least distance from a path cell's centre to a blocked cell's, by brute force."""
    ys, xs = np.nonzero(occ)
    return min(math.sqrt(float(np.min((xs - x) ** 2 + (ys - y) ** 2))) for x, y in path)


@pytest.fixture(scope="module")
def run(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("robot-run") / "out"
    proc = bench("--dataset", dataset, "--methods", METHODS, *ROBOT, "--out", out)
    return out, proc


def test_rows_give_the_paths_cost_and_clearance(dataset, run):
    out, proc = run
    rows = rows_of(out)
    occ = occupancy(dataset)
    costs, _, _ = nav2_costs(occ, 1.0, RADIUS, BAND, k=SCALING)
    by = {}
    for r in rows:
        by.setdefault(r["query"], {})[r["method"]] = r
    for name in ("through_door", "corner_to_corner", "back_again"):
        start, goal = QUERIES[name]
        want = dijkstra(occ, costs, start, goal, "always")
        astar = by[name]["astar"]
        assert astar["valid"] and astar["cost"] == pytest.approx(want, rel=1e-5)
        assert astar["cost"] > astar["length"]  # the band costs more than the length
        for method, r in by[name].items():
            assert "cost" in r and "clearance" in r
            if method == "llm-only":  # a polyline: no cells to read them from
                assert r["cost"] == r["clearance"] == ""
                continue
            assert r["valid"], (name, method)
            assert r["cost"] >= astar["cost"] - 1e-9  # A* is optimal on the costs
            assert r["clearance"] > RADIUS  # never inside the robot's radius
    assert by["through_door"]["corridor:1/ring1/block3"]["corridor_fallback"] is False
    assert by["through_door"]["corridor:1/ring1/block3"]["cost"] == pytest.approx(by["through_door"]["astar"]["cost"])


def test_a_query_in_the_inflated_zone_is_skipped_with_its_reason(run):
    out, proc = run
    rows = rows_of(out)
    bad = [r for r in rows if r["query"] == "at_the_wall"]
    assert len(bad) == 1 and bad[0]["reason"] == "start in the inflated zone"
    assert bad[0]["error"] == (
        "start (19, 4) is inside the robot's inflated zone: its clearance 1 cells is within the robot radius 1.5 cells"
    )
    assert {r["query"] for r in rows if not r.get("error")} == {"through_door", "corner_to_corner", "back_again"}
    assert "3 of 4 queries ran, 1 skipped" in proc.stderr
    report = (out / "report.md").read_text()
    assert "start in the inflated zone" in report


def test_run_json_and_the_reports_record_the_robot(run):
    out, proc = run
    settings = json.loads((out / "run.json").read_text())["settings"]
    assert settings["robot"] == {
        "robot_radius": RADIUS,
        "inflation_radius": BAND,
        "cost_scaling_factor": SCALING,
        "cost_travel_multiplier": 2.0,
    }
    report = (out / "report.md").read_text()
    assert "Robot: radius 1.5, inflation radius 4, cost scaling factor 0.5, cost travel multiplier 2" in report
    header = next(line for line in report.splitlines() if line.startswith("| method | operation ratio"))
    assert "| path cost (geo) | least clearance (mean / least) |" in header
    astar = next(line for line in report.splitlines() if line.startswith("| astar |"))
    assert len(astar.split("|")) == len(header.split("|"))
    assert "| 100.0 | " in astar
    with open(out / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    columns = list(table[0])
    assert columns[columns.index("length") + 1 : columns.index("length") + 3] == ["cost", "clearance"]
    html = (out / "report.html").read_text()
    assert "<th>cost</th><th>least clearance</th>" in html
    summary = json.loads((out / "summary.json").read_text())
    assert summary["astar"]["overall"]["cost_geo"] == pytest.approx(100.0)
    assert summary["astar"]["overall"]["clearance_min"] > RADIUS
    assert "cost %" in proc.stdout and "clearance" in proc.stdout
    # mmp report rebuilds the same report from the run's own files.
    before = report
    rebuilt = mmp("report", out)
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert (out / "report.md").read_text().split("Machine:")[1] == before.split("Machine:")[1]


def test_a_run_without_a_robot_is_as_before(dataset, tmp_path):
    out = tmp_path / "plain"
    bench("--dataset", dataset, "--methods", "astar,corridor", "--out", out)
    rows = rows_of(out)
    assert all("cost" not in r and "clearance" not in r for r in rows)
    assert json.loads((out / "run.json").read_text())["settings"]["robot"] is None
    report = (out / "report.md").read_text()
    assert "Robot:" not in report and "path cost" not in report
    from mmp_astar.bench.reports import CSV_COLUMNS

    with open(out / "results.csv", newline="") as fh:
        assert next(csv.reader(fh)) == CSV_COLUMNS
    assert not any(r.get("error") for r in rows)  # (19, 4) is free on the map itself


def test_resume_with_other_robot_settings_is_refused(dataset, tmp_path):
    out = tmp_path / "o"
    bench("--dataset", dataset, "--methods", "astar", *ROBOT, "--out", out)
    stream = (out / "results.jsonl").read_bytes()
    band = ["--inflation-radius", BAND]
    for extra, said in [
        (["--robot-radius", RADIUS, *band, "--cost-scaling-factor", 2], "robot cost_scaling_factor was 0.5, now 2.0"),
        (["--robot-radius", 1, *band, "--cost-scaling-factor", SCALING], "robot robot_radius was 1.5, now 1.0"),
        ([], "robot was {"),
    ]:
        proc = bench("--dataset", dataset, "--methods", "astar", *extra, "--out", out, "--resume", status=2)
        assert said in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr
        assert (out / "results.jsonl").read_bytes() == stream
    # The same robot goes on, and keeps the query in the zone as it was (an input problem is final).
    proc = bench("--dataset", dataset, "--methods", "astar", *ROBOT, "--out", out, "--resume")
    assert (out / "results.jsonl").read_bytes() == stream and "(4 from the earlier session)" in proc.stdout


@pytest.mark.parametrize(
    "flags",
    [
        ["--inflation-radius", "2"],
        ["--cost-scaling-factor", "1", "--cost-travel-multiplier", "3"],
        ["--robot-radius", "2", "--inflation-radius", "1"],
        ["--robot-radius", "-1", "--inflation-radius", "1"],
        ["--robot-radius", "nan"],
        ["--robot-radius", "1", "--inflation-radius", "2", "--cost-scaling-factor", "-3"],
        ["--robot-radius", "1", "--inflation-radius", "2", "--cost-travel-multiplier", "1e7"],
        ["--robot-radius", "1", "--inflation-radius", "2", "--compat", "llm-astar"],
    ],
)
def test_bad_robot_flags_get_mmp_plans_line(dataset, tmp_path, flags):
    """The same check as `mmp plan` (robot.check_robot): the same one line, exit 2, nothing written."""
    out = tmp_path / "o"
    proc = bench("--dataset", dataset, "--methods", "astar", *flags, "--out", out, status=2)
    query = ["--map", str(dataset / "rooms" / "through_door.json"), "--method", "astar"]
    plan = mmp("plan", *query, *flags)
    assert plan.returncode == 2
    assert proc.stderr == plan.stderr and proc.stderr.count("\n") == 1, (proc.stderr, plan.stderr)
    assert not out.exists()


def test_strict_and_robustness_and_the_dry_run(dataset, tmp_path):
    out = tmp_path / "o"
    proc = bench("--dataset", dataset, "--methods", "astar", *ROBOT, "--out", out, "--strict", status=2)
    assert "--strict: rooms/at_the_wall: start (19, 4) is inside the robot's inflated zone" in proc.stderr
    assert not out.exists()
    proc = bench("--dataset", dataset, *ROBOT, "--robustness", "--out", out, status=2)
    assert proc.stderr == "mmp: error: --robustness plans on the maps' occupancy: drop --robot-radius\n"
    proc = bench("--dataset", dataset, "--methods", "astar,mmp-astar", *ROBOT, "--dry-run")
    assert "1 skipped (no call), start in the inflated zone 1" in proc.stdout, proc.stdout


def test_the_python_api_takes_the_robot_as_keywords(dataset, tmp_path):
    ev = evaluate(dataset, "astar", robot_radius=RADIUS, inflation_radius=BAND, cost_scaling_factor=SCALING)
    done = [r for r in ev.rows if not r.get("error")]
    assert len(done) == 3 and all(isinstance(r["cost"], float) for r in done)
    assert ev.failed == 1
    out = tmp_path / "o"
    with pytest.raises(mmp_astar.InputError, match=r"^robot_radius must be a finite number >= 0, got -1$"):
        evaluate(dataset, "astar", robot_radius=-1.0, inflation_radius=1.0, out=out)
    with pytest.raises(mmp_astar.InputError, match=r"^inflation_radius need robot_radius \(the inflation"):
        evaluate(dataset, "astar", inflation_radius=1.0, out=out)
    with pytest.raises(mmp_astar.InputError, match=r"^compat='llm-astar' takes no costs .*: drop robot_radius$"):
        evaluate(dataset, "astar", robot_radius=1.0, inflation_radius=2.0, compat="llm-astar", out=out)
    assert not out.exists()


def test_every_method_plans_on_the_robots_costs(dataset):
    """Each method's path, read back from its PlanResult: its cost recomputed
    from the formula's costs, its clearance by brute force, every cell outside
    the robot's radius; the same rows from a task that travelled pickled (a
    Dask worker inflates the map itself)."""
    items = [it for it in load_dataset(str(dataset)) if it.name != "at_the_wall"]
    robot = Robot(RADIUS, BAND, SCALING)
    methods = parse_methods(METHODS)
    spec = planner_spec(methods, diagonal="always")
    stages = build_stages(spec)
    options = dict(heuristic="euclidean", diagonal="always", compat="off", mode="reference")
    for it in items:
        occ = np.asarray(it.scene.occupancy)
        costs, _, _ = nav2_costs(occ, 1.0, RADIUS, BAND, k=SCALING)
        rows, results = plan_item(it, methods, stages, options, robot)
        for row, res in zip(rows, results):
            if res.search is None:
                continue
            path = [tuple(p) for p in res.search.path]
            assert row["cost"] == pytest.approx(path_cost(occ, costs, "always", path), rel=1e-5)
            assert row["clearance"] == pytest.approx(clearance_of(occ, path), rel=1e-6)
            assert all(math.isfinite(costs[y, x]) for x, y in path)
        task = QueryTask.of(it, methods, options, spec, "off", robot)
        here, there = run_task(task, stages), run_task(pickle.loads(pickle.dumps(task)))
        keys = ("method", "found", "valid", "length", "cost", "clearance", "operations", "storage")
        assert [{k: r[k] for k in keys} for r in there.rows] == [{k: r[k] for k in keys} for r in here.rows]
