"""The work under `mmp bench --robustness` and `mmp report` is the bench
layer's, usable from Python (docs/design.md section 9.2): its refusals name
the keywords, the command line's the flags."""

import json

import pytest

from mmp_astar.bench import evaluate, reports, robustness
from mmp_astar.errors import InputError

from run_helpers import mmp


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=1, seed=5)


def test_robustness_run_writes_its_table_and_refuses_a_full_folder_by_keyword(tmp_path, dataset):
    out = tmp_path / "rob"
    rob = robustness.run(str(dataset), "astar,llm-astar", out=str(out), limit=2, command="by hand")
    table = json.loads((out / "robustness.json").read_text())
    kinds, rates = robustness.ROBUSTNESS_KINDS, robustness.ROBUSTNESS_RATES
    # One row per kind, rate and method, the table returned the one written.
    assert len(table) == len(kinds) * len(rates) * 2 and table == json.loads(json.dumps(rob.table))
    assert {(t["kind"], t["rate"]) for t in table} == {(k, r) for k in kinds for r in rates}
    assert rob.queries == 2 and rob.report == out / "robustness.md"
    assert "Command: `by hand`" in rob.report.read_text()
    with pytest.raises(InputError) as err:
        robustness.run(str(dataset), "astar,llm-astar", out=str(out), limit=2)
    assert "use force=True" in str(err.value) and "--force" not in str(err.value)
    robustness.run(str(dataset), "astar,llm-astar", out=str(out), limit=1, force=True)
    assert len(json.loads((out / "robustness.json").read_text())) == len(table)


def test_robustness_without_a_folder_is_refused_in_one_line(dataset):
    with pytest.raises(InputError, match="give out"):
        robustness.run(str(dataset), out=None)
    proc = mmp("bench", "--dataset", dataset, "--robustness", "--limit", "1")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "give --out" in proc.stderr and "internal error" not in proc.stderr


def test_reports_rebuild_makes_the_run_reports_again(tmp_path, dataset):
    out = tmp_path / "run"
    evaluate(str(dataset), "astar,mmp-astar", out=str(out))
    first = (out / "report.md").read_text()
    summary = json.loads((out / "summary.json").read_text())
    (out / "report.md").unlink()
    (out / "summary.json").unlink()
    rebuilt = reports.rebuild(out)
    assert (rebuilt.done, rebuilt.total, rebuilt.notes) == (5, 5, [])
    assert json.loads((out / "summary.json").read_text()) == summary
    # The same report but for the line that names the machine it was made on.
    strip = lambda text: [line for line in text.splitlines() if not line.startswith("Machine:")]  # noqa: E731
    assert strip((out / "report.md").read_text()) == strip(first)
    with pytest.raises(InputError, match="no such folder"):
        reports.rebuild(tmp_path / "none")
