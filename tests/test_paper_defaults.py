"""The method ``mmp-astar`` is the paper's by default (SPEC section 5, design.md section 5.7):
alpha 0.7 (the paper's Sec. 4.1) with the per-switch decay alpha^k (its Algorithm 1) in
``Planner``, ``plan_query``, ``evaluate``, ``mmp plan``, ``mmp bench`` and ``mmp_plan``. Each is
checked against the core search called directly with alpha=0.7, decay="per-switch" written
out here (not the code's defaults), on queries where the earlier defaults (0.9 / normalised in
the pipeline, alpha 1 in mmp_plan) search differently. Also: the record names the decay beside
alpha; the offline guide's route table is opt-in; two names of one setting run once; a resume
of a run made under the earlier default refuses in one line instead of mixing the two.
"""

import functools
import json
import subprocess
from pathlib import Path

import pytest

import mmp_astar
from mmp_astar.bench.methods import PARETO_METHODS, parse_methods
from mmp_astar.guidance.llm import GivenWaypoints
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.oracles import OracleLLM
from mmp_astar.guidance.planner import Method, Planner, plan_query
from test_compat import mmp_plan_binary

from run_helpers import mmp, rows_of

# mmp plan and mmp bench search in reference mode (the library's default is fast).
search = functools.partial(mmp_astar.search, mode="reference")
PAPER = {"alpha": 0.7, "decay": "per-switch"}  # the paper's Sec. 4.1 and Algorithm 1
EARLIER = {"alpha": 0.9, "decay": "normalised"}  # the pipeline's default before
DEMO = str(Path(mmp_astar.demo_scene_path()))
# Two waypoints on the demo scene's route: k = 0, 1, 2 weigh 1, alpha, alpha^2 per-switch but
# 1, alpha^(1/2), alpha under normalised, so every setting below searches differently.
WAYPOINTS = [(30, 40), (70, 10)]
WAYPOINTS_TEXT = "30,40;70,10"


def bench(dataset, out, methods, *flags):
    """``mmp bench`` (run_helpers.mmp: its main() as its process runs it)."""
    return mmp("bench", "--dataset", dataset, "--methods", methods, "--out", out, *flags)


def counts(r):
    """What a search did, from a SearchResult or a JSON record."""
    get = (lambda k: r[k]) if isinstance(r, dict) else (lambda k: getattr(r, k))
    return (get("found"), get("operations"), get("storage"), round(get("length"), 9))


@pytest.fixture(scope="module")
def demo():
    scene = mmp_astar.load_map(DEMO)
    q = scene.queries[0]
    paper = search(scene, q.start, q.goal, waypoints=WAYPOINTS, **PAPER)
    # The test can only fail on the earlier defaults where they search differently.
    for other in (EARLIER, {"alpha": 1.0, "decay": "per-switch"}):
        assert counts(search(scene, q.start, q.goal, waypoints=WAYPOINTS, **other)) != counts(paper)
    return scene, q.start, q.goal, paper


def test_planner_without_alpha_searches_at_the_papers_setting(demo):
    scene, start, goal, paper = demo
    res = Planner(method="mmp-astar", llm=GivenWaypoints(WAYPOINTS), vlm="none").plan(scene, start, goal)
    assert counts(res.search) == counts(paper) and res.search.path == paper.path
    doc = res.to_dict()
    assert (doc["alpha"], doc["decay"]) == (0.7, "per-switch")
    # A Method named without an alpha is the paper's too (plan_query, as mmp plan --compare runs it).
    (via,) = plan_query(scene, start, goal, [Method("mmp-astar", "mmp-astar")], (GivenWaypoints(WAYPOINTS), "none"))
    assert counts(via.search) == counts(paper) and (via.alpha, via.decay) == (0.7, "per-switch")


def test_the_record_names_the_decay_beside_alpha(demo):
    scene, start, goal, _ = demo
    guide = (GivenWaypoints(WAYPOINTS), "none")
    methods = [
        Method("astar", "astar"),
        Method("llm-astar", "llm-astar"),
        Method("m", "mmp-astar", 0.9, decay="progress"),
    ]
    astar, llm, mmp_ = plan_query(scene, start, goal, methods, guide)
    assert [(r.to_dict()["alpha"], r.to_dict()["decay"]) for r in (astar, llm, mmp_)] == [
        (1.0, "per-switch"),
        (1.0, "per-switch"),
        (0.9, "progress"),
    ]
    direct = search(scene, start, goal, waypoints=WAYPOINTS, alpha=0.9, decay="progress")
    assert counts(mmp_.search) == counts(direct)


def test_mmp_plan_without_alpha_is_the_papers_and_says_so(demo):
    scene, start, goal, paper = demo
    proc = mmp("plan", "--map", DEMO, "--waypoints", WAYPOINTS_TEXT, "--vlm", "none", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert counts(doc) == counts(paper) and doc["path"] == [list(p) for p in paper.path]
    assert (doc["alpha"], doc["decay"]) == (0.7, "per-switch")
    # A named setting is searched and recorded as named.
    proc = mmp(
        "plan",
        "--map",
        DEMO,
        "--waypoints",
        WAYPOINTS_TEXT,
        "--vlm",
        "none",
        "--json",
        "--alpha",
        "0.9",
        "--decay",
        "normalised",
    )
    doc = json.loads(proc.stdout)
    earlier = search(scene, start, goal, waypoints=WAYPOINTS, **EARLIER)
    assert counts(doc) == counts(earlier) and (doc["alpha"], doc["decay"]) == (0.9, "normalised")
    # The text output says the setting beside the target list.
    text = mmp("plan", "--map", DEMO, "--waypoints", WAYPOINTS_TEXT, "--vlm", "none").stdout
    assert "target list used (mmp-astar, alpha 0.7, per-switch)" in text


def test_mmp_plan_binary_without_alpha_is_the_papers(demo):
    scene, start, goal, paper = demo
    binary = mmp_plan_binary()
    proc = subprocess.run(
        [binary, "--map", DEMO, "--waypoints", WAYPOINTS_TEXT, "--mode", "reference"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert counts(doc) == counts(paper) and doc["path"] == [list(p) for p in paper.path]
    assert (doc["alpha"], doc["decay"]) == (0.7, "per-switch")
    # LLM-A* is a named setting there too.
    llm = json.loads(
        subprocess.run(
            [binary, "--map", DEMO, "--waypoints", WAYPOINTS_TEXT, "--alpha", "1", "--mode", "reference"],
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout
    )
    assert counts(llm) == counts(search(scene, start, goal, waypoints=WAYPOINTS, alpha=1.0))
    usage = subprocess.run([binary, "--help"], capture_output=True, text=True, timeout=60).stdout
    assert "Defaults: --alpha 0.7 and --decay per-switch" in usage


@pytest.mark.parametrize("command", ["plan", "bench"])
def test_help_says_the_papers_default(command):
    text = " ".join(mmp(command, "--help").stdout.split())
    assert "default 0.7, the paper's" in text and "default per-switch" in text
    assert "default 0.9" not in text and "default normalised" not in text


def _oracle_rows(rows, dataset_items):
    """Each mmp-astar row beside the core search called directly on its query with
    the oracle's waypoints at the paper's setting."""
    out = []
    for r in rows:
        if r.get("method") != "mmp-astar":
            continue
        it = dataset_items[r["qid"]]
        wps = OracleLLM("exact", 0.0).propose(it.scene, it.start, it.goal).waypoints
        assert wps, "the query needs waypoints to tell the settings apart"
        direct = search(it.scene, it.start, it.goal, waypoints=wps, **PAPER)
        earlier = search(it.scene, it.start, it.goal, waypoints=wps, **EARLIER)
        out.append((r, direct, earlier))
    return out


@pytest.fixture(scope="module")
def items(dataset_path):
    from mmp_astar.bench.datasets import load_dataset

    return {it.qid: it for it in load_dataset(str(dataset_path))[:6]}


def test_evaluate_without_alpha_searches_at_the_papers_setting(dataset_path, items):
    from mmp_astar.bench import evaluate

    ev = evaluate(dataset_path, "astar,mmp-astar", llm="oracle:exact:0", vlm="none", limit=6)
    checked = _oracle_rows(ev.rows, items)
    assert len(checked) == 6
    for r, direct, _ in checked:
        assert (r["alpha"], r["decay"]) == (0.7, "per-switch")
        assert (r["operations"], r["storage"], round(r["length"], 9)) == counts(direct)[1:]
    # The queries tell the settings apart (else the test could not fail on the earlier default).
    assert any(counts(d) != counts(e) for _, d, e in checked)


def test_mmp_bench_without_alpha_runs_and_records_the_papers_setting(dataset_path, items, tmp_path):
    out = tmp_path / "run"
    proc = bench(dataset_path, out, "astar,mmp-astar", "--llm", "oracle:exact:0", "--vlm", "none", "--limit", "6")
    assert proc.returncode == 0, proc.stderr
    checked = _oracle_rows(rows_of(out), items)
    assert len(checked) == 6
    for r, direct, _ in checked:
        assert (r["alpha"], r["decay"]) == (0.7, "per-switch")
        assert (r["operations"], r["storage"], round(r["length"], 9)) == counts(direct)[1:]
    assert any(counts(d) != counts(e) for _, d, e in checked)
    run = json.loads((out / "run.json").read_text())
    assert run["method_settings"]["mmp-astar"] == {
        "kind": "mmp-astar",
        "alpha": 0.7,
        "decay": "per-switch",
        "weight": 1.0,
        "guide_waypoint_count": None,
    }
    assert run["method_settings"]["astar"]["decay"] == ""
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["mmp-astar"]["overall"]["alpha"], summary["mmp-astar"]["overall"]["decay"]) == (0.7, "per-switch")
    md = (out / "report.md").read_text()
    assert "| mmp-astar | 0.7 | per-switch |" in md and "| astar | 1 | - |" in md


# ------------------------------------------------------------------ one setting, one name


def test_two_spellings_of_one_setting_run_once_under_the_first():
    notes = []
    methods = parse_methods(
        "astar,mmp-astar,mmp-astar@0.7/per-switch,mmp-astar@0.9/normalised", alpha=0.7, sweep=False, notes=notes
    )
    assert [m.name for m in methods] == ["astar", "mmp-astar", "mmp-astar@0.9/normalised"]
    assert notes == ["mmp-astar@0.7/per-switch is mmp-astar (alpha 0.7, per-switch): run once, as mmp-astar"]
    # Under --alpha 0.9 --decay normalised the plain name is that setting, and its explicit name merges into it.
    notes = []
    methods = parse_methods(
        "mmp-astar,mmp-astar@0.9/normalised", alpha=0.9, sweep=False, decay="normalised", notes=notes
    )
    assert [(m.name, m.alpha, m.decay) for m in methods] == [("mmp-astar@0.9/normalised", 0.9, "normalised")]
    assert notes == []  # one name, one setting: nothing to say


def test_the_pareto_preset_holds_each_setting_once():
    methods = parse_methods("", alpha=0.7, sweep=False, pareto=True)
    settings = [
        (m.kind, m.alpha, m.weight, m.decay if m.kind == "mmp-astar" else "", m.guide_waypoint_count, m.ring, m.block)
        for m in methods
    ]
    assert len(set(settings)) == len(settings) and len({m.name for m in methods}) == len(methods)
    by_name = {m.name: (m.alpha, m.decay) for m in methods if m.kind == "mmp-astar" and m.guide_waypoint_count is None}
    # The paper's setting and the one measured better, each once, side by side.
    assert by_name["mmp-astar"] == (0.7, "per-switch")
    assert by_name["mmp-astar@0.9/normalised"] == (0.9, "normalised")
    assert list(by_name.values()).count((0.7, "per-switch")) == 1
    # The same settings the preset swept before, written out by hand.
    expected = {(a, "normalised") for a in (0.5, 0.7, 0.9, 1.0)} | {
        (a, d) for a in (0.5, 0.7, 0.9) for d in ("progress", "per-switch")
    }
    assert set(by_name.values()) == expected
    # The user's spelling of a preset setting runs once, as the preset names it.
    notes = []
    again = parse_methods(
        "mmp-astar@0.7/per-switch,mmp-astar@0.9/normalised", alpha=0.7, sweep=False, pareto=True, notes=notes
    )
    assert [m.name for m in again] == [m.name for m in methods]
    assert notes == ["mmp-astar@0.7/per-switch is mmp-astar (alpha 0.7, per-switch): run once, as mmp-astar"]
    assert PARETO_METHODS.startswith("astar,")


def test_mmp_bench_runs_two_spellings_once_and_says_so(dataset_path, tmp_path):
    out = tmp_path / "run"
    proc = bench(dataset_path, out, "astar,mmp-astar,mmp-astar@0.7/per-switch", "--limit", "2")
    assert proc.returncode == 0, proc.stderr
    assert {r["method"] for r in rows_of(out)} == {"astar", "mmp-astar"} and len(rows_of(out)) == 4
    assert "note: mmp-astar@0.7/per-switch is mmp-astar (alpha 0.7, per-switch): run once, as mmp-astar" in proc.stderr


# ------------------------------------------------------------------ the route table is opt-in


def test_the_route_table_is_off_by_default_and_on_by_flag(demo):
    scene, start, goal, _ = demo
    off = CoarseGuide().propose(scene, start, goal)
    on = CoarseGuide(route_table=True).propose(scene, start, goal)
    # Off: the map's build is the labelling and the edges only; the route is an A* over the nodes.
    assert off.guide_build_operations == off.stats["cells_labelled"] + off.stats["edges"]
    assert "coarse pops" in off.note and "route-table reads" in on.note
    assert on.guide_build_operations > off.guide_build_operations
    plain = json.loads(mmp("plan", "--map", DEMO, "--json").stdout)
    table = json.loads(mmp("plan", "--map", DEMO, "--json", "--route-table").stdout)
    assert plain["guide_build_operations"] == off.guide_build_operations
    assert table["guide_build_operations"] == on.guide_build_operations
    # The text output shows the map's build either way.
    for flags in ((), ("--route-table",)):
        lines = mmp("plan", "--map", DEMO, *flags).stdout.splitlines()
        assert "map build" in lines[1]
        build = (on if flags else off).guide_build_operations
        assert lines[2].startswith("mmp-astar") and str(build) in lines[2].split()
    bad = mmp("plan", "--map", DEMO, "--route-table", "--llm", "none")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--route-table" in bad.stderr


def test_mmp_bench_route_table_flag(dataset_path, tmp_path):
    runs = {}
    for name, flags in (("off", ()), ("on", ("--route-table",))):
        out = tmp_path / name
        proc = bench(dataset_path, out, "astar,mmp-astar", "--limit", "3", *flags)
        assert proc.returncode == 0, proc.stderr
        runs[name] = (
            {r["qid"]: r for r in rows_of(out) if r["method"] == "mmp-astar"},
            json.loads((out / "run.json").read_text()),
        )
    (off, off_run), (on, on_run) = runs["off"], runs["on"]
    assert (off_run["settings"]["route_table"], on_run["settings"]["route_table"]) == (False, True)
    for qid, r in off.items():
        assert 0 < r["guide_build_operations"] < on[qid]["guide_build_operations"]
    bad = bench(dataset_path, tmp_path / "bad", "astar", "--route-table")
    assert bad.returncode == 2 and "--route-table" in bad.stderr and not (tmp_path / "bad").exists()


# ------------------------------------------------------------------ resume of a run made before


def _as_made_before(out, methods_alpha):
    """The folder as the version before this change wrote it: no route_table or
    method_settings in run.json, and each mmp-astar row at the earlier default."""
    run = json.loads((out / "run.json").read_text())
    del run["settings"]["route_table"]
    del run["method_settings"]
    (out / "run.json").write_text(json.dumps(run))
    lines = []
    for r in rows_of(out):
        if r.get("method") == "mmp-astar" and methods_alpha:
            r.update(alpha=0.9, decay="normalised")
        lines.append(json.dumps(r, sort_keys=True))
    (out / "results.jsonl").write_text("\n".join(lines) + "\n")


def test_resume_of_a_run_made_under_the_earlier_default_refuses_in_one_line(dataset_path, tmp_path):
    out = tmp_path / "run"
    flags = ("bench", "--dataset", dataset_path, "--methods", "astar,mmp-astar", "--limit", "3", "--out", out)
    assert mmp(*flags).returncode == 0
    _as_made_before(out, methods_alpha=True)
    # An earlier session that finished 2 of 3 queries.
    kept = [r for r in rows_of(out) if r["index"] < 2]
    (out / "results.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in kept))
    before = (out / "results.jsonl").read_bytes()
    for extra in ((), ("--route-table",)):
        proc = mmp(*flags, "--resume", *extra)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert "its mmp-astar rows ran at alpha 0.9, normalised" in proc.stderr
        assert "this run's mmp-astar is alpha 0.7, per-switch" in proc.stderr and "Traceback" not in proc.stderr
        assert (out / "results.jsonl").read_bytes() == before


def test_resume_of_an_earlier_run_keeps_its_route_table(dataset_path, tmp_path):
    out = tmp_path / "run"
    flags = ("bench", "--dataset", dataset_path, "--methods", "astar,llm-astar", "--limit", "3", "--out", out)
    assert mmp(*flags, "--route-table").returncode == 0
    _as_made_before(out, methods_alpha=False)
    kept = [r for r in rows_of(out) if r["index"] < 2]
    (out / "results.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in kept))
    # Made when the guide built its table by default: continuing without it would mix the two.
    proc = mmp(*flags, "--resume")
    assert proc.returncode == 2 and "route_table was true, now false" in proc.stderr, proc.stderr
    proc = mmp(*flags, "--resume", "--route-table")
    assert proc.returncode == 0, proc.stderr
    rows = rows_of(out)
    assert len(rows) == 6 and len({r["guide_build_operations"] for r in rows if r["method"] == "llm-astar"}) >= 1
    # A run without a guide (no route table either way) resumes as it is.
    plain = tmp_path / "plain"
    pflags = ("bench", "--dataset", dataset_path, "--methods", "astar,wastar:1.5", "--limit", "2", "--out", plain)
    assert mmp(*pflags).returncode == 0
    _as_made_before(plain, methods_alpha=False)
    assert mmp(*pflags, "--resume").returncode == 0
