"""Running the `mmp` command as a user does, in a real process, and reading
what a benchmark run left in its folder (shared by the tests of runs)."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path


def mmp(*args, timeout=180, env=None, **kw):
    return subprocess.run([sys.executable, "-m", "mmp_astar.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, **kw)


def _interruptible():
    # A process started with SIGINT ignored (a background job, mutmut's
    # children) passes that on, and Python then keeps ignoring Ctrl-C; the
    # run under test is started as a terminal would start it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_mmp(*args, env=None):
    return subprocess.Popen([sys.executable, "-m", "mmp_astar.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_interruptible)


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
