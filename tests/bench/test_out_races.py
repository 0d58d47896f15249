"""Commands beside a running benchmark on one --out, with real concurrent
`mmp` processes and a real loopback model server (docs/design.md 13.2):

- several `bench --resume` started at once on a new folder: one runs, every
  other one reads "in use" (never "holds no run to resume"), whenever it
  looks at the folder the first one is filling;
- `mmp report` during a run gives the reports of the queries finished so
  far, said to be of a run in progress, and the run's own reports at its
  end are the whole run's."""

import json
import subprocess
import sys
import textwrap
import threading

import pytest

from model_server import FakeModelServer, chat_reply
from run_helpers import SlowModel, mmp, model_flags, one_line_error, queries_done, start_mmp, wait_for

# A real `mmp` process that has imported what a bench imports, then waits for
# its cue (a file to appear) and runs the command: processes started one by
# one (a second each on a loaded 2-core machine) then look at the folder at
# the same moment, or at the moment the first run's cache appears in it.
GATED = textwrap.dedent(
    """
    import os, sys, time
    import mmp_astar.bench.run, mmp_astar.bench.results, mmp_astar.guidance.cache, mmp_astar.guidance.client
    from mmp_astar.cli.main import main
    cue = sys.argv[1]
    open(sys.argv[2], "w").close()  # ready
    while not os.path.exists(cue):
        time.sleep(0.0005)
    sys.exit(main(sys.argv[3:]))
    """
)


def gated(cue, ready, args):
    return subprocess.Popen(
        [sys.executable, "-c", GATED, str(cue), str(ready), *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=2, seed=3)


def test_racing_resume_starts_on_a_new_folder_read_in_use(tmp_path, dataset):
    out = tmp_path / "out"
    go = tmp_path / "go"
    with SlowModel(delay_s=0.3) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", out, "--resume"]
        # Three start together; three more start the moment the first run's
        # response cache appears in the folder, before its run.json.
        cues = [go] * 3 + [out / "responses.sqlite"] * 3
        procs = [gated(cue, tmp_path / f"ready{i}", flags) for i, cue in enumerate(cues)]
        assert wait_for(lambda: all((tmp_path / f"ready{i}").exists() for i in range(len(cues))), timeout=120)
        go.touch()
        results = [(p, *p.communicate(timeout=300)) for p in procs]
    started = [(p, err) for p, _, err in results if p.returncode == 0]
    assert len(started) == 1, [(p.returncode, err) for p, _, err in results]
    winner = started[0][0]
    for p, _, err in results:
        if p is not winner:
            text = one_line_error(subprocess.CompletedProcess(p.args, p.returncode, "", err))
            assert "in use by another mmp command" in text and f"pid {winner.pid}" in text, text
    assert queries_done(out) == 10


class HeldModel:
    """A loopback model server that answers the first ``free`` requests, then
    holds every other one until ``release()``: the run is surely still
    running while the test looks at it, however loaded the machine."""

    def __init__(self, free):
        self.free = free
        self.lock = threading.Lock()
        self.seen = 0
        self.gate = threading.Event()
        self.server = FakeModelServer(responder=self.respond)

    def respond(self, req):
        with self.lock:
            self.seen += 1
            held = self.seen > self.free
        if held:
            self.gate.wait(timeout=240)
        return chat_reply("Generated Path: [[50, 30]]")

    def release(self):
        self.gate.set()

    def __enter__(self):
        self.server.start()
        return self

    def __exit__(self, *exc):
        self.release()
        self.server.stop()


def test_report_during_a_run_reports_the_finished_queries_then_the_run_reports_them_all(tmp_path, dataset):
    out = tmp_path / "out"
    with HeldModel(free=2) as model:
        first = start_mmp("bench", "--dataset", dataset, *model_flags(model.server), "--out", out)
        assert wait_for(lambda: queries_done(out) >= 2, timeout=120), first.stderr.read() if first.poll() else ""
        report = mmp("report", out)
        during = (out / "report.md").read_text()
        still_running = first.poll() is None
        model.release()
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert still_running
    assert report.returncode == 0, report.stderr
    assert report.stdout.startswith("2 of 10 queries"), report.stdout
    assert "Run in progress: 2 of 10 queries had finished when this report was made." in during
    assert len({r["qid"] for r in _csv_rows(out)}) == 10
    final = (out / "report.md").read_text()
    assert "Run in progress" not in final and "Partial run" not in final  # the run's own, whole report
    summary = json.loads((out / "summary.json").read_text())
    again = mmp("report", out)
    assert again.returncode == 0 and again.stdout.startswith("10 of 10 queries"), again.stderr
    assert json.loads((out / "summary.json").read_text()) == summary


def test_report_before_any_query_of_a_run_has_finished_says_so(tmp_path, dataset):
    out = tmp_path / "out"
    with HeldModel(free=0) as model:
        first = start_mmp("bench", "--dataset", dataset, *model_flags(model.server), "--out", out)
        try:
            assert wait_for(lambda: model.seen >= 1, timeout=120)
            report = mmp("report", out)
            running = first.poll() is None
        finally:
            first.kill()
            first.communicate(timeout=60)
    assert running
    text = one_line_error(report)
    assert "a run is in progress" in text and f"pid {first.pid}, mmp bench" in text
    assert not (out / "report.md").exists()


def _csv_rows(out):
    import csv

    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))
