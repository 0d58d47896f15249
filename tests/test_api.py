"""The Python API under the CLI: ``mmp_astar.bench.evaluate`` (what `mmp bench`
does) and ``guidance.planner.plan_query`` (what `mmp plan` and every benchmark
query do), checked against the command and against single-method planners,
and the README's Python examples run as written."""

import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import mmp_astar
from mmp_astar.bench import evaluate
from mmp_astar.guidance.planner import Method, Planner, plan_query
from mmp_astar.maps import load_map

from run_helpers import mmp

REPO = Path(__file__).resolve().parents[1]
TIMING = ("search_ms", "model_ms", "guide_ms")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("api") / "complexity"
    proc = mmp("gen", "--kind", "complexity", "--per-level", 1, "--seed", 7, "--out", root)
    assert proc.returncode == 0, proc.stderr
    return root


def untimed(value):
    """A summary or rows without wall-clock fields (they differ between runs)."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if k not in TIMING}
    if isinstance(value, list):
        return [untimed(v) for v in value]
    return value


def test_evaluate_gives_what_mmp_bench_gives(tmp_path, dataset):
    methods = "astar,llm-astar,mmp-astar,wastar:1.5,llm-only"
    proc = mmp("bench", "--dataset", dataset, "--methods", methods, "--out", tmp_path / "cli")
    assert proc.returncode == 0, proc.stderr
    ev = evaluate(dataset, methods, out=tmp_path / "api")
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert untimed(ev.summary) == untimed(cli_summary)
    assert untimed(json.loads((tmp_path / "api" / "summary.json").read_text())) == untimed(cli_summary)
    cli_rows = [json.loads(line) for line in (tmp_path / "cli" / "results.jsonl").read_text().splitlines()]
    canon = lambda rows: sorted(json.dumps(r, sort_keys=True) for r in untimed(rows))  # noqa: E731
    assert canon(ev.rows) == canon(cli_rows)
    assert (ev.total, ev.finished, ev.carried, ev.failed) == (5, 5, 0, 0)
    assert [m.name for m in ev.methods] == methods.split(",")


def test_evaluate_without_out_writes_nothing(tmp_path, dataset, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ev = evaluate(dataset, "astar,mmp-astar", limit=2)
    assert list(tmp_path.iterdir()) == [] and ev.out is None
    again = evaluate(dataset, "astar,mmp-astar", limit=2, out=tmp_path / "o")
    assert untimed(ev.rows) == untimed(again.rows) and untimed(ev.summary) == untimed(again.summary)


def test_evaluate_refuses_bad_input_before_writing(tmp_path, dataset):
    for kwargs, message in [
        (dict(workers=0), "workers=0 must be within 1..256"),
        (dict(methods="mmp-astar@2"), "method 'mmp-astar@2': alpha 2 is outside (0, 1]"),
        (dict(executor="ray"), "executor='ray' is not one of threads, dask"),
        (dict(methods="wastar:inf"), "the weight inf is not a finite number"),
    ]:
        with pytest.raises(mmp_astar.InputError, match=re.escape(message)):
            evaluate(dataset, out=tmp_path / "o", **kwargs)
    assert not (tmp_path / "o").exists()


def bfs_length(occupancy, start, goal):
    """Steps of a shortest 4-connected path over the free cells (True = blocked): A*'s length with --diagonal never."""
    from collections import deque

    h, w = occupancy.shape
    seen = {start: 0}
    todo = deque([start])
    while todo:
        x, y = todo.popleft()
        if (x, y) == goal:
            return seen[(x, y)]
        for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if 0 <= nx < w and 0 <= ny < h and not occupancy[ny, nx] and (nx, ny) not in seen:
                seen[(nx, ny)] = seen[(x, y)] + 1
                todo.append((nx, ny))
    return None


def test_evaluate_takes_one_run_options_and_keywords_replace_its_fields(tmp_path, dataset):
    from mmp_astar.bench import RunOptions, load_dataset

    options = RunOptions(limit=2, heuristic="manhattan", diagonal="never")
    ev = evaluate(dataset, "astar", options=options, out=tmp_path / "o")
    items = {it.qid: it for it in load_dataset(str(dataset))}
    assert ev.total == 2 and len(ev.rows) == 2
    for row in ev.rows:
        it = items[row["qid"]]
        assert row["length"] == bfs_length(it.scene.occupancy, tuple(it.start), tuple(it.goal))
    settings = json.loads((tmp_path / "o" / "run.json").read_text())["settings"]
    assert (settings["limit"], settings["heuristic"], settings["diagonal"]) == (2, "manhattan", "never")
    again = evaluate(dataset, "astar", options=options, limit=3, diagonal="always")  # keywords replace fields
    assert (again.total, again.out, options.limit, options.diagonal) == (3, None, 2, "never")
    assert any(r["length"] != int(r["length"]) for r in again.rows)  # diagonal steps: sqrt(2) each


def test_run_options_refuse_a_bad_value_in_one_line_and_name_the_keyword(tmp_path, dataset):
    from mmp_astar.bench import RunOptions

    for kwargs, message in [
        (dict(workers=0), "workers=0 must be within 1..256"),
        (dict(max_failed_calls=float("nan")), "max_failed_calls=nan must be within 0..1"),
        (dict(max_concurrency=0), "max_concurrency=0 must be within 1..1024"),
        (dict(limit=0), "limit=0 must be >= 1"),
        (dict(vlm_size=8), "vlm_size=8 must be within 16..4096"),
        (dict(log_samples="all"), "log_samples='all' is not one of off, on, full"),
        (dict(scheduler="tcp://127.0.0.1:8786"), "scheduler needs executor='dask'"),
        (dict(prices={"gpu": (1, 2)}), "prices: unknown stage 'gpu'"),
    ]:
        with pytest.raises(mmp_astar.InputError, match=re.escape(message)):
            RunOptions(**kwargs)
        with pytest.raises(mmp_astar.InputError, match=re.escape(message)):
            evaluate(dataset, options=RunOptions(), out=tmp_path / "o", **kwargs)
    assert not (tmp_path / "o").exists()
    with pytest.raises(TypeError, match=re.escape("evaluate() got an unexpected keyword argument 'limits'")):
        evaluate(dataset, limits=2)
    with pytest.raises(TypeError, match="options must be a RunOptions"):
        evaluate(dataset, options={"limit": 2})


def test_evaluate_shows_its_documented_keywords():
    import inspect

    params = inspect.signature(evaluate).parameters
    assert list(params)[:2] == ["dataset", "methods"] and params["methods"].default == "astar,llm-astar,mmp-astar"
    for name, default in [("llm", None), ("vlm", None), ("out", None), ("executor", "threads"), ("workers", 1)]:
        assert params[name].kind is inspect.Parameter.KEYWORD_ONLY and params[name].default == default
    assert (params["resume"].default, params["cache_mode"].default, params["max_failed_calls"].default) == (
        False,
        "rw",
        0.1,
    )
    assert "options" in params


class CountingLLM:
    """An LLM slot that proposes fixed waypoints and counts its calls."""

    name = "counting"

    def __init__(self, waypoints):
        self.waypoints, self.calls = waypoints, 0

    def propose(self, scene, start, goal):
        from mmp_astar.guidance.stages import Proposal

        self.calls += 1
        return Proposal(list(self.waypoints))


def test_plan_query_is_each_method_on_one_guidance():
    scene = load_map(str(REPO / "examples" / "demo_scene.json"))
    start, goal = scene.queries[0].start, scene.queries[0].goal
    llm = CountingLLM([(20, 5), (40, 20)])
    methods = [
        Method("astar", "astar"),
        Method("llm-astar", "llm-astar"),
        Method("mmp-astar@0.7", "mmp-astar", alpha=0.7, decay="per-switch"),
        Method("wastar:2", "wastar", weight=2.0),
    ]
    results = plan_query(scene, start, goal, methods, (llm, "none"), {"diagonal": "always"})
    assert llm.calls == 1  # one guidance for every method
    assert [r.method for r in results] == ["astar", "llm-astar", "mmp-astar@0.7", "wastar:2"]
    # Each equals what a planner of that one method, or the plain search, gives.
    alone = {
        "astar": Planner(method="astar").plan(scene, start, goal).search,
        "llm-astar": Planner(method="llm-astar", llm=CountingLLM(llm.waypoints)).plan(scene, start, goal).search,
        "mmp-astar@0.7": Planner(method=methods[2], llm=CountingLLM(llm.waypoints), vlm="none")
        .plan(scene, start, goal)
        .search,
        "wastar:2": mmp_astar.search(scene, start, goal, weight=2.0, mode="reference"),  # plan_query's mode
    }
    for r in results:
        a = alone[r.method]
        assert (r.search.operations, r.search.storage, r.search.path) == (a.operations, a.storage, a.path), r.method
    assert results[2].alpha == 0.7 and results[1].alpha == 1.0 and results[1].vlm == "none"


def python_blocks(markdown: str):
    return re.findall(r"```python\n(.*?)```", markdown, re.S)


def test_the_readmes_python_examples_run(tmp_path):
    blocks = python_blocks((REPO / "README.md").read_text())
    assert len(blocks) >= 3
    for i, block in enumerate(blocks):
        proc = subprocess.run(
            [sys.executable, "-c", block],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
            env={**__import__("os").environ, "MMP_REPO": str(REPO)},
        )
        assert proc.returncode == 0, f"README python block {i + 1}:\n{block}\n{proc.stderr}"


def readme_use_commands():
    """The shell lines of the README's Use section (its indented `mmp` / `mmp_plan` lines)."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Use") : text.index("From Python:")]
    lines = [line.strip() for line in section.splitlines() if line.startswith(("    mmp ", "    mmp_plan "))]
    return [shlex.split(line.split("  #")[0]) for line in lines]


def test_the_readmes_use_commands_run_on_the_shipped_examples(tmp_path):
    import shutil

    from run_helpers import mmp

    shutil.copytree(REPO / "examples", tmp_path / "examples")
    mmp_plan = os.environ.get("MMP_PLAN") or shutil.which("mmp_plan", path=os.path.dirname(sys.executable))
    commands = readme_use_commands()
    assert len(commands) >= 8
    for argv in commands:
        if argv[0] == "mmp_plan":
            if mmp_plan is None:
                pytest.skip("mmp_plan is not installed beside this Python")
            proc = subprocess.run([mmp_plan, *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        else:
            proc = mmp(*argv[1:], cwd=tmp_path, timeout=300)
        assert proc.returncode == 0, f"{' '.join(argv)}:\n{proc.stderr}"
    assert (tmp_path / "plan.png").read_bytes().startswith(b"\x89PNG") and (tmp_path / "vlm.png").exists()


def readme_benchmark_commands():
    """The `mmp` lines of the README's Benchmarks section, continuation lines joined."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("### Benchmarks") : text.index("The same from Python:")]
    joined = section.replace("\\\n", " ")
    lines = [line.strip() for line in joined.splitlines() if line.startswith("    mmp ")]
    return [shlex.split(line.split("  #")[0]) for line in lines]


@pytest.mark.cluster  # one of its lines starts a Dask LocalCluster: orchestration, run once (not under ASan)
def test_the_readmes_benchmark_commands_run_in_order(tmp_path):
    """Top to bottom as written. The hosted model is a loopback server that a
    user's config file names as the openai endpoint (the key comes from the
    environment, as for a real study); Dask is skipped only where it is not
    installed outside CI."""
    from run_helpers import SlowModel, mmp

    commands = readme_benchmark_commands()
    assert [argv[1] for argv in commands[:2]] == ["gen", "bench"] and commands[-1][1] == "report"
    with SlowModel() as model:
        config = tmp_path / "config.toml"
        config.write_text(f'[providers.openai]\nbase_url = "{model.server.base_url}"\n')
        env = {**os.environ, "MMP_CONFIG": str(config), "OPENAI_API_KEY": "sk-readme-test"}
        for argv in commands:
            if "dask" in argv and importlib.util.find_spec("distributed") is None and not os.environ.get("CI"):
                continue
            before = len(model.server.chat_requests)
            proc = mmp(*argv[1:], cwd=tmp_path, timeout=600, env=env)
            assert proc.returncode == 0, f"{' '.join(argv)}:\n{proc.stderr}"
            if "--dry-run" in argv:
                assert len(model.server.chat_requests) == before  # it sends nothing
    assert (tmp_path / "runs" / "m" / "report.md").exists() and (tmp_path / "runs" / "c" / "summary.json").exists()
