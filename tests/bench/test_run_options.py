"""``evaluate`` / ``estimate`` / ``RunOptions``: every field checked, type
and value, before anything is written; the Python messages name the keyword
(``force=True``), the CLI's the flag (``--force``); methods as a list of
names and Method objects, or as the grammar's text with its defaults
(``MethodNames``: where alpha and decay went from the run's options)."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

import mmp_astar
from mmp_astar.bench import RunOptions, evaluate
from mmp_astar.bench.estimate import estimate
from mmp_astar.bench.methods import MethodNames
from mmp_astar.guidance.planner import Method

from run_helpers import mmp

# Per field: values of a wrong type, then values of the right type out of its
# range (none for the free text fields and the switches). Every field is
# here: test_every_field_is_covered keeps this table complete.
BAD = {
    "llm": ([5, b"coarse", ["coarse"]], []),
    "vlm": ([5, b"clearance"], []),
    "out": ([b"x", 5, ["o"]], ["", "o\0x"]),
    "executor": ([1, None], ["ray", "Threads"]),
    "workers": (["2", 2.0, True, None], [0, -1, 257]),
    "scheduler": ([5, b"tcp://127.0.0.1:1"], []),
    "resume": (["no", 0, 1, None], []),
    "force": (["yes", 1], []),
    "strict": (["no", 0], []),
    "limit": (["2", 2.5, True], [0, -3]),
    "alpha_sweep": (["no", 1], []),
    "pareto": (["false"], []),
    "prompt": ([1], ["bogus"]),
    "include_size": (["no"], []),
    "llm_base_url": ([5], []),
    "vlm_base_url": ([5], []),
    "llm_key_env": ([5], []),
    "vlm_key_env": ([5], []),
    "cache": ([b"c.sqlite", 5], ["", "c\0x"]),
    "cache_mode": ([1, None], ["bogus", "off"]),
    "vlm_size": (["768", 768.0, None], [8, 5000]),
    "timeout": (["30", True], [0.0, -1.0, float("inf")]),
    "max_concurrency": (["4", 4.5], [0, 100_000]),
    "heuristic": ([1, None], ["bogus"]),
    "diagonal": ([1, True], ["bogus"]),
    "compat": ([1, None], ["bogus"]),
    "mode": ([1, None], ["bogus", "Fast"]),
    "max_failed_calls": (["0.1", None], [-0.1, 1.5, float("nan")]),
    "log_samples": ([True, None], ["all"]),
    "route_table": (["no", 1], []),
    "prices": (["1,2", [1, 2]], [{"gpu": (1, 2)}, {"llm": (-1, 1)}, {"llm": (1, float("inf"))}, {"llm": (1, 1e300)}]),
    "command": ([5, None], []),
    # Their values are the core's to refuse, in inflate's words (tests/test_bench_robot.py).
    "robot_radius": (["1", True], []),
    "inflation_radius": (["1", True], []),
    "cost_scaling_factor": (["1", True], []),
    "cost_travel_multiplier": (["1", True], []),
}


def test_every_field_is_covered():
    assert sorted(BAD) == sorted(RunOptions.names())


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=1, seed=7)


@pytest.mark.parametrize(
    "name,value",
    [(n, v) for n, (typed, ranged) in BAD.items() for v in typed + ranged],
    ids=lambda v: repr(v)[:20],
)
def test_a_bad_field_is_refused_naming_the_keyword_before_anything_is_written(
    tmp_path, dataset, name, value, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # out=5 made a folder "5" here, out=b"x" one named "b'x'"
    out = tmp_path / "o"
    keywords = {"out": out, name: value}
    with pytest.raises(mmp_astar.InputError) as caught:
        evaluate(dataset, "astar", **keywords)
    message = str(caught.value)
    assert "\n" not in message
    assert re.match(rf"{name}[=:]", message), message
    assert "--" not in message, message  # the keyword, not the CLI's flag
    assert not out.exists() and list(tmp_path.iterdir()) == []
    with pytest.raises(mmp_astar.InputError):  # the dry run refuses the same
        estimate(dataset, "astar", **keywords)
    with pytest.raises(mmp_astar.InputError):  # and the options as one value
        RunOptions(**keywords)


def test_numbers_of_any_numeric_type_are_stored_as_int_and_float(tmp_path, dataset):
    o = RunOptions(limit=np.int64(2), workers=np.int32(1), out=tmp_path / "o")
    assert (type(o.limit), type(o.workers)) == (int, int)
    assert type(MethodNames("mmp-astar", alpha=np.float32(0.5)).alpha) is float
    ev = evaluate(dataset, "astar", options=o)
    settings = json.loads((tmp_path / "o" / "run.json").read_text())["settings"]
    assert settings["limit"] == 2 and ev.total == 2


# The names' defaults: values of a wrong type, then of the right type out of range.
BAD_NAMES = {"alpha": (["0.5", True], [0.0, 1.5, float("nan")]), "decay": ([1, True], ["bogus"])}


@pytest.mark.parametrize(
    "name,value", [(n, v) for n, (typed, ranged) in BAD_NAMES.items() for v in typed + ranged], ids=repr
)
def test_a_bad_default_of_the_names_is_refused_naming_the_keyword(name, value):
    with pytest.raises(mmp_astar.InputError) as caught:
        MethodNames("mmp-astar", **{name: value})
    message = str(caught.value)
    assert "\n" not in message and re.match(rf"{name}[=:]", message) and "--" not in message, message


@pytest.mark.parametrize("name,value,named", [("alpha", 0.5, "mmp-astar@A"), ("decay", "progress", "mmp-astar/D")])
def test_alpha_and_decay_are_the_methods_not_the_runs(tmp_path, dataset, name, value, named):
    """The keywords alpha= / decay= went to the methods: one line says where,
    before anything is written, from every entry point that took them."""
    out = tmp_path / "o"
    said = f"give a Method({name}=...) or MethodNames(text, {name}=...)"
    for call, where in [
        (lambda: evaluate(dataset, "astar", out=out, **{name: value}), "evaluate()"),
        (lambda: estimate(dataset, "astar", **{name: value}), "estimate()"),
        (lambda: RunOptions(**{name: value}), "RunOptions"),
        (lambda: evaluate(dataset, "astar", options=RunOptions(), **{name: value}), "evaluate()"),
    ]:
        with pytest.raises(TypeError) as caught:
            call()
        assert str(caught.value) == f"{name} is set on the methods, not on {where}: name it ({named}), {said}"
    assert not out.exists()


def test_the_names_defaults_reach_each_method_and_run_json_as_the_flags_do(tmp_path, dataset):
    """MethodNames is what mmp bench --alpha / --decay hand on: the same
    methods, rows and run.json settings as the flags."""
    ev = evaluate(dataset, MethodNames("astar,mmp-astar,mmp-astar/wp2", alpha=0.5), limit=2, out=tmp_path / "py")
    assert [(m.name, m.alpha, m.decay) for m in ev.methods] == [
        ("astar", 1.0, "per-switch"),
        ("mmp-astar", 0.5, "per-switch"),  # the bare name keeps its name at another alpha, as the flag does
        ("mmp-astar@0.5/wp2", 0.5, "per-switch"),
    ]
    proc = mmp(
        "bench",
        "--dataset",
        dataset,
        "--methods",
        "astar,mmp-astar,mmp-astar/wp2",
        "--alpha",
        0.5,
        "--limit",
        2,
        "--out",
        tmp_path / "cli",
    )
    assert proc.returncode == 0, proc.stderr
    runs = [json.loads((tmp_path / d / "run.json").read_text()) for d in ("py", "cli")]
    named = ("methods", "alpha", "decay", "alpha_sweep", "pareto")
    assert [{k: r["settings"][k] for k in named} for r in runs] == 2 * [
        {
            "methods": ["astar", "mmp-astar", "mmp-astar@0.5/wp2"],
            "alpha": 0.5,
            "decay": None,
            "alpha_sweep": False,
            "pareto": False,
        }
    ]
    assert runs[0]["method_settings"] == runs[1]["method_settings"]
    keys = ("qid", "method", "alpha", "decay", "operations", "storage", "length")
    cli_rows = [json.loads(line) for line in (tmp_path / "cli" / "results.jsonl").read_text().splitlines()]
    assert [{k: r[k] for k in keys} for r in ev.rows] == [{k: r[k] for k in keys} for r in cli_rows if r.get("method")]
    progress = evaluate(dataset, MethodNames("astar,mmp-astar", decay="progress"), limit=1)
    assert [(m.name, m.alpha, m.decay) for m in progress.methods][1] == ("mmp-astar@0.7/progress", 0.7, "progress")


def test_the_python_messages_name_keywords_and_the_cli_flags(tmp_path, dataset):
    out = tmp_path / "o"
    evaluate(dataset, "astar", limit=1, out=out)
    with pytest.raises(mmp_astar.InputError, match=r"use resume=True to continue the run in it, or force=True"):
        evaluate(dataset, "astar", limit=1, out=out)
    with pytest.raises(mmp_astar.InputError, match=r"^resume=True and force=True are exclusive"):
        evaluate(dataset, "astar", limit=1, out=out, resume=True, force=True)
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 1, "--out", out)
    assert proc.returncode == 2 and "use --resume to continue the run in it, or --force" in proc.stderr
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 0, "--out", tmp_path / "p")
    assert proc.returncode == 2 and "--limit 0 must be >= 1" in proc.stderr, proc.stderr
    assert not (tmp_path / "p").exists()
    here = tmp_path / "here"
    here.mkdir()
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 1, "--out", "", cwd=here)
    assert proc.returncode == 2 and "--out '': a path is not empty" in proc.stderr, proc.stderr
    assert list(here.iterdir()) == []  # an empty --out was the working folder


def test_methods_take_a_list_of_names_and_method_objects(tmp_path, dataset):
    text = evaluate(dataset, "astar,mmp-astar@0.5,wastar:2", limit=2)
    listed = evaluate(dataset, ["astar", Method("mmp-astar@0.5", "mmp-astar", 0.5), "wastar:2"], limit=2)
    assert [m.name for m in listed.methods] == [m.name for m in text.methods] == ["astar", "mmp-astar@0.5", "wastar:2"]
    keys = ("qid", "method", "found", "length", "operations", "storage")
    assert [{k: r[k] for k in keys} for r in listed.rows] == [{k: r[k] for k in keys} for r in text.rows]
    paper = evaluate(dataset, (Method("mmp-astar", "mmp-astar"),), limit=1)  # the paper's defaults: A* added
    assert [m.name for m in paper.methods] == ["astar", "mmp-astar"]
    for methods, message in [
        ([Method("mine", "mmp-astar", 0.5)], "methods: Method(name='mine'"),
        ([Method("mmp-astar@0.5", "mmp-astar", 0.6)], "is not what its name says"),
        ([Method("mmp-astar", "mmp-astar", 0.9)], "is not what its name says"),  # mmp-astar is alpha 0.7
        (5, "methods=5: the method grammar's text, or a list of method names and Method objects, not int"),
        (["astar", 5], "methods: 5:"),
        ([], "methods lists no method"),
        (["bogus"], "unknown method 'bogus'"),
    ]:
        with pytest.raises(mmp_astar.InputError, match=message.replace("(", r"\(").replace("[", r"\[")):
            evaluate(dataset, methods, out=tmp_path / "q")
        assert not (tmp_path / "q").exists()


def test_an_out_path_of_either_kind_names_the_same_folder(tmp_path, dataset, monkeypatch):
    monkeypatch.chdir(tmp_path)
    evaluate(dataset, "astar", limit=1, out="a")
    evaluate(dataset, "astar", limit=1, out=Path("b"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]
    assert dataclasses.replace(RunOptions(), cache=Path("c.sqlite")).cache == "c.sqlite"
