"""Where a benchmark's query tasks run (docs/design.md section 13).

- :class:`ThreadExecutor` (``--executor threads``, the default): a thread pool
  in this process sharing one pair of stages (the searches release the GIL; model
  calls wait on the network).
- :class:`DaskExecutor` (``--executor dask``): a Dask distributed cluster, a
  ``LocalCluster`` of worker processes when no scheduler address is given.
  Dask is an optional extra (``pip install .[dask]``), imported only here.

Both run tasks through ``tasks.run_task`` and yield ``QueryResult``s as they
complete, in any order, with a bounded number of tasks in flight so that a
run of any size holds only a window of scenes in memory.
"""

from __future__ import annotations

import concurrent.futures as cf
import time
import uuid
from typing import Callable, Dict, Iterable, Iterator, Optional

from ..errors import InputError, MMPError, option
from .cluster import (
    check_scheduler_address,
    connect_timeout,
    import_distributed,
    probe_scheduler,
)
from .local_cluster import LocalClusterProcess
from .tasks import QueryResult, QueryTask, error_row, run_task

# --workers: threads, or worker processes of a LocalCluster, each about 65 MB
# of memory before any query; 256 of them is 16 GB, beyond which a typo (an
# extra zero or two) would swap the machine to a halt instead of running.
MAX_WORKERS = 256


def check_workers(workers: int) -> None:
    if not 1 <= workers <= MAX_WORKERS:
        raise InputError(
            f"{option('workers', workers)} must be within 1..{MAX_WORKERS} "
            "(each Dask worker is a process of about 65 MB)"
        )


class ThreadExecutor:
    def __init__(self, workers: int, stages=None):
        check_workers(workers)
        self.workers = workers
        self.stages = stages  # (llm, vlm), built once for the run (tasks.build_stages); None: no stage
        self._pool: Optional[cf.ThreadPoolExecutor] = None

    def run(self, tasks: Iterable[QueryTask]) -> Iterator[QueryResult]:
        if self.workers == 1:
            for task in tasks:
                yield run_task(task, self.stages)
            return
        self._pool = cf.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="mmp-query")
        window = 2 * self.workers
        pending: set = set()
        it = iter(tasks)
        try:
            while True:
                while len(pending) < window:
                    next_task = next(it, None)
                    if next_task is None:
                        break
                    pending.add(self._pool.submit(run_task, next_task, self.stages))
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


def _failed(task: QueryTask, reason: str, message: str) -> QueryResult:
    """The query's one error row, for a task the cluster could not run."""
    return QueryResult(task.qid, [error_row(task.qid, task.index, task.group, task.name, reason, message)])


class DaskExecutor:
    """Tasks on a Dask cluster. ``scheduler``: ``tcp://HOST:PORT`` of a running
    cluster; None starts a LocalCluster of ``workers`` processes (one thread each).
    ``replies_for``: gives a task the cached replies it may replay (the driver
    holds the cache; workers need no shared disk)."""

    def __init__(
        self, workers: int, scheduler: Optional[str] = None, replies_for: Optional[Callable[[QueryTask], Dict]] = None
    ):
        check_workers(workers)
        distributed = import_distributed()
        self._distributed = distributed
        self.replies_for = replies_for
        self.cluster: Optional[LocalClusterProcess] = None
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
                # In a process of its own session: a Ctrl-C reaches only this driver.
                self.cluster = LocalClusterProcess(workers)
                self.client = distributed.Client(self.cluster.address, set_as_default=False)
        except BaseException as exc:
            if self.cluster is not None:  # started, then the client failed or Ctrl-C came
                self.cluster.close()
            if isinstance(exc, OSError):
                where = scheduler or "of the local cluster"
                raise MMPError(f"cannot reach the Dask scheduler {where}: {exc}") from None
            raise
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
            fut = self.client.submit(run_task, task, key=f"mmp-query-{task.index}-{uuid.uuid4().hex[:8]}", pure=False)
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
                    result = _failed(task, "worker died", f"workers kept dying on it ({exc})")
                except Exception as exc:  # noqa: BLE001 - reported on the query's row
                    result = _failed(task, "internal error", f"{exc.__class__.__name__}: {exc}")
                fut.release()
                submit_next()
                yield result
        except BaseException as exc:
            if not isinstance(exc, Exception):
                # Ctrl-C, SIGTERM (which a batch system also sends the cluster) or an
                # abandoned run: the client's warnings about tasks it can no longer
                # gather are no news.
                import logging

                logging.getLogger("distributed").setLevel(logging.ERROR)
            raise
        finally:
            self.close()  # futures still queued are released with the client

    def close(self) -> None:
        try:
            self.client.close(timeout=10)
        except Exception:  # noqa: BLE001 - closing is best effort
            pass
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
