"""MovingAI conventions: an octile .map/.scen is searched with no corner
cutting unless --diagonal says otherwise, and a .scen's optimal lengths
are checked against A* (docs/design.md sections 3.2, 4 and 10).

The reference lengths here come from an independent Dijkstra (networkx) on
the same cells with the MovingAI rule, written to 8 decimals as the
benchmark files are; one entry is deliberately wrong (+5)."""

import json
import math
import random
import subprocess
from pathlib import Path

import networkx as nx
import pytest

from mmp_astar.bench.datasets import load_dataset
from mmp_astar.bench.results import check_row
from mmp_astar.bench.run import evaluate
from mmp_astar.errors import InputError
from mmp_astar.maps import REFERENCE_TOLERANCE, load_map, reference_mismatch

from repo_paths import REPO
from run_helpers import mmp, mmp_plan_binary

W, H = 18, 13
WRONG = 3  # the entry whose length is off by +5


def grid_of(seed: int):
    """A W x H map, about 30% blocked (True), seeded."""
    rnd = random.Random(seed)
    return [[rnd.random() < 0.3 for _ in range(W)] for _ in range(H)]


def graph(blocked, corner_cut: bool) -> nx.Graph:
    """8-connected cells, steps 1 and sqrt 2; without ``corner_cut`` a
    diagonal needs both cells beside it free (the MovingAI rule)."""
    g = nx.Graph()
    free = [(x, y) for y in range(H) for x in range(W) if not blocked[y][x]]
    g.add_nodes_from(free)
    for x, y in free:
        for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
            nx_, ny = x + dx, y + dy
            if not (0 <= nx_ < W and 0 <= ny < H) or blocked[ny][nx_]:
                continue
            if dx and dy and not corner_cut and (blocked[y][nx_] or blocked[ny][x]):
                continue
            g.add_edge((x, y), (nx_, ny), weight=math.sqrt(2) if dx and dy else 1.0)
    return g


def write_map(path: Path, blocked) -> None:
    rows = ["".join("@" if b else "." for b in row) for row in blocked]
    path.write_text(f"type octile\nheight {H}\nwidth {W}\nmap\n" + "\n".join(rows) + "\n")


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    """room.map and room.scen: 10 queries in the largest region, one of them
    (the 'cut' one) shorter when corners may be cut; entry WRONG is +5."""
    folder = tmp_path_factory.mktemp("movingai")
    for seed in range(100):
        blocked = grid_of(seed)
        strict, loose = graph(blocked, False), graph(blocked, True)
        region = sorted(max(nx.connected_components(strict), key=len))
        rnd = random.Random(seed)
        pairs, cut = [], None
        for _ in range(400):
            s, t = rnd.sample(region, 2)
            d = nx.dijkstra_path_length(strict, s, t)
            if d < 6 or (s, t) in [(a, b) for a, b, _ in pairs]:
                continue
            if cut is None and nx.dijkstra_path_length(loose, s, t) < d - 0.1:
                cut = len(pairs)
                pairs.append((s, t, d))
            elif len(pairs) < (9 if cut is None else 10):  # room for the corner-cutting one
                pairs.append((s, t, d))
            if cut is not None and len(pairs) == 10:
                break
        if cut is not None and len(pairs) == 10 and cut != WRONG:
            break
    else:
        pytest.fail("no seed gave a map with a corner-cutting query")
    write_map(folder / "room.map", blocked)
    lines = ["version 1"]
    for i, ((sx, sy), (gx, gy), d) in enumerate(pairs):
        length = d + 5 if i == WRONG else d
        lines.append(f"0\troom.map\t{W}\t{H}\t{sx}\t{sy}\t{gx}\t{gy}\t{length:.8f}")
    (folder / "room.scen").write_text("\n".join(lines) + "\n")
    return dict(folder=folder, scen=folder / "room.scen", map=folder / "room.map", pairs=pairs, cut=cut)


def test_the_scene_carries_its_format_convention(scenario):
    assert load_map(scenario["scen"]).diagonal_convention == "no-corner-cut"
    assert load_map(scenario["map"]).diagonal_convention == "no-corner-cut"
    assert load_map(REPO / "examples" / "demo_scene.json").diagonal_convention == "always"
    items = load_dataset(str(scenario["scen"]))
    assert [it.reference_length for it in items] == pytest.approx(
        [d + 5 if i == WRONG else d for i, (_, _, d) in enumerate(scenario["pairs"])], abs=1e-8
    )


def test_default_search_matches_every_reference_length(scenario):
    ev = evaluate(str(scenario["scen"]), "astar")  # no diagonal given: the dataset's convention
    rows = [r for r in ev.rows if r["method"] == "astar"]
    assert len(rows) == 10
    for i, (r, (_, _, d)) in enumerate(zip(rows, scenario["pairs"])):
        assert r["valid"] and abs(r["length"] - d) <= REFERENCE_TOLERANCE, (i, r["length"], d)
        assert r["reference_check"] == ("mismatch" if i == WRONG else "match"), i
    assert [r["qid"] for r in ev.reference_mismatches] == [f"q{WRONG}"]


def test_mmp_bench_reports_the_wrong_entry(scenario, tmp_path):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", scenario["scen"], "--methods", "astar,wastar:2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "1 A* lengths differ from the scenario's optimal length" in proc.stderr
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert all(isinstance(r["reference_length"], float) for r in rows)
    checks = {r["qid"]: r["reference_check"] for r in rows if r["method"] == "astar"}
    assert checks == {f"q{i}": "mismatch" if i == WRONG else "match" for i in range(10)}
    assert all(r["reference_check"] == "" for r in rows if r["method"] != "astar")  # not optimal: not compared
    assert json.loads((out / "run.json").read_text())["settings"]["diagonal"] == "no-corner-cut"
    report = (out / "report.md").read_text()
    assert "## Reference lengths" in report and "10 A* rows compared" in report and "1 mismatch." in report
    wrong = [line for line in report.splitlines() if line.startswith(f"| q{WRONG} |")]
    assert len(wrong) == 1 and "-5.000000" in wrong[0], report
    assert "reference_length" in (out / "results.csv").read_text().splitlines()[0]
    # mmp report rebuilds the same section from the stream.
    (out / "report.md").unlink()
    assert mmp("report", out).returncode == 0
    assert (out / "report.md").read_text().count(f"| q{WRONG} |") == 1


def test_mmp_bench_honours_diagonal_always(scenario, tmp_path):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", scenario["scen"], "--methods", "astar", "--diagonal", "always", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "differ from the scenario" not in proc.stderr
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert all(r["reference_check"] == "" for r in rows)  # another rule: nothing compared
    cut = rows[scenario["cut"]]
    assert cut["length"] < scenario["pairs"][scenario["cut"]][2] - 0.1  # corners were cut
    assert json.loads((out / "run.json").read_text())["settings"]["diagonal"] == "always"
    assert "## Reference lengths" not in (out / "report.md").read_text()


def plan(*args):
    proc = mmp("plan", "--method", "astar", *args)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_mmp_plan_reports_a_mismatch_and_a_match(scenario):
    scen = scenario["scen"]
    text = plan("--map", scen, "--query-index", WRONG)
    assert "reference length: MISMATCH" in text
    good = 0 if WRONG else 1
    assert f"reference length: {scenario['pairs'][good][2]:.8g}, A* " in plan("--map", scen, "--query-index", good)
    doc = json.loads(plan("--map", scen, "--query-index", WRONG, "--json"))
    assert doc["diagonal"] == "no-corner-cut" and doc["reference_check"] == "mismatch"
    assert doc["reference_length"] == pytest.approx(scenario["pairs"][WRONG][2] + 5, abs=1e-8)
    doc = json.loads(plan("--map", scen, "--query-index", good, "--json"))
    assert doc["reference_check"] == "match"


def test_mmp_plan_honours_diagonal_always(scenario):
    scen, cut = scenario["scen"], scenario["cut"]
    reference = scenario["pairs"][cut][2]
    doc = json.loads(plan("--map", scen, "--query-index", cut, "--json", "--diagonal", "always"))
    assert doc["diagonal"] == "always" and doc["length"] < reference - 0.1
    assert doc["reference_check"] == ""  # not the rule the length assumes
    text = plan("--map", scen, "--query-index", cut, "--diagonal", "always")
    assert "not compared" in text and "MISMATCH" not in text
    default = json.loads(plan("--map", scen, "--query-index", cut, "--json"))
    assert abs(default["length"] - reference) <= REFERENCE_TOLERANCE
    # A .map alone (no reference) follows the same convention; a .json map keeps always.
    (s, g, _) = scenario["pairs"][cut]
    ends = ("--start", f"{s[0]},{s[1]}", "--goal", f"{g[0]},{g[1]}")
    doc = json.loads(plan("--map", scenario["map"], *ends, "--json"))
    assert doc["diagonal"] == "no-corner-cut" and "reference_length" not in doc
    assert abs(doc["length"] - reference) <= REFERENCE_TOLERANCE
    demo = json.loads(plan("--map", REPO / "examples" / "demo_scene.json", "--json"))
    assert demo["diagonal"] == "always"


def test_help_shows_the_defaults():
    for command in ("plan", "bench"):
        text = "".join(mmp(command, "--help").stdout.split())  # argparse wraps at hyphens too
        assert (
            "auto(default:euclideaninreferencemode" in text
            and "Default:themap'sconvention,no-corner-cutforMovingAI" in text
        )


def test_manhattan_is_not_compared(scenario):
    ev = evaluate(str(scenario["scen"]), "astar", heuristic="manhattan")
    assert all(r["reference_check"] == "" for r in ev.rows)


def test_row_schema_takes_the_reference_length():
    base = dict(qid="q0", index=0, group="g", query="q0", method="astar", guide_operations=0, model_ms=0.0)
    base.update(found=True, valid=True, length=1.0, operations=1, storage=1, search_ms=0.1)
    for value in (9.41421356, 3, ""):
        check_row({**base, "reference_length": value, "reference_check": "match"}, "here")
    check_row(base, "here")  # rows written before the field
    for value in ([1.0], None, "9.4", True):
        with pytest.raises(InputError, match="reference_length"):
            check_row({**base, "reference_length": value}, "here")


def test_tolerance():
    assert not reference_mismatch(9.41421356, 9.414213562373095)
    assert reference_mismatch(9.4144, 9.4142) and reference_mismatch(float("nan"), 1.0)


def test_mmp_plan_binary_follows_the_map_convention(scenario):
    binary = mmp_plan_binary()

    def run(*args):
        proc = subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    cut = scenario["cut"]
    reference = scenario["pairs"][cut][2]
    doc = run("--map", scenario["scen"], "--query-index", cut)
    assert doc["diagonal"] == "no-corner-cut" and abs(doc["length"] - doc["optimal_length"]) <= REFERENCE_TOLERANCE
    assert abs(doc["length"] - reference) <= REFERENCE_TOLERANCE
    doc = run("--map", scenario["scen"], "--query-index", cut, "--diagonal", "always")
    assert doc["diagonal"] == "always" and doc["length"] < reference - 0.1
    assert run("--map", REPO / "examples" / "demo_scene.json")["diagonal"] == "always"
    usage = subprocess.run([binary, "--help"], capture_output=True, text=True, timeout=60).stdout
    assert "--heuristic auto" in usage and "--mode reference" in usage and "no-corner-cut for" in usage
