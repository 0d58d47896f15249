"""The LocalCluster of ``--executor dask`` without ``--scheduler``, run in a
process of its own session (docs/design.md section 13).

Why a process of its own: a terminal's Ctrl-C goes to its whole foreground
process group. A LocalCluster started by the driver puts its worker
processes in that group, and each printed a KeyboardInterrupt traceback
while the driver was closing them anyway. Neither a blocked signal mask
(multiprocessing's spawn clears it in the child) nor an ignored SIGINT in the
driver (it would drop a Ctrl-C pressed during the start) can be handed to
them. In a session of its own the cluster never hears the terminal; the
driver alone answers Ctrl-C and closes the cluster.

Lifetime: the host serves until its stdin, a pipe from the driver, reaches
end of file, so a driver killed by SIGKILL takes its cluster with it. The
driver kills the host's whole process group if it has not gone within a
deadline.

Run as ``python -m mmp_astar.bench.local_cluster WORKERS``: it prints the
scheduler's address (or ``error: ...``) as its first line.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from typing import List, Optional

from ..errors import MMPError

# Starting N worker processes imports distributed and our package in each:
# 2-5 s on a quiet 2-core machine, much more on a loaded one.
START_TIMEOUT_S = 120.0
CLOSE_TIMEOUT_S = 15.0


class LocalClusterProcess:
    """A LocalCluster of ``workers`` one-thread worker processes in a child
    process of its own session; ``address`` is its scheduler's."""

    def __init__(self, workers: int, start_timeout_s: float = START_TIMEOUT_S):
        self.proc_status: Optional[int] = None  # the host's exit status once closed
        self.proc: Optional[subprocess.Popen] = subprocess.Popen(
            [sys.executable, "-m", __name__, str(int(workers))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            start_new_session=True,
        )
        try:
            line = self._first_line(start_timeout_s)
        except BaseException:  # a Ctrl-C during the start too: nothing may be left running
            self.close()
            raise
        if not line.startswith(("tcp://", "tls://")):
            self.close()
            why = line.removeprefix("error: ") or f"it exited with status {self.proc_status}"
            raise MMPError(f"the local Dask cluster did not start: {why}")
        self.address = line

    def _first_line(self, timeout_s: float) -> str:
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        data = b""
        end = time.monotonic() + timeout_s
        while b"\n" not in data:
            left = end - time.monotonic()
            if left <= 0:
                return f"error: no scheduler address within {timeout_s:g} s"
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 4096)
                if not chunk:
                    break  # it exited before saying anything
                data += chunk
        return data.split(b"\n", 1)[0].decode("utf-8", "replace").strip()

    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
        """End of file on the host's stdin asks it to close the cluster; past
        ``timeout_s`` its process group (the host and its workers) is killed."""
        proc, self.proc = self.proc, None
        if proc is None:
            return
        try:
            if proc.stdin is not None:
                proc.stdin.close()
            proc.wait(timeout=timeout_s)
        except BaseException:  # a timeout, or a second Ctrl-C while waiting
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            proc.wait()
        finally:
            if proc.stdout is not None:
                proc.stdout.close()
            self.proc_status = proc.returncode


def _on_sigterm(signum, frame) -> None:
    import logging

    # The driver is ending too: its last requests failing is no news worth a log line.
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    sys.exit(128 + signum)


def main(argv: Optional[List[str]] = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    # SIGTERM (a batch system ending the job sends it to every process) closes
    # the cluster as end of file does, rather than leaving its semaphores to
    # multiprocessing's resource tracker, which then warns about them.
    signal.signal(signal.SIGTERM, _on_sigterm)
    import distributed

    try:
        cluster = distributed.LocalCluster(
            n_workers=int(args[0]),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            # The scheduler serves HTTP (health, metrics) even without a
            # dashboard, by default on port 8787 of every interface, and warns
            # when another cluster holds it: loopback, any free port.
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=40,
        )
    except Exception as exc:  # noqa: BLE001 - said on the one line the driver reads
        print(f"error: {exc.__class__.__name__}: {exc}".replace("\n", " "), flush=True)
        return 1
    try:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.buffer.read()  # returns at end of file: the driver closed it, or died
        # Workers first: a scheduler closed under them logs heartbeat errors.
        cluster.scale(0)
    finally:
        cluster.close(timeout=10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
