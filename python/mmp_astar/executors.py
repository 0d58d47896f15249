"""Where a benchmark's query tasks run (SPEC section 13).

- :class:`ThreadExecutor` (``--executor threads``, the default): a thread pool
  in this process sharing one Planner (the searches release the GIL; model
  calls wait on the network).
- :class:`DaskExecutor` (``--executor dask``): a Dask distributed cluster, a
  ``LocalCluster`` of worker processes when no scheduler address is given.
  Dask is an optional extra (``pip install .[dask]``), imported only here.

Both run tasks through ``runner.run_task`` and yield ``QueryResult``s as they
complete, in any order, with a bounded number of tasks in flight so that a
run of any size holds only a window of scenes in memory.
"""

from __future__ import annotations

import concurrent.futures as cf
import ipaddress
import math
import os
import re
import time
import uuid
from typing import Callable, Dict, Iterable, Iterator, Optional

from .errors import InputError, MMPError
from .runner import QueryResult, QueryTask, error_row, run_task

# --workers: threads, or worker processes of a LocalCluster, each about 65 MB
# of memory before any query; 256 of them is 16 GB, beyond which a typo (an
# extra zero or two) would swap the machine to a halt instead of running.
MAX_WORKERS = 256

# One deadline for reaching a running scheduler (--scheduler): the TCP connect,
# distributed's handshake and one identity call together. distributed's own
# timeout covers the connect alone, so a peer that accepted and never spoke
# held a run for good. MMP_DASK_CONNECT_TIMEOUT (seconds) changes it.
DASK_CONNECT_TIMEOUT_S = 30.0
CONNECT_TIMEOUT_ENV = "MMP_DASK_CONNECT_TIMEOUT"
SCHEDULER_FORM = "tcp://HOST:PORT or tls://HOST:PORT (HOST a name, an IPv4 address or [IPv6]; PORT 1..65535)"
_HOST_LABEL = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?")

DASK_MISSING = "--executor dask needs Dask: pip install 'mmp-astar[dask]' (or: pip install 'dask[distributed]')"


def check_workers(workers: int) -> None:
    if not 1 <= workers <= MAX_WORKERS:
        raise InputError(f"--workers {workers} must be within 1..{MAX_WORKERS} "
                         "(each Dask worker is a process of about 65 MB)")


class ThreadExecutor:
    def __init__(self, workers: int, planner=None):
        check_workers(workers)
        self.workers = workers
        self.planner = planner
        self._pool: Optional[cf.ThreadPoolExecutor] = None

    def run(self, tasks: Iterable[QueryTask]) -> Iterator[QueryResult]:
        if self.workers == 1:
            for task in tasks:
                yield run_task(task, self.planner)
            return
        self._pool = cf.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="mmp-query")
        window = 2 * self.workers
        pending: set = set()
        it = iter(tasks)
        try:
            while True:
                while len(pending) < window:
                    task = next(it, None)
                    if task is None:
                        break
                    pending.add(self._pool.submit(run_task, task, self.planner))
                if not pending:
                    return
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()  # run_task turns every query's failure into a row
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            # An interrupted run does not wait for queries in flight: they are
            # not in results.jsonl yet, and a resumed run does them again.
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None


def import_distributed():
    """The distributed package, or InputError saying how to install the extra."""
    try:
        import distributed
    except ImportError:
        raise InputError(DASK_MISSING) from None
    return distributed


def check_scheduler_address(text: str, what: str = "--scheduler") -> str:
    """``text`` if it is tcp://HOST:PORT or tls://HOST:PORT, else InputError.
    Checked before anything is written: distributed took 40 s to turn
    "foo" or "tcp://[::1" into a traceback."""
    scheme, sep, rest = text.partition("://")
    host, port = "", ""
    if sep and scheme in ("tcp", "tls"):
        if rest.startswith("["):
            inside, bracket, after = rest[1:].partition("]")
            if bracket and after.startswith(":") and _ipv6(inside):
                host, port = inside, after[1:]
        else:
            name, _, port = rest.rpartition(":")
            host = name if _ipv4_or_name(name) else ""
    if not (host and port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        raise InputError(f"{what} {text!r} is not {SCHEDULER_FORM}")
    return text


def _ipv6(text: str) -> bool:
    try:
        ipaddress.IPv6Address(text)
    except ValueError:
        return False
    return True


def _ipv4_or_name(text: str) -> bool:
    if re.fullmatch(r"[0-9.]+", text):  # all digits and dots: an IPv4 address or nothing
        try:
            ipaddress.IPv4Address(text)
        except ValueError:
            return False
        return True
    labels = text[:-1].split(".") if text.endswith(".") else text.split(".")
    return len(text) <= 253 and all(_HOST_LABEL.fullmatch(label) for label in labels)


def connect_timeout() -> float:
    """The deadline for reaching a scheduler: DASK_CONNECT_TIMEOUT_S, or
    $MMP_DASK_CONNECT_TIMEOUT seconds."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV, "").strip()
    if not text:
        return DASK_CONNECT_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise InputError(f"${CONNECT_TIMEOUT_ENV} {text!r} must be seconds, > 0 and at most 3600")
    return value


def probe_scheduler(distributed, address: str, timeout_s: float) -> None:
    """MMPError unless a Dask scheduler answers at ``address`` within
    ``timeout_s`` seconds, all steps together. Whatever a peer that is no
    scheduler makes distributed raise (an SSH banner read as a frame length
    was a MemoryError for 2.82 EiB) becomes one line."""
    import asyncio

    from distributed.comm import CommClosedError, connect

    where = f"cannot reach the Dask scheduler {address}"
    no_answer = f"{where}: no answer within {timeout_s:g} s"
    connection_args = distributed.Security().get_connection_args("client")  # tls:// as Client would
    if address.startswith("tls://") and connection_args.get("ssl_context") is None:
        # Else distributed's complaint would read as a peer that is no scheduler.
        raise InputError(f"--scheduler {address}: tls:// needs Dask's client TLS settings "
                         "(distributed.comm.tls.ca-file and .client.cert), and none are configured")

    async def ask():
        # distributed retries a refused connect; it gives up (up to) a second
        # before the overall deadline so that its reason reaches the message.
        comm = await connect(address, timeout=timeout_s - min(1.0, timeout_s / 2), **connection_args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(ask(), timeout_s))
    except asyncio.TimeoutError:
        raise MMPError(no_answer) from None
    except CommClosedError:  # the peer hung up mid-handshake
        raise MMPError(f"{where}: it did not answer as a Dask scheduler") from None
    except OSError as exc:  # distributed retries a refused connect until the deadline
        cause = exc
        while cause.__cause__ is not None:  # distributed wraps the socket's error twice
            cause = cause.__cause__
        reason = "connection refused" if isinstance(cause, ConnectionRefusedError) else (
            f"{cause.__class__.__name__}: {cause}")
        raise MMPError(f"{no_answer} ({reason})") from None
    except Exception:  # noqa: BLE001 - any failure of a peer's reply is the same one line
        raise MMPError(f"{where}: it did not answer as a Dask scheduler") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise MMPError(f"{where}: it did not answer as a Dask scheduler")


def cluster_limiter(name: str, max_leases: int):
    """A cluster-wide bound on calls in flight to one endpoint: a named
    ``distributed.Semaphore`` (a context manager), for a ChatClient's limiter."""
    distributed = import_distributed()
    return distributed.Semaphore(max_leases=max_leases, name=name)


class DaskExecutor:
    """Tasks on a Dask cluster. ``scheduler``: ``tcp://HOST:PORT`` of a running
    cluster; None starts a LocalCluster of ``workers`` processes (one thread each).
    ``replies_for``: gives a task the cached replies it may replay (the driver
    holds the cache; workers need no shared disk)."""

    def __init__(self, workers: int, scheduler: Optional[str] = None,
                 replies_for: Optional[Callable[[QueryTask], Dict]] = None):
        check_workers(workers)
        distributed = import_distributed()
        self._distributed = distributed
        self.replies_for = replies_for
        self.cluster = None
        try:
            if scheduler:
                check_scheduler_address(scheduler)
                timeout_s = connect_timeout()
                start = time.monotonic()
                probe_scheduler(distributed, scheduler, timeout_s)
                # It answered as a scheduler: the Client gets what is left of the deadline.
                left = max(1.0, timeout_s - (time.monotonic() - start))
                self.client = distributed.Client(scheduler, timeout=f"{left:.1f}s", set_as_default=False)
            else:
                self.cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                        dashboard_address=None, silence_logs=40)
                self.client = distributed.Client(self.cluster, set_as_default=False)
        except OSError as exc:
            raise MMPError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        self.window = max(8, 4 * max(1, sum(self.client.nthreads().values()) or workers))

    def run(self, tasks: Iterable[QueryTask]) -> Iterator[QueryResult]:
        distributed = self._distributed
        owner: Dict = {}
        it = iter(tasks)
        queue = None

        def submit_next():
            task = next(it, None)
            if task is None:
                return None
            if self.replies_for is not None:
                task.replies = self.replies_for(task)
            # pure=False: a query rerun (a resumed run) is a new task, never a stale result.
            fut = self.client.submit(run_task, task, key=f"mmp-query-{task.index}-{uuid.uuid4().hex[:8]}",
                                     pure=False)
            owner[fut.key] = task
            if queue is not None:
                queue.add(fut)
            return fut

        try:
            first = [f for f in (submit_next() for _ in range(self.window)) if f is not None]
            if not first:
                return
            queue = distributed.as_completed(first, loop=self.client.loop)
            for fut in queue:
                task = owner.pop(fut.key)
                try:
                    result = fut.result()
                except distributed.KilledWorker as exc:
                    result = QueryResult(task.qid, [error_row(task.qid, task.index, task.group, task.name,
                                                              "worker died", f"workers kept dying on it ({exc})")])
                except Exception as exc:  # noqa: BLE001 - reported on the query's row
                    result = QueryResult(task.qid, [error_row(task.qid, task.index, task.group, task.name,
                                                              "internal error", f"{exc.__class__.__name__}: {exc}")])
                fut.release()
                submit_next()
                yield result
        finally:
            self.close()  # futures still queued are released with the client

    def close(self) -> None:
        try:
            self.client.close(timeout=10)
        except Exception:  # noqa: BLE001 - closing is best effort
            pass
        if self.cluster is not None:
            try:
                self.cluster.close(timeout=10)
            except Exception:  # noqa: BLE001
                pass
            self.cluster = None
