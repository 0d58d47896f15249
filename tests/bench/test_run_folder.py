"""A benchmark's --out folder under hostile use, with real
processes and real files: two commands on one folder, links, FIFOs, devices
and huge files planted in it, tampered rows and run files, a full disk, an
--out inside the dataset. Nothing may be lost, double counted, written
outside the folder, or hang."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from run_helpers import (
    SlowModel,
    mmp,
    model_flags,
    one_line_error,
    queries_done,
    rows_of,
    start_mmp,
    wait_for,
)

OUT_FILES = ("results.jsonl", "run.json")


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """A generated complexity set: 10 queries on 101 x 61 maps."""
    return complexity_set(per_level=2, seed=3)


@pytest.fixture(scope="module")
def finished(tmp_path_factory, dataset):
    """A whole offline run of the dataset (10 queries x 3 methods), to copy and tamper with."""
    out = tmp_path_factory.mktemp("runs") / "whole"
    proc = mmp("bench", "--dataset", dataset, "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture()
def run_copy(tmp_path, finished):
    out = tmp_path / "run"
    out.mkdir()
    for name in OUT_FILES:
        (out / name).write_bytes((finished / name).read_bytes())
    return out


# ------------------------------------------------------------------ 1. one command per folder


def test_a_second_run_on_a_busy_folder_is_refused_and_the_first_loses_nothing(tmp_path, dataset):
    with SlowModel(delay_s=0.6) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", tmp_path / "out"]
        first = start_mmp(*flags)
        assert wait_for(lambda: queries_done(tmp_path / "out") >= 1), first.stderr.read() if first.poll() else ""
        second = mmp(*flags, "--resume")
        force = mmp(*flags, "--force")
        _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    for proc in (second, force):  # `mmp report` may read a running run (tests/bench/test_out_races.py)
        text = one_line_error(proc)
        assert f"pid {first.pid}" in text and "in use by another mmp command" in text
    rows = rows_of(tmp_path / "out")
    assert len(rows) == 30 and len({(r["qid"], r["method"]) for r in rows}) == 30
    done = mmp("report", tmp_path / "out")
    assert done.returncode == 0 and done.stdout.startswith("10 of 10 queries"), done.stderr


def test_the_lock_of_a_killed_run_is_recovered(tmp_path, dataset):
    with SlowModel(delay_s=0.2) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--out", tmp_path / "out"]
        proc = start_mmp(*flags)
        assert wait_for(lambda: queries_done(tmp_path / "out") >= 2)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        assert (tmp_path / "out" / ".mmp.lock").exists()  # the file stays; the kernel dropped the lock
        resumed = mmp(*flags, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert len({r["qid"] for r in rows_of(tmp_path / "out")}) == 10


def test_resume_and_force_together_are_refused(tmp_path, finished, dataset):
    proc = mmp("bench", "--dataset", dataset, "--out", finished, "--resume", "--force")
    assert "--resume and --force are exclusive" in one_line_error(proc)


# ------------------------------------------------------------------ 2, 3. links, FIFOs, devices, huge files


def test_resume_never_writes_through_a_dangling_link(tmp_path, run_copy, dataset):
    outside = tmp_path / "outside.jsonl"
    (run_copy / "results.jsonl").unlink()
    os.symlink(outside, run_copy / "results.jsonl")
    proc = mmp("bench", "--dataset", dataset, "--out", run_copy, "--resume")
    assert "results.jsonl: is a symbolic link" in one_line_error(proc)
    assert not outside.exists()


@pytest.mark.parametrize("name", OUT_FILES)
def test_a_link_to_a_file_outside_is_not_read(tmp_path, run_copy, dataset, name):
    outside = tmp_path / f"outside-{name}"
    os.replace(run_copy / name, outside)
    before = outside.read_bytes()
    os.symlink(outside, run_copy / name)
    for proc in (mmp("report", run_copy), mmp("bench", "--dataset", dataset, "--out", run_copy, "--resume")):
        assert f"{name}: is a symbolic link" in one_line_error(proc)
    assert outside.read_bytes() == before


def test_report_replaces_a_planted_summary_link_and_leaves_its_target(tmp_path, run_copy):
    outside = tmp_path / "precious.md"
    outside.write_text("mine\n")
    for name in ("report.md", "summary.json", "results.csv"):
        os.symlink(outside, run_copy / name)
    proc = mmp("report", run_copy)
    assert proc.returncode == 0, proc.stderr
    assert outside.read_text() == "mine\n"
    assert not (run_copy / "report.md").is_symlink() and "mmp-astar" in (run_copy / "report.md").read_text()


def test_a_linked_response_cache_in_out_is_refused(tmp_path, run_copy, dataset):
    outside = tmp_path / "elsewhere.sqlite"
    os.symlink(outside, run_copy / "responses.sqlite")
    with SlowModel(delay_s=0) as model:
        proc = mmp("bench", "--dataset", dataset, *model_flags(model.server), "--out", tmp_path / "m")
        assert proc.returncode == 0, proc.stderr
        for name in OUT_FILES:  # the model run's own files, then a link planted at its cache
            (run_copy / name).write_bytes((tmp_path / "m" / name).read_bytes())
        proc = mmp("bench", "--dataset", dataset, *model_flags(model.server), "--out", run_copy, "--resume")
    assert "responses.sqlite: is a symbolic link" in one_line_error(proc)
    assert not outside.exists()


@pytest.mark.parametrize("name", OUT_FILES)
def test_a_fifo_is_refused_at_once(run_copy, dataset, name):
    (run_copy / name).unlink()
    os.mkfifo(run_copy / name)
    for args in (("report", run_copy), ("bench", "--dataset", dataset, "--out", run_copy, "--resume")):
        proc = mmp(*args, timeout=30)  # a read of a FIFO would block past this
        assert f"{name}: is not a regular file" in one_line_error(proc)


def test_a_link_to_a_device_is_refused(run_copy):
    (run_copy / "results.jsonl").unlink()
    os.symlink("/dev/zero", run_copy / "results.jsonl")
    assert "is a symbolic link" in one_line_error(mmp("report", run_copy, timeout=30))


def test_a_stream_over_the_size_limit_is_refused_before_reading(run_copy):
    with open(run_copy / "results.jsonl", "r+b") as fh:
        fh.truncate((1 << 30) + 1)  # sparse: no disk used
    text = one_line_error(mmp("report", run_copy, timeout=30))
    assert "over the 1073741824 bytes a results stream may hold" in text


# ------------------------------------------------------------------ 7. rows not of this run


def test_duplicate_and_ghost_rows_are_left_out_with_a_note(run_copy, dataset):
    rows = rows_of(run_copy)
    ghost = dict(rows[0], qid="level_9/query_99", group="level_9", query="query_99")
    stray = dict(rows[1], method="wastar:7")
    with open(run_copy / "results.jsonl", "a") as fh:
        for r in (rows[0], rows[4], ghost, stray):
            fh.write(json.dumps(r) + "\n")
    proc = mmp("report", run_copy)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("10 of 10 queries")
    note = (
        "Left out of results.jsonl: 2 duplicate rows, 1 rows of queries not in the dataset, "
        "1 rows of methods not in the run."
    )
    assert note in proc.stderr and note in (run_copy / "report.md").read_text()
    summary = json.loads((run_copy / "summary.json").read_text())
    assert set(summary) == {"astar", "llm-astar", "mmp-astar"}
    assert "level_9" not in summary["astar"] and summary["astar"]["overall"]["queries"] == 10
    # --resume drops them from the stream itself, and says so.
    resumed = mmp("bench", "--dataset", dataset, "--out", run_copy, "--resume")
    assert resumed.returncode == 0 and "Left out of the earlier session's rows" in resumed.stderr
    assert rows_of(run_copy) == rows


# ------------------------------------------------------------------ 15. tampered rows and run files


def _tamper(row):
    return {
        "NaN": lambda: json.dumps(row).replace('"length": ' + json.dumps(row["length"]), '"length": NaN'),
        "Infinity": lambda: json.dumps(dict(row, search_ms=1.0)).replace('"search_ms": 1.0', '"search_ms": 1e999'),
        "qid list": lambda: json.dumps(dict(row, qid=["a"])),
        "index string": lambda: json.dumps(dict(row, index="3")),
        "no index": lambda: json.dumps({k: v for k, v in row.items() if k != "index"}),
        "valid no": lambda: json.dumps(dict(row, valid="no")),
        "negative ops": lambda: json.dumps(dict(row, operations=-5)),
        "deep": lambda: "[" * 200_000 + "]" * 200_000,
        "not an object": lambda: "[1, 2]",
    }


@pytest.mark.parametrize("kind", list(_tamper({"length": 1.0})))
def test_a_tampered_row_is_one_line_naming_file_and_line(run_copy, kind):
    rows = (run_copy / "results.jsonl").read_text().splitlines()
    rows[4] = _tamper(json.loads(rows[4]))[kind]()
    (run_copy / "results.jsonl").write_text("\n".join(rows) + "\n")
    text = one_line_error(mmp("report", run_copy))
    assert "results.jsonl: line 5" in text


@pytest.mark.parametrize("field, value", [("methods", "3"), ("qids", "g/a"), ("title", 5)])
def test_a_tampered_run_file_is_one_line(run_copy, field, value):
    doc = json.loads((run_copy / "run.json").read_text())
    doc[field] = value
    (run_copy / "run.json").write_text(json.dumps(doc))
    assert f"run.json: '{field}' is not" in one_line_error(mmp("report", run_copy))


def test_settings_methods_as_a_string_is_one_line(run_copy):
    doc = json.loads((run_copy / "run.json").read_text())
    doc["settings"]["methods"] = "astar,mmp-astar"
    (run_copy / "run.json").write_text(json.dumps(doc))
    assert "settings 'methods' is not a list" in one_line_error(mmp("report", run_copy))


def test_summary_json_is_strict_json(run_copy):
    # The largest values a row may hold (a NaN or 1e999 is refused on reading, above)
    # still give a summary that a strict JSON reader takes.
    rows = rows_of(run_copy)
    for r in rows:
        if r["method"] == "mmp-astar":
            r["operations"] = r["guide_operations"] = (1 << 63) - 1
            r["length"] = r["model_ms"] = 9.2e18
    (run_copy / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    proc = mmp("report", run_copy)
    assert proc.returncode == 0, proc.stderr

    def refuse(name):
        raise AssertionError(f"summary.json holds {name}")

    json.loads((run_copy / "summary.json").read_text(), parse_constant=refuse)


# ------------------------------------------------------------------ 16, 17, 19, 20, 21


@pytest.mark.parametrize("value", ["nan", "inf", "0", "1.5"])
def test_alpha_outside_its_range_is_refused_up_front(tmp_path, dataset, value):
    proc = mmp(
        "bench", "--dataset", dataset, "--methods", "astar,wastar:2", "--alpha", value, "--out", tmp_path / "out"
    )
    assert "--alpha" in one_line_error(proc) and not (tmp_path / "out").exists()


def _tmpfs(path, size):
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({proc.stderr.decode().strip()})")


def test_a_full_disk_while_writing_the_report_is_a_failure_not_bad_input(tmp_path, dataset):
    """Exit 1 like the stream's full disk (2 is for the user's mistakes), the
    report files as they were."""
    out = tmp_path / "out"
    assert mmp("bench", "--dataset", dataset, "--limit", 3, "--out", out).returncode == 0
    disk = tmp_path / "disk"
    _tmpfs(disk, "256k")
    try:
        run = disk / "out"
        run.mkdir()
        for name in OUT_FILES + ("report.md",):
            (run / name).write_bytes((out / name).read_bytes())
        fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT)
        try:  # what is left of the disk, to the last block
            while os.write(fd, b"\0" * 4096):
                pass
        except OSError:
            pass
        finally:
            os.close(fd)
        proc = mmp("report", run)
        kept = (run / "report.md").read_bytes()
    finally:
        subprocess.run(["umount", str(disk)], check=False)
    assert "No space left on device" in one_line_error(proc, status=1)
    assert kept == (out / "report.md").read_bytes()


def test_a_full_disk_keeps_every_finished_query_and_says_how_to_resume(tmp_path, dataset):
    disk = tmp_path / "disk"
    _tmpfs(disk, "16k")
    try:
        proc = mmp("bench", "--dataset", dataset, "--out", disk / "out")
        saved = tmp_path / "saved"
        saved.mkdir()
        for name in OUT_FILES:
            (saved / name).write_bytes((disk / "out" / name).read_bytes())
    finally:
        subprocess.run(["umount", str(disk)], check=False)
    text = one_line_error(proc, status=1)
    assert "results.jsonl: cannot write (No space left on device)" in text and "--resume" in text
    # What was written is whole queries (a torn last line at most); the run goes on elsewhere.
    assert 0 < queries_done(saved) < 10
    resumed = mmp("bench", "--dataset", dataset, "--out", saved, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert len({r["qid"] for r in rows_of(saved)}) == 10 and len(rows_of(saved)) == 30


@pytest.mark.parametrize("inside", ["out in dataset", "dataset in out"])
def test_out_and_dataset_must_be_apart(tmp_path, dataset, inside):
    if inside == "out in dataset":
        out = dataset / "level_1"
        proc = mmp("bench", "--dataset", dataset, "--out", out, "--force")
        assert "is inside the dataset" in one_line_error(proc)
        assert len(list(out.glob("*.json"))) == 2  # the group is untouched
    else:
        proc = mmp("bench", "--dataset", dataset, "--out", dataset.parent)
        assert "is inside --out" in one_line_error(proc)


def test_a_lone_lock_file_does_not_make_a_folder_busy(tmp_path, dataset):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".mmp.lock").write_text("pid 1, mmp bench\n")  # as a run killed at its start leaves it
    proc = mmp("bench", "--dataset", dataset, "--out", out, "--limit", 2)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.cluster
def test_ctrl_c_during_dask_start_up_leaves_no_folder(tmp_path, dataset):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    flags = ["bench", "--dataset", dataset, "--executor", "dask", "--workers", 1, "--out", out]
    proc = start_mmp(*flags)
    assert wait_for(lambda: (out / ".mmp.lock").exists(), timeout=60)
    time.sleep(0.3)
    started = (out / "results.jsonl").exists()
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    if started:
        pytest.skip("the cluster started before the signal; nothing to check")
    assert proc.returncode == 130
    assert not out.exists()
    again = mmp(*flags, "--limit", 2)
    assert again.returncode == 0, again.stderr


# ------------------------------------------------------------------ the second red-team pass


def test_a_lock_file_replaced_between_open_and_flock_is_not_a_lock(tmp_path, monkeypatch):
    """The race a failed run's clean-up opens: it removes the lock file while
    another command has it open and is about to flock it. That command must
    end up holding the file at the name, not the removed one (else a third
    command locks a new file and two run at once). The window is a few
    instructions wide, so the removal is made to happen inside it."""
    import fcntl

    from mmp_astar.bench import results

    out = tmp_path / "out"
    out.mkdir()
    real_flock, raced = fcntl.flock, []

    def flock_after_a_clean_up(fd, op):
        if not raced:
            raced.append(True)
            (out / ".mmp.lock").unlink()  # the clean-up removes the file we opened...
            (out / ".mmp.lock").write_text("")  # ...and the next command makes a new one
        return real_flock(fd, op)

    monkeypatch.setattr(results.fcntl, "flock", flock_after_a_clean_up)
    lock = results.OutLock(out, "bench")
    try:
        assert raced and os.path.samestat(os.fstat(lock._fd), os.lstat(out / ".mmp.lock"))
    finally:
        lock.release()


def test_the_holder_named_is_one_an_mmp_command_wrote(run_copy):
    # Another program holds the lock over a file of its own bytes: no pid is made up from them.
    (run_copy / ".mmp.lock").write_bytes(os.urandom(3000))
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, sys, time; f = open(sys.argv[1], 'rb+'); "
            "fcntl.flock(f, fcntl.LOCK_EX); print('locked', flush=True); time.sleep(30)",
            str(run_copy / ".mmp.lock"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        text = one_line_error(mmp("report", run_copy))
    finally:
        holder.kill()
        holder.wait()
    assert "in use by another mmp command (another process)" in text


def test_report_of_a_run_with_no_stream_keeps_its_files(run_copy):
    (run_copy / "results.csv").write_text("kept\n")
    (run_copy / "results.jsonl").unlink()
    assert "no results.jsonl here" in one_line_error(mmp("report", run_copy))
    assert (run_copy / "results.csv").read_text() == "kept\n"


def test_report_of_an_empty_folder_leaves_no_lock_file(tmp_path):
    (tmp_path / "empty").mkdir()
    assert "no run.json here" in one_line_error(mmp("report", tmp_path / "empty"))
    assert list((tmp_path / "empty").iterdir()) == []


def test_ctrl_c_before_the_first_row_leaves_no_folder(tmp_path, dataset):
    out = tmp_path / "out"
    with SlowModel(delay_s=5) as model:
        flags = ["bench", "--dataset", dataset, *model_flags(model.server), "--limit", 2, "--out", out]
        proc = start_mmp(*flags)
        # The stream exists, empty, once the run has begun; the first query waits on the model.
        assert wait_for(lambda: (out / "results.jsonl").exists() and model.server.chat_requests, timeout=60)
        assert (out / "results.jsonl").stat().st_size == 0
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert not out.exists()
    again = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 2, "--out", out)
    assert again.returncode == 0, again.stderr


def test_file_names_that_are_not_utf8(tmp_path, dataset):
    """Linux file names are bytes: a dataset file and an --out that are not
    UTF-8 are planned, streamed, reported and printed (escaped), under a
    UTF-8 locale whose stdout refuses undecodable names."""
    env = {**os.environ, "LC_ALL": "C.UTF-8"}
    data = os.path.join(os.fsencode(tmp_path), b"data", b"g")
    os.makedirs(data)
    with open(os.path.join(data, b"bad\xff.json"), "wb") as fh:
        fh.write((dataset / "level_1" / "query_1.json").read_bytes())
    out = os.path.join(os.fsencode(tmp_path), b"out\xfe")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "mmp_astar.cli",
            "bench",
            "--dataset",
            os.path.dirname(data),
            "--methods",
            "astar,mmp-astar",
            "--out",
            out,
        ],
        capture_output=True,
        env=env,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert b"\\udcfe" in run.stdout  # the --out name, escaped on the console
    rows = [json.loads(line) for line in open(os.path.join(out, b"results.jsonl"), "rb")]
    assert {r["qid"] for r in rows} == {"g/bad\udcff"} and len(rows) == 2
    report = subprocess.run(
        [sys.executable, "-m", "mmp_astar.cli", "report", out], capture_output=True, env=env, timeout=120
    )
    assert report.returncode == 0, report.stderr
    assert b"bad\xff" in open(os.path.join(out, b"results.csv"), "rb").read()  # the name's own bytes
    plan = subprocess.run(
        [sys.executable, "-m", "mmp_astar.cli", "plan", "--map", os.path.join(data, b"bad\xff.json")],
        capture_output=True,
        env=env,
        timeout=120,
    )
    assert plan.returncode == 0, plan.stderr


# ------------------------------------------------------------------ --resume on a run not begun yet


def test_resume_on_a_folder_not_made_yet_starts_the_run_then_continues_it(tmp_path, dataset):
    """One command line for a job's first start and its restarts (a requeued
    cluster job runs the same line)."""
    out = tmp_path / "runs" / "new"
    flags = ["bench", "--dataset", dataset, "--methods", "astar,mmp-astar", "--limit", 3, "--out", out, "--resume"]
    first = mmp(*flags)
    assert first.returncode == 0, first.stderr
    assert "held no run yet; this was its first session" in first.stderr
    assert queries_done(out) == 3 and len(rows_of(out)) == 6
    again = mmp(*flags)
    assert again.returncode == 0, again.stderr
    assert "held no run yet" not in again.stderr and "(3 from the earlier session)" in again.stdout
    assert len(rows_of(out)) == 6


def test_resume_on_an_empty_folder_or_a_lone_lock_file_starts_the_run(tmp_path, dataset):
    for name, lock in (("empty", False), ("locked", True)):
        out = tmp_path / name
        out.mkdir()
        if lock:
            (out / ".mmp.lock").write_text("pid 1, mmp bench\n")  # as a run killed at its start leaves it
        proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 2, "--out", out, "--resume")
        assert proc.returncode == 0, proc.stderr
        assert queries_done(out) == 2


def test_resume_on_a_folder_of_other_files_is_refused_and_leaves_them(tmp_path, dataset):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar", "--limit", 2, "--out", out, "--resume")
    assert "holds no run to resume (no run.json, and the folder is not empty)" in one_line_error(proc)
    assert sorted(os.listdir(out)) == ["notes.txt"]


def test_report_of_a_robustness_run_says_what_it_needs(tmp_path, dataset):
    out = tmp_path / "rb"
    proc = mmp("bench", "--dataset", dataset, "--robustness", "--limit", 2, "--out", out)
    assert proc.returncode == 0, proc.stderr
    before = sorted(os.listdir(out))
    text = one_line_error(mmp("report", out))
    assert "a --robustness run: robustness.md is its report" in text and "run.json and results.jsonl" in text
    assert sorted(os.listdir(out)) == before  # no lock file, nothing rewritten
