"""`mmp bench` at scale (docs/design.md section 13), with real processes: the driver
killed with SIGKILL and resumed, SIGTERM, a Dask LocalCluster whose worker is
killed, an external `dask scheduler` / `dask worker` cluster in another
working directory, a canary API key, the cluster-wide concurrency bound,
and datasets with queries that cannot be planned."""

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mmp_astar.bench.datasets import load_dataset
from mmp_astar.bench.methods import parse_methods

from run_helpers import SlowModel, endpoint_flags, mmp, model_flags, queries_done, rows_of, start_mmp, wait_for

if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    import distributed  # in CI the dask extra is part of the set-up: a skip would hide every test here
else:
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")

# Orchestration in many processes: not rerun under the sanitized extension (scripts/test.sh).
pytestmark = pytest.mark.cluster

TIMING = ("search_ms", "model_ms", "guide_ms")
CANARY = "sk-canary-7f3a9c1e5b2d4086aa17"


def canonical(rows):
    """Rows without their timings, in a fixed order: what must match between runs."""
    return sorted(json.dumps({k: v for k, v in r.items() if k not in TIMING}, sort_keys=True) for r in rows)


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """A generated complexity set: 10 queries on 101 x 61 maps."""
    return complexity_set(per_level=2, seed=3)


# ------------------------------------------------------------------ bad queries


@pytest.fixture()
def mixed_folder(tmp_path, dataset):
    folder = tmp_path / "mixed" / "g"
    folder.mkdir(parents=True)
    good = json.loads((dataset / "level_1" / "query_1.json").read_text())
    (folder / "a_good.json").write_text(json.dumps(good))
    blocked = dict(good, start=[0, 0])  # the border is blocked
    (folder / "b_blocked.json").write_text(json.dumps(blocked))
    (folder / "c_truncated.json").write_text(json.dumps(good)[:40])
    (folder / ".hidden.json").write_text("not json")  # never read as a query
    return folder.parent


def test_bad_queries_are_rows_not_fatal(tmp_path, mixed_folder):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", mixed_folder, "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = rows_of(out)
    by_qid = {}
    for r in rows:
        by_qid.setdefault(r["qid"], []).append(r)
    assert sorted(by_qid) == ["g/a_good", "g/b_blocked", "g/c_truncated"]
    assert len(by_qid["g/a_good"]) == 3 and not any(r.get("error") for r in by_qid["g/a_good"])
    (blocked,), (truncated,) = by_qid["g/b_blocked"], by_qid["g/c_truncated"]
    assert blocked["reason"] == "start blocked" and "(0, 0)" in blocked["error"]
    assert truncated["reason"] == "malformed file" and "\n" not in truncated["error"]
    md = (out / "report.md").read_text()
    assert "2 of 3 queries gave no result" in md
    assert "| start blocked | 1 |" in md and "| malformed file | 1 |" in md
    assert "skipped" in proc.stderr.splitlines()[-1]


def test_strict_stops_at_the_first_bad_query(tmp_path, mixed_folder):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", mixed_folder, "--out", out, "--strict")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "g/b_blocked" in proc.stderr
    assert not out.exists()  # nothing was written, no empty folder left


def test_a_folder_without_queries_is_one_line_error(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "x.json").write_text(
        json.dumps({"range_x": [0, 10], "range_y": [0, 10], "horizontal_barriers": [], "vertical_barriers": []})
    )
    proc = mmp("bench", "--dataset", tmp_path / "d", "--out", tmp_path / "out")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ nothing lost


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path, dataset):
    with SlowModel(delay_s=0.15) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server)]
        whole = mmp(*flags, "--out", tmp_path / "whole")
        assert whole.returncode == 0, whole.stderr
        requests_whole = len(model.server.chat_requests)

        out = tmp_path / "killed"
        proc = start_mmp(*flags, "--out", out)
        assert wait_for(lambda: queries_done(out) >= 3), proc.stderr.read() if proc.poll() else "no rows"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        partial = queries_done(out)
        assert 3 <= partial < 10
        before = len(model.server.chat_requests)

        resumed = mmp(*flags, "--out", out, "--resume")
        assert resumed.returncode == 0, resumed.stderr
        rows = rows_of(out)
        # Every query exactly once, each with all its rows, equal to the whole run.
        qids = [r["qid"] for r in rows]
        assert len(set(qids)) == 10 and len(rows) == 30
        assert canonical(rows) == canonical(rows_of(tmp_path / "whole"))
        # Finished queries were not asked again; replies cached before the kill were reused.
        assert len(model.server.chat_requests) - before <= 10 - partial
        assert requests_whole == 10
    # The report is rebuilt from the stream, also by `mmp report`.
    assert (out / "report.md").read_text().count("| mmp-astar |") >= 1
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr


def test_resume_refuses_other_settings(tmp_path, dataset):
    out = tmp_path / "out"
    assert mmp("bench", "--dataset", dataset, "--out", out, "--limit", 3).returncode == 0
    proc = mmp("bench", "--dataset", dataset, "--out", out, "--limit", 3, "--resume", "--alpha", "0.5")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "alpha was null, now 0.5" in proc.stderr
    again = mmp("bench", "--dataset", dataset, "--out", out, "--limit", 3, "--resume", "--workers", 2)
    assert again.returncode == 0, again.stderr  # the executor's size is not a setting of the rows
    assert len(rows_of(out)) == 9


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_keeps_finished_rows_and_says_how_to_resume(tmp_path, dataset, sig, status):
    with SlowModel(delay_s=0.3) as model:
        out = tmp_path / "out"
        proc = start_mmp("bench", "--dataset", dataset, *model_flags(model.server), "--out", out)
        assert wait_for(lambda: queries_done(out) >= 2)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == status
    assert "--resume" in err.strip().splitlines()[-1]
    done = queries_done(out)
    assert 2 <= done < 10 and len(rows_of(out)) == 3 * done


def test_partial_report(tmp_path, dataset):
    out = tmp_path / "out"
    assert mmp("bench", "--dataset", dataset, "--out", out, "--limit", 4).returncode == 0
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    # As a kill leaves it: two whole queries and a torn line.
    (out / "results.jsonl").write_text("".join(lines[:6]) + lines[6][:20])
    proc = mmp("report", out)
    assert proc.returncode == 0, proc.stderr
    assert "Partial run: 2 of 4 queries finished" in (out / "report.md").read_text()


# ------------------------------------------------------------------ Dask


def test_threads_and_dask_give_identical_rows(tmp_path, dataset):
    assert mmp("bench", "--dataset", dataset, "--out", tmp_path / "t", "--workers", 2).returncode == 0
    proc = mmp("bench", "--dataset", dataset, "--out", tmp_path / "d", "--executor", "dask", "--workers", 2)
    assert proc.returncode == 0, proc.stderr
    assert canonical(rows_of(tmp_path / "d")) == canonical(rows_of(tmp_path / "t"))
    assert json.loads((tmp_path / "d" / "run.json").read_text())["executor"] == "dask"


def test_killing_a_worker_loses_no_query(tmp_path, dataset):
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
        SlowModel(delay_s=0.25) as model,
    ):
        pids = list(client.run(os.getpid).values())
        out = tmp_path / "out"
        proc = start_mmp(
            "bench",
            "--dataset",
            dataset,
            *model_flags(model.server),
            "--out",
            out,
            "--executor",
            "dask",
            "--scheduler",
            cluster.scheduler_address,
        )
        assert wait_for(lambda: queries_done(out) >= 1)
        os.kill(pids[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
    rows = rows_of(out)
    assert sorted({r["qid"] for r in rows}) == sorted({r["qid"] for r in rows}) and len(rows) == 30
    assert len({r["qid"] for r in rows}) == 10 and not any(r.get("error") for r in rows)


def _processes_of_session(sid):
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if os.getsid(int(entry.name)) == sid:
                    alive.append(int(entry.name))
            except (ProcessLookupError, PermissionError):
                pass
    return alive


def _children():
    """{pid: (parent pid, command line)} of every process."""
    table = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            table[int(entry.name)] = (int(stat.rsplit(")", 1)[1].split()[1]), cmdline)
    return table


def _a_worker_is_starting(driver_pid):
    """A multiprocessing child (a Dask worker) below the driver, at any depth."""
    table = _children()
    for pid, (ppid, cmdline) in table.items():
        if b"multiprocessing.spawn" in cmdline:
            while ppid in table and ppid != driver_pid:
                ppid = table[ppid][0]
            if ppid == driver_pid:
                return True
    return False


def _cluster_session(driver_pid):
    """The session of the driver's LocalCluster host (its child running
    mmp_astar.bench.local_cluster), once it exists."""
    for pid, (ppid, cmdline) in _children().items():
        if ppid == driver_pid and b"mmp_astar.bench.local_cluster" in cmdline:
            return os.getsid(pid)
    return None


@pytest.mark.parametrize("moment", ["start-up", "mid-run"])
def test_ctrl_c_at_a_terminal_prints_no_worker_traceback(tmp_path, dataset, moment):
    """Ctrl-C goes to the terminal's whole foreground process group. Dask's
    worker processes used to be in it, and each printed a KeyboardInterrupt
    traceback while the driver closed them anyway."""
    with SlowModel(delay_s=0.3) as model:
        out = tmp_path / "out"
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", out]
        proc = start_mmp(*flags, "--executor", "dask", "--workers", 2, terminal_group=True)
        if moment == "start-up":
            # The workers are importing: where the tracebacks came from.
            assert wait_for(lambda: _a_worker_is_starting(proc.pid), timeout=60)
            time.sleep(0.3)
        else:
            assert wait_for(lambda: queries_done(out) >= 2, timeout=120)
        sid = _cluster_session(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1].startswith("mmp: interrupted"), err
    if moment == "mid-run":
        done = queries_done(out)
        assert 2 <= done < 10 and len(rows_of(out)) == 3 * done
    # The driver closed its cluster: no process of the cluster's session is left.
    assert sid is None or wait_for(lambda: not _processes_of_session(sid), timeout=30)


def test_sigterm_to_every_process_of_the_run_says_one_line(tmp_path, dataset):
    """A batch system ending a job (SLURM, a Kubernetes pod) sends SIGTERM to
    every process of it, the cluster's included: exit 143, the rows kept, and
    one line on stderr, not the cluster's logs or warnings."""
    with SlowModel(delay_s=0.3) as model:
        out = tmp_path / "out"
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", out]
        proc = start_mmp(*flags, "--executor", "dask", "--workers", 2, terminal_group=True)
        assert wait_for(lambda: queries_done(out) >= 2, timeout=120)
        sid = _cluster_session(proc.pid)
        table = _children()
        everyone = [pid for pid in table if pid == proc.pid or (sid is not None and os.getsid(pid) == sid)]
        assert len(everyone) >= 4  # the driver, the host and its two workers
        for pid in everyone:
            os.kill(pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mmp: interrupted"), err
    done = queries_done(out)
    assert 2 <= done < 10 and len(rows_of(out)) == 3 * done


def test_a_killed_driver_takes_its_local_cluster_with_it(tmp_path, dataset):
    with SlowModel(delay_s=0.3) as model:
        out = tmp_path / "out"
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", out]
        proc = start_mmp(*flags, "--executor", "dask", "--workers", 2, terminal_group=True)
        assert wait_for(lambda: queries_done(out) >= 1, timeout=120)
        sid = _cluster_session(proc.pid)
        assert sid is not None and sid != os.getsid(proc.pid)  # a session of its own
        workers = _processes_of_session(sid)
        assert len(workers) >= 3  # the host and its two workers
        proc.kill()
        proc.communicate(timeout=30)
        assert wait_for(lambda: not _processes_of_session(sid), timeout=60), _processes_of_session(sid)


def test_replay_on_a_cluster_with_no_shared_files(tmp_path, dataset):
    cache = tmp_path / "cache.sqlite"
    with SlowModel() as model:
        flags = ["bench", "--dataset", dataset, "--cache", cache, "--vlm-base-url", model.server.base_url]
        rw = mmp(*flags, *model_flags(model.server, vlm=True), "--out", tmp_path / "rw")
        assert rw.returncode == 0, rw.stderr
        url = model.server.base_url
    # The server is gone: replay answers from the cache only. It names the
    # endpoint the replies came from (part of every key, in driver and workers).
    replay = endpoint_flags(url, "replay:custom:fake", "replay:custom:fake")
    threads = mmp("bench", "--dataset", dataset, "--cache", cache, *replay, "--out", tmp_path / "rt")
    assert threads.returncode == 0, threads.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = os.pathsep.join(str(Path(p).resolve()) for p in sys.path if p and Path(p).is_dir())
    sched_file = elsewhere / "scheduler.json"
    scheduler = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        ],
        cwd=elsewhere,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        assert wait_for(sched_file.exists, 60)
        address = json.loads(sched_file.read_text())["address"]
        worker = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--no-dashboard",
                "--local-directory",
                str(elsewhere),
            ],
            cwd=elsewhere,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        with distributed.Client(address, timeout="30s") as c:
            c.wait_for_workers(1, timeout=60)
        dask = mmp(
            "bench",
            "--dataset",
            dataset,
            "--cache",
            cache,
            *replay,
            "--out",
            tmp_path / "rd",
            "--executor",
            "dask",
            "--scheduler",
            address,
            "--max-concurrency",
            2,
        )
        assert dask.returncode == 0, dask.stderr
    finally:
        for p in (worker, scheduler):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)
    assert not any(r.get("error") for r in rows_of(tmp_path / "rd"))
    assert canonical(rows_of(tmp_path / "rd")) == canonical(rows_of(tmp_path / "rt"))
    # The replayed rows are the recorded run's, except that their calls came from the cache.
    replayed = rows_of(tmp_path / "rt")
    assert {r["llm_call"] for r in replayed if r["method"] != "astar"} == {"cached"}
    assert {r["llm_call"] for r in rows_of(tmp_path / "rw") if r["method"] != "astar"} == {"answered"}
    calls = ("llm_call", "vlm_call")
    assert canonical([{k: v for k, v in r.items() if k not in calls} for r in replayed]) == canonical(
        [{k: v for k, v in r.items() if k not in calls} for r in rows_of(tmp_path / "rw")]
    )


def test_the_key_never_travels(tmp_path, dataset):
    env = dict(os.environ, MMP_CANARY_KEY=CANARY)
    with SlowModel() as model:
        out = tmp_path / "out"
        proc = mmp(
            "bench",
            "--dataset",
            dataset,
            *model_flags(model.server, vlm=True),
            "--api-key-env",
            "MMP_CANARY_KEY",
            "--out",
            out,
            "--executor",
            "dask",
            "--workers",
            2,
            env=env,
        )
        assert proc.returncode == 0, proc.stderr
        # The workers read the key from their own environment and sent it.
        assert model.auth and all(a == f"Bearer {CANARY}" for a in model.auth)
    pieces = [CANARY[i : i + 8].encode() for i in range(len(CANARY) - 7)]
    for f in out.rglob("*"):
        data = f.read_bytes()
        assert not any(p in data for p in pieces), f
    assert not any(p.decode() in proc.stdout + proc.stderr for p in pieces)
    # What Dask would send and bring back: the tasks and results, pickled.
    from mmp_astar.bench.tasks import PlannerSpec, QueryTask, run_task
    from mmp_astar.guidance.stage_config import StageConfig

    os.environ["MMP_CANARY_KEY"] = CANARY
    try:
        with SlowModel() as model:
            spec = PlannerSpec(
                llm=StageConfig("custom:fake", "llm", base_url=model.server.base_url, key_env="MMP_CANARY_KEY"),
                vlm=StageConfig("custom:fake", "vlm", base_url=model.server.base_url, key_env="MMP_CANARY_KEY"),
            )
            methods = parse_methods("astar,mmp-astar", alpha=0.7, sweep=False)
            item = load_dataset(str(dataset))[0]
            task = QueryTask.of(item, methods, {}, spec)
            result = run_task(task)
            assert result.new_replies and model.auth[0] == f"Bearer {CANARY}"
            blob = pickle.dumps(task) + pickle.dumps(result)
    finally:
        del os.environ["MMP_CANARY_KEY"]
    assert not any(p in blob for p in pieces)


def test_max_concurrency_is_cluster_wide(tmp_path, dataset):
    with SlowModel(delay_s=0.2) as model:
        proc = mmp(
            "bench",
            "--dataset",
            dataset,
            *model_flags(model.server),
            "--out",
            tmp_path / "out",
            "--executor",
            "dask",
            "--workers",
            4,
            "--max-concurrency",
            2,
        )
        assert proc.returncode == 0, proc.stderr
        assert len(model.server.chat_requests) == 10
        assert model.max_in_flight <= 2
    assert model.max_in_flight == 2  # the bound was reached, so it was what held the calls back


def test_dask_missing_is_one_line(tmp_path, dataset):
    # A Python where `distributed` cannot be imported (a stub package that fails).
    stub = tmp_path / "stub" / "distributed"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("raise ImportError('no dask here')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path / "stub"), os.environ.get("PYTHONPATH", "")]))
    proc = mmp("bench", "--dataset", dataset, "--out", tmp_path / "out", "--executor", "dask", env=env)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "pip install" in proc.stderr and "[dask]" in proc.stderr
    assert not (tmp_path / "out").exists()
