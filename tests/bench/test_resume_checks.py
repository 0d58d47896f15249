"""`--resume` refuses the same folders in the run and in its dry run
(docs/design.md section 13): both make the checks of bench/resume.py, so a
folder the run would refuse is never estimated as if it could continue, and
one the run continues is never refused by the estimate. Each mismatch kind
is made by hand on a real run's folder; the Python API's messages name the
keywords, the command line's name the flags and the files that differ."""

import json
import os
import shutil

import pytest

from mmp_astar.bench import evaluate
from mmp_astar.bench.estimate import estimate
from mmp_astar.errors import InputError

from run_helpers import mmp, rows_of

METHODS = "astar,mmp-astar"


@pytest.fixture(scope="module")
def source(complexity_set):
    return complexity_set(per_level=1, seed=5)  # 5 queries, one per level


def tree(path):
    """Every file under ``path`` with its bytes (the lock file aside, which the
    run takes and frees): what a command changed."""
    out = {}
    for base, _, files in os.walk(path):
        for name in files:
            if name == ".mmp.lock":
                continue
            p = os.path.join(base, name)
            with open(p, "rb") as f:
                out[p] = f.read()
    return out


def started(tmp_path, source, methods=METHODS):
    """A dataset of its own and a run of it whose earlier session finished 3 of its 5 queries."""
    dataset = tmp_path / "data"
    shutil.copytree(source, dataset)
    out = tmp_path / "run"
    evaluate(str(dataset), methods, out=str(out))
    kept = [r for r in rows_of(out) if r["index"] < 3]
    (out / "results.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in kept))
    return dataset, out


def edit_json(path, change):
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


def rows_at(alpha, decay):
    def change(out):
        rows = rows_of(out)
        for r in rows:
            if r["method"] == "mmp-astar":
                r.update(alpha=alpha, decay=decay)
        (out / "results.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))

    return change


def made_before(out):
    """As a version before the paper's defaults wrote it: no method_settings or
    route_table in run.json, its mmp-astar rows at the earlier 0.9 / normalised."""
    edit_json(out / "run.json", lambda d: (d.pop("method_settings"), d["settings"].pop("route_table")))
    rows_at(0.9, "normalised")(out)


def query_moved(dataset, name="level_2/query_1.json"):
    def change(doc):
        doc["start"] = [doc["start"][0] + 1, doc["start"][1]]

    edit_json(dataset / name, change)


# kind -> (what is changed: on the dataset, on the folder, or this session's keywords; what the refusal says)
MISMATCHES = {
    "another setting": (None, None, dict(heuristic="manhattan"), 'heuristic was "euclidean", now "manhattan"'),
    "other methods": (None, None, dict(methods="astar,llm-astar"), "methods was"),
    "a query file changed": (query_moved, None, {}, "dataset: level_2/query_1.json changed in "),
    "a query file added": (
        lambda d: shutil.copy(d / "level_1" / "query_1.json", d / "level_1" / "query_2.json"),
        None,
        {},
        "dataset: level_1/query_2.json added in ",
    ),
    "a query file removed": (
        lambda d: os.remove(d / "level_5" / "query_1.json"),
        None,
        {},
        "level_5/query_1.json removed",
    ),
    "rows ran another setting": (
        None,
        rows_at(0.5, "per-switch"),
        {},
        "its mmp-astar rows ran at alpha 0.5, per-switch",
    ),
    "made before the paper's defaults": (
        None,
        made_before,
        {},
        "its mmp-astar rows ran at alpha 0.9, normalised, this run's mmp-astar is alpha 0.7, per-switch",
    ),
}


@pytest.mark.parametrize("kind", sorted(MISMATCHES))
def test_the_run_and_its_dry_run_refuse_the_same_folders(kind, tmp_path, source):
    on_dataset, on_folder, keywords, says = MISMATCHES[kind]
    dataset, out = started(tmp_path, source)
    if on_dataset is not None:
        on_dataset(dataset)
    if on_folder is not None:
        on_folder(out)
    methods = keywords.pop("methods", METHODS)
    before = tree(out)
    refusals = []
    for call in (estimate, evaluate):
        with pytest.raises(InputError) as err:
            call(str(dataset), methods, out=str(out), resume=True, **keywords)
        refusals.append(str(err.value))
        assert tree(out) == before  # nothing written, nothing removed
    dry, run = refusals
    assert dry == run
    assert says in run and "\n" not in run
    assert run.startswith("resume=True: ")  # the Python API names its keyword, not the flag


def test_both_continue_a_folder_of_a_version_that_recorded_fewer_settings(tmp_path, source):
    # Made before mode and route_table were recorded: the run fills in what that
    # version did (reference, no table without a guide) and continues; so must the estimate.
    dataset, out = started(tmp_path, source, methods="astar,wastar:1.5")
    edit_json(out / "run.json", lambda d: (d["settings"].pop("mode"), d["settings"].pop("route_table")))
    est = estimate(str(dataset), "astar,wastar:1.5", out=str(out), resume=True)
    ev = evaluate(str(dataset), "astar,wastar:1.5", out=str(out), resume=True)
    assert (est.done, est.to_run) == (3, 2) == (ev.carried, ev.finished)


def test_the_command_line_names_the_flag_and_the_files_that_differ(tmp_path, source):
    dataset, out = started(tmp_path, source)
    query_moved(dataset)
    moved = tmp_path / "moved"
    dataset.rename(moved)
    for extra in (("--dry-run",), ()):
        proc = mmp("bench", "--dataset", moved, "--methods", METHODS, "--out", out, "--resume", *extra)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert proc.stderr.startswith("mmp: error: --resume: "), proc.stderr
        assert "dataset: level_2/query_1.json changed" in proc.stderr
        assert f"the earlier session read {dataset.resolve()}, this one {moved.resolve()}" in proc.stderr
        assert "use the same settings, or another --out" in proc.stderr
