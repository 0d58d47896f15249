"""The in-process runner (tests/support/in_process.py) against the real command: a
handful of commands run both ways give the same exit status, stdout and
stderr (a test that passes in process must pass as a process), and the
runner refuses a run that leaves the interpreter changed behind it."""

import importlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from repo_paths import DEMO
from run_helpers import mmp_in_process, mmp_process, needs_process

cli_main = importlib.import_module("mmp_astar.cli.main")  # the package's `main` attribute is the function


def walled_map(folder: Path) -> Path:
    p = folder / "walled.map"
    p.write_text("type octile\nheight 3\nwidth 5\nmap\n" + "..@..\n" * 3)
    return p


def _steady(text: str) -> str:
    """Output with what differs from run to run (the clock) taken out."""
    text = re.sub(r'"([a-z_]*_(ms|s)|[a-z_]*seconds|ms)": [0-9.e+-]+', r'"\1": T', text)
    return re.sub(r"[0-9.]+ ms", "T ms", text)


# Each: name -> argv given a folder for its inputs (i) and one for what it writes (o). Exit statuses 0, 1, 2 (usage
# and bad input), 3 (no path); stdout a table, JSON, a summary line; stderr
# argparse's usage, the one-line error.
CASES = {
    "version": lambda i, o: ["--version"],
    "plan-json": lambda i, o: ["plan", "--map", DEMO, "--method", "astar", "--json"],
    "plan-text": lambda i, o: ["plan", "--demo"],
    "no-path": lambda i, o: ["plan", "--method", "astar", "--map", walled_map(i), "--start", "0,0", "--goal", "4,0"],
    "missing-map": lambda i, o: ["plan", "--map", i / "nope.json"],
    "bad-flag": lambda i, o: ["plan", "--no-such-flag"],
    "no-command": lambda i, o: [],
    "no-cache": lambda i, o: ["plan", "--map", DEMO, "--llm", "replay:custom:m", "--cache", i / "none.sqlite"],
    "bad-point": lambda i, o: ["plan", "--map", DEMO, "--start", "9999,0"],
    "gen": lambda i, o: ["gen", "--kind", "complexity", "--per-level", "1", "--seed", "3", "--out", o / "set"],
    "report-missing": lambda i, o: ["report", o / "no-run"],
}


@pytest.mark.parametrize("case", CASES)
def test_in_process_matches_the_process(tmp_path, case):
    # The same paths both ways; the working directory (plan --demo writes a picture there) emptied between.
    (tmp_path / "run").mkdir()
    argv = [str(a) for a in CASES[case](tmp_path, tmp_path / "run")]
    env = {k: v for k, v in os.environ.items() if k != "MMP_CONFIG"}
    real = mmp_process(*argv, env=env, cwd=tmp_path / "run", timeout=120)
    # The process wrote its files; the in-process run starts from the same empty folder.
    for p in sorted((tmp_path / "run").rglob("*"), reverse=True):
        p.rmdir() if p.is_dir() else p.unlink()
    here = mmp_in_process(*argv, environ=env, cwd=tmp_path / "run", timeout=120)
    assert here.returncode == real.returncode, (here.stderr, real.stderr)
    assert _steady(here.stdout) == _steady(real.stdout)
    assert _steady(here.stderr) == _steady(real.stderr)


def test_the_cases_cover_each_exit_status(tmp_path):
    # The parity above means something only if the cases reach every outcome.
    seen = set()
    for n, make in enumerate(CASES.values()):
        (tmp_path / str(n)).mkdir()
        seen.add(mmp_in_process(*make(tmp_path, tmp_path / str(n)), cwd=tmp_path / str(n)).returncode)
    assert seen == {0, 1, 2, 3}


def test_a_run_that_leaves_state_behind_fails(monkeypatch):
    def leaves_env(argv):
        os.environ["MMP_LEFT_BEHIND"] = "1"
        return 0

    monkeypatch.setattr(cli_main, "main", leaves_env)
    with pytest.raises(AssertionError, match=r"left changed behind it: os.environ\['MMP_LEFT_BEHIND'\]"):
        mmp_in_process("--version")
    assert "MMP_LEFT_BEHIND" not in os.environ  # and it is put back all the same


def test_a_run_that_changes_directory_fails(monkeypatch, tmp_path):
    here = os.getcwd()
    monkeypatch.setattr(cli_main, "main", lambda argv: os.chdir(tmp_path) or 0)
    with pytest.raises(AssertionError, match="working directory"):
        mmp_in_process("--version")
    assert os.getcwd() == here


def test_an_escaping_exception_is_exit_1_with_its_traceback(monkeypatch):
    def crashes(argv):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli_main, "main", crashes)
    done = mmp_in_process("--version")
    assert done.returncode == 1
    assert done.stderr.startswith("Traceback (most recent call last):")
    assert done.stderr.rstrip().endswith("RuntimeError: boom")


@pytest.mark.parametrize(
    ("code", "status", "stderr"), [(None, 0, ""), (4, 4, ""), (256 + 5, 5, ""), ("why", 1, "why\n")]
)
def test_sys_exit_codes_as_the_interpreter_ends_on_them(monkeypatch, code, status, stderr):
    monkeypatch.setattr(cli_main, "main", lambda argv: sys.exit(code))
    done = mmp_in_process("x")
    assert (done.returncode, done.stderr) == (status, stderr)
    # The real interpreter on the same sys.exit argument, the independent source.
    real = subprocess.run([sys.executable, "-c", f"import sys; sys.exit({code!r})"], capture_output=True, text=True)
    assert (real.returncode, real.stderr) == (status, stderr)


def test_a_run_past_its_timeout_raises_timeout_expired(monkeypatch):
    def hangs(argv):
        import time

        while True:
            time.sleep(0.01)

    monkeypatch.setattr(cli_main, "main", hangs)
    with pytest.raises(subprocess.TimeoutExpired):
        mmp_in_process("x", timeout=0.2)


def test_argv_and_environment_are_as_a_process_sees_them(monkeypatch, tmp_path):
    seen = {}

    def looks(argv):
        seen.update(argv=list(argv), sys_argv=list(sys.argv), env=dict(os.environ), cwd=os.getcwd())
        print(json.dumps(argv))
        return 0

    monkeypatch.setattr(cli_main, "main", looks)
    done = mmp_in_process("plan", 7, cwd=tmp_path, environ={"ONLY": "this"})
    assert done.stdout == '["plan", "7"]\n'
    assert seen["sys_argv"][1:] == ["plan", "7"] and seen["sys_argv"][0].endswith("__main__.py")
    assert seen["env"] == {"ONLY": "this"} and seen["cwd"] == str(tmp_path.resolve())
    assert os.environ.get("ONLY") is None


def test_a_thread_left_running_fails(monkeypatch):
    import threading

    import in_process

    monkeypatch.setattr(in_process, "THREAD_GRACE_S", 0.1)
    stop = threading.Event()

    def starts_a_thread(argv):
        threading.Thread(target=stop.wait, name="left-behind").start()
        return 0

    monkeypatch.setattr(cli_main, "main", starts_a_thread)
    try:
        with pytest.raises(AssertionError, match="thread 'left-behind' still running"):
            mmp_in_process("x")
    finally:
        stop.set()


def test_a_logged_warning_reaches_stderr_as_in_a_new_interpreter(monkeypatch, caplog):
    import logging

    def logs(argv):
        logging.getLogger("mmp_astar.somewhere").warning("retry %d/4", 1)
        logging.getLogger("mmp_astar.somewhere").info("not shown")
        return 0

    monkeypatch.setattr(cli_main, "main", logs)
    done = mmp_in_process("x")
    code = "import logging; g = logging.getLogger('mmp_astar.somewhere'); g.warning('retry %d/4', 1); g.info('no')"
    real = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stderr == real.stderr == "retry 1/4\n"
    assert not caplog.records  # pytest's handler did not take it instead


@pytest.mark.parametrize(
    "name, startup",
    [
        ("PYTHONPATH", True),
        ("LC_ALL", True),
        ("LD_PRELOAD", True),
        ("MALLOC_ARENA_MAX", True),
        ("ASAN_OPTIONS", True),
        ("DASK_DISTRIBUTED__WORKER__DAEMON", True),
        ("OMP_NUM_THREADS", True),
        ("TMPDIR", True),
        ("TEMP", True),
        ("TMP", True),
        ("TQDM_DISABLE", True),
        ("MPLCONFIGDIR", True),
        # Read by the package when a command runs: in process they take effect.
        ("MMP_CONFIG", False),
        ("MMP_DASK_CONNECT_TIMEOUT", False),
        ("XDG_CONFIG_HOME", False),
        ("HOME", False),
        ("HTTPS_PROXY", False),
    ],
)
def test_only_a_variable_read_at_start_up_sends_a_run_to_a_process(name, startup):
    env = {**os.environ, name: "/nonexistent/changed"}
    assert needs_process(["plan", "--demo"], env) is startup
    unset = {k: v for k, v in os.environ.items() if k != name}
    assert needs_process(["plan", "--demo"], unset) is (startup and name in os.environ)  # an unset one counts too


def test_tempfile_and_tqdm_keep_what_they_read_first(monkeypatch, tmp_path):
    """Why TMP and TQDM_* are start-up variables: a value set after the first
    read changes nothing in this process."""
    import tempfile

    import tqdm

    first = tempfile.gettempdir()
    monkeypatch.setenv("TMP", str(tmp_path))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    assert tempfile.gettempdir() == first != str(tmp_path)
    monkeypatch.setenv("TQDM_DISABLE", "1")
    with tqdm.tqdm(total=1, file=io.StringIO()) as bar:
        assert bar.disable is False


@pytest.mark.parametrize("args", [["bench", "--executor", "dask"], ["bench", "--executor=dask"]])
def test_a_dask_run_goes_to_a_process_however_the_flag_is_spelt(args):
    assert needs_process(args) is True
    assert needs_process(["bench", "--executor", "serial"]) is False
