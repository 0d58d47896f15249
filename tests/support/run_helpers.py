"""Running the `mmp` command as a user does (its main() in this process as
its process would run it, or a real process where only one shows what a test
is about), and reading what a benchmark run left in its folder (shared by
the tests of runs)."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from model_server import FakeModelServer, chat_reply, has_images
from repo_paths import REPO

# Variables read only when a process starts or a module is first imported, so
# that a run in this process would not see a new value: the interpreter's
# (PYTHON*, the locale), the C runtime's and the dynamic loader's (LD_*,
# MALLOC_*, GLIBC_TUNABLES), the sanitizers', and those of libraries the
# command imports: Dask's config, the BLAS thread settings numpy loads, the
# temporary folder tempfile picks once (TMPDIR, TEMP, TMP), tqdm's defaults
# (TQDM_*, read when tqdm is imported) and matplotlib's (MPLBACKEND,
# MPLCONFIGDIR). The package itself reads its variables (MMP_*, the key's,
# XDG_CONFIG_HOME, proxies) when a command runs, so those stay in process.
STARTUP_VARIABLES = re.compile(
    r"PYTHON|LC_|LANG$|LANGUAGE$|LD_|MALLOC_|GLIBC_TUNABLES$|[A-Z]+SAN_OPTIONS$"
    r"|DASK_|OMP_|OPENBLAS_|MKL_|TMPDIR$|TEMP$|TMP$|TQDM_|MPL"
)


def needs_process(args, env=None) -> bool:
    """Whether ``mmp ARGS`` under ``env`` must run in a new process: a Dask
    run (``--executor dask``: a cluster of processes, its client's threads and
    logging are the point), or an environment that differs from this one in
    a variable of STARTUP_VARIABLES (``PYTHONPATH`` hiding a module, a
    locale)."""
    if any(str(a).rpartition("=")[2] == "dask" for a in args):  # --executor dask, --executor=dask
        return True
    if env is None:
        return False
    changed = {k for k in set(env) | set(os.environ) if env.get(k) != os.environ.get(k)}
    return any(STARTUP_VARIABLES.match(k) for k in changed)


def mmp(*args, timeout=180, env=None, cwd=None):
    """``mmp ARGS`` with ``env`` as its whole environment (None: this one's)
    and ``cwd``: in this process (``mmp_in_process``) unless ``needs_process``
    says only a new one shows it (``mmp_process``). Either way the result is a
    subprocess.CompletedProcess with text stdout and stderr."""
    if needs_process(args, env):
        return mmp_process(*args, timeout=timeout, env=env, cwd=cwd)
    return mmp_in_process(*args, timeout=timeout, cwd=cwd, environ=env)


def mmp_process(*args, timeout=180, env=None, cwd=None):
    """``python -m mmp_astar.cli ARGS`` in a new process: for what only a
    process shows (the real entry point's exit status, its environment,
    signals, an interpreter's own output)."""
    return subprocess.run(
        [sys.executable, "-m", "mmp_astar.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
    )


def mmp_in_process(*args, timeout=180, cwd=None, environ=None):
    """``mmp ARGS`` as ``mmp_astar.cli.main.main(argv)`` in this process, as
    ``python -m mmp_astar.cli`` would run it: stdout and stderr captured, a
    SystemExit turned into its exit status, an exception that escapes main()
    printed as the interpreter prints it (exit 1), ``timeout`` raising
    subprocess.TimeoutExpired. Interpreter state main() could change
    (signal handlers, os.environ, the working directory, logging, warnings
    filters, sys.argv) is put back afterwards; main() leaving any of it
    changed fails the test (main must be re-entrant). ``environ``: the whole
    environment of the run, as ``env`` of a process (put back after)."""
    from in_process import run_main

    return run_main([str(a) for a in args], timeout=timeout, cwd=cwd, environ=environ)


def mmp_plan_binary() -> str:
    """$MMP_PLAN, the one installed beside this Python (pip install . puts it
    there; what CI tests), or a development build in build/dev; skipped when
    none is there (a failure under CI)."""
    installed = shutil.which("mmp_plan", path=os.path.dirname(sys.executable))
    dev = REPO / "build" / "dev" / "mmp_plan"
    for candidate in (os.environ.get("MMP_PLAN"), installed, dev):
        if candidate and Path(candidate).is_file():
            return str(candidate)
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        pytest.fail("mmp_plan is not installed beside this Python (CI: a skip is a failure)")
    pytest.skip("mmp_plan is not installed beside this Python, built in build/dev or named by $MMP_PLAN")


def _interruptible():
    # A process started with SIGINT ignored (a background job, mutmut's
    # children) passes that on, and Python then keeps ignoring Ctrl-C; the
    # run under test is started as a terminal would start it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_mmp(*args, env=None, terminal_group=False):
    """``terminal_group``: the run leads a process group of its own, as a
    terminal's foreground job does; a Ctrl-C at a terminal is os.killpg on it."""
    return subprocess.Popen(
        [sys.executable, "-m", "mmp_astar.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_interruptible,
        start_new_session=terminal_group,
    )


def rows_of(out):
    return [json.loads(line) for line in (Path(out) / "results.jsonl").read_text().splitlines() if line.strip()]


def queries_done(out):
    path = Path(out) / "results.jsonl"
    if not path.exists():
        return 0
    return len({json.loads(line)["qid"] for line in path.read_text().splitlines() if line.endswith("}")})


def wait_for(predicate, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False


class SlowModel:
    """A loopback model server: every LLM reply is one fixed waypoint after
    ``delay_s``; VLM requests keep candidate 1. Counts requests in flight."""

    def __init__(self, delay_s=0.0):
        self.delay_s = delay_s
        self.lock = threading.Lock()
        self.in_flight = 0
        self.max_in_flight = 0
        self.auth = []
        self.server = FakeModelServer(responder=self.respond)

    def respond(self, req):
        with self.lock:
            self.in_flight += 1
            self.max_in_flight = max(self.max_in_flight, self.in_flight)
            self.auth.append(req.headers.get("Authorization"))
        try:
            time.sleep(self.delay_s)
        finally:
            with self.lock:
                self.in_flight -= 1
        if has_images(req):
            return chat_reply(json.dumps({"selected_waypoints": [1], "final_reasoning": "ok"}))
        return chat_reply("Generated Path: [[50, 30]]")

    def __enter__(self):
        self.server.start()
        return self

    def __exit__(self, *exc):
        self.server.stop()


def endpoint_flags(url, llm, vlm=None, *, key_env=None):
    """The model flags of a run whose stages all ask one endpoint at ``url``
    (a loopback server, or a port nothing answers on): ``--llm LLM
    --llm-base-url URL``, with ``vlm`` ``--vlm VLM --vlm-base-url URL``, with
    ``key_env`` ``--api-key-env KEY_ENV``."""
    flags = ["--llm", llm, "--llm-base-url", url]
    if vlm is not None:
        flags += ["--vlm", vlm, "--vlm-base-url", url]
    if key_env is not None:
        flags += ["--api-key-env", key_env]
    return flags


def model_flags(server, *, vlm=False):
    """custom:fake at ``server`` for the LLM and, with ``vlm``, the VLM;
    without, the offline clearance VLM."""
    if vlm:
        return endpoint_flags(server.base_url, "custom:fake", "custom:fake")
    return endpoint_flags(server.base_url, "custom:fake") + ["--vlm", "clearance"]


def llm_plan_args(map_path, url, cache, *, llm="custom:m", query=None, json_out=True):
    """``mmp plan`` of ``map_path`` with the LLM ``llm`` at ``url``, no VLM, and
    the replies in the response cache ``cache`` (``replay:...`` answers from it
    alone); ``query``: (start, goal) as the flags spell them, else the map's own."""
    args = ["plan", "--map", map_path]
    if query is not None:
        args += ["--start", query[0], "--goal", query[1]]
    args += [*endpoint_flags(url, llm), "--vlm", "none", "--cache", cache]
    return [str(a) for a in args] + (["--json"] if json_out else [])


def bench_row(group, query, method, ops, storage, length, valid, *, guide=0, model_ms=0.0):
    """A results row as the bench writes one, with the fields the metrics and
    reports read, for tests of those that need no search."""
    return {
        "group": group,
        "query": query,
        "method": method,
        "alpha": 1.0,
        "found": valid,
        "valid": valid,
        "length": length,
        "operations": ops,
        "storage": storage,
        "expansions": ops,
        "guide_operations": guide,
        "waypoints": 0,
        "search_ms": 1.0,
        "model_ms": model_ms,
        "fallbacks": "",
    }


def one_line_error(proc, status=2):
    """The one line a refused command wrote (``mmp: error: ...``), its exit
    status ``status``, with no traceback and no internal error."""
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("mmp: error: "), proc.stderr
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    return proc.stderr
