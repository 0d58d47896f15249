"""A canary API key and the two halves of a leak check: run `mmp` with the
key in its environment only, then look for it in both output streams and
every file a command left (tests/guidance/test_secrets.py and
test_hostile_cli.py)."""

from __future__ import annotations

import os
from pathlib import Path

from run_helpers import mmp, mmp_process

CANARY = "sk-canary-secrets-9b7e4d21-DO-NOT-LEAK"
KEY_ENV = "MMP_CANARY_API_KEY"


def run_cli_with_canary(args, *, cwd: Path, debug: bool = False, timeout: float = 60, process: bool = False):
    """``mmp [--debug] ARGS`` with the canary in the environment (and in the
    environment only): in this process (run_helpers.mmp), or with ``process``
    in a real one (``python -m mmp_astar.cli``). Returns the CompletedProcess,
    stdout and stderr as bytes."""
    env = {k: v for k, v in os.environ.items() if not k.endswith("_API_KEY")}
    env[KEY_ENV] = CANARY
    env.pop("HTTP_PROXY", None), env.pop("HTTPS_PROXY", None)
    argv = (["--debug"] if debug else []) + [str(a) for a in args]
    proc = (mmp_process if process else mmp)(*argv, cwd=cwd, env=env, timeout=timeout)
    proc.stdout, proc.stderr = proc.stdout.encode(), proc.stderr.encode()
    return proc


def assert_no_canary(proc, folder: Path) -> None:
    """The canary appears in neither output stream nor in any file under ``folder``
    (cache database and its -wal/-shm, results, pictures, logs), as text or bytes."""
    needle = CANARY.encode()
    assert needle not in proc.stdout, "canary in stdout"
    assert needle not in proc.stderr, "canary in stderr"
    files = [p for p in folder.rglob("*") if p.is_file()]
    for p in files:
        assert needle not in p.read_bytes(), f"canary in {p.name}"
