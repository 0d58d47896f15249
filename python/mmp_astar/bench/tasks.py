"""Running a benchmark at scale (docs/design.md section 13): one task per query, results
streamed to ``OUT/results.jsonl`` as queries finish, on a thread pool or a
Dask cluster (``executors.py``).

A :class:`QueryTask` carries everything a worker needs and nothing secret: the
scene (pickled as plain data), the query, the methods, the search options,
the model stages as their ``StageConfig``s (:class:`PlannerSpec`: spec, base
URL and the *name* of the key's variable, never the key) and, on a cluster,
the cached replies the query may use. A :class:`QueryResult` carries the
query's rows and the replies the worker got from an endpoint, which the
driver stores in its SQLite cache: the driver is the cache's one writer.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from ..errors import CacheMiss, MMPError
from ..guidance.cache import CachedResponse, ReplyStore
from ..guidance.stage_config import StageConfig
from ..robot import Robot
from .datasets import Item
from .methods import Method
from .query import plan_item

Point = Tuple[int, int]


# ------------------------------------------------------------------ model stages as data


@dataclass(frozen=True)
class PlannerSpec:
    """The model stages of a run, as data a worker rebuilds them from: each
    stage's ``StageConfig`` (a spec text is made one), which names the key's
    variable, never the key."""

    llm: Any  # guidance.StageConfig of the LLM slot
    vlm: Any = None  # that of the VLM slot; None: the methods need no VLM
    compat: Optional[str] = None  # "llm-astar": the published code's waypoint filter (docs/design.md section 5)
    # The coarse guide's waypoint counts the methods ask for (None: its default);
    # one guidance per count and query (bench.guide_waypoint_counts).
    guide_waypoint_counts: Tuple[Optional[int], ...] = (None,)
    diagonal: str = "always"  # the search's move rule, which the offline stages follow
    # Dask: a stage's max_concurrency bounds the calls in flight to its
    # endpoint across the cluster (a named distributed.Semaphore), not per worker.
    cluster: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "llm", StageConfig.of(self.llm, "llm"))
        if self.vlm is not None:
            object.__setattr__(self, "vlm", StageConfig.of(self.vlm, "vlm"))

    @property
    def stages(self) -> Dict[str, StageConfig]:
        """The stages the run has, by slot."""
        return {k: c for k, c in (("llm", self.llm), ("vlm", self.vlm)) if c is not None}

    @property
    def uses_models(self) -> bool:
        """True when a stage calls an endpoint (or replays one from the cache)."""
        return any(c.calls_model for c in self.stages.values())

    @property
    def cache_mode(self) -> str:
        """The run's one response cache's mode (the stages share the cache)."""
        return self.llm.cache_mode


def planner_spec(
    methods,
    *,
    llm: Any = None,
    vlm: Any = None,
    compat: Optional[str] = None,
    diagonal: str = "always",
    cluster: bool = False,
) -> Optional[PlannerSpec]:
    """The model stages the methods need (``llm`` / ``vlm``: a StageConfig, a
    spec text or None, the slot's default), as data; None when no method uses one."""
    from ..guidance.planner import guide_waypoint_counts

    kinds = {m.kind for m in methods}
    if not kinds - {"astar", "wastar"}:
        return None
    needs_vlm = bool(kinds & {"mmp-astar", "llm-vlm-only"})
    return PlannerSpec(
        llm=StageConfig.of(llm, "llm"),
        vlm=StageConfig.of(vlm, "vlm") if needs_vlm else None,
        compat=compat,
        guide_waypoint_counts=tuple(guide_waypoint_counts(methods)),
        diagonal=diagonal,
        cluster=cluster,
    )


def build_stages(
    spec: PlannerSpec, *, cache_path: Optional[str] = None, cache: Optional[ReplyStore] = None, dry_run: Any = None
) -> Tuple[Any, Any]:
    """The stages (llm, vlm) the spec describes, for ``guidance.plan_query``
    (vlm None: no method sees one), with their clients on ``cache_path``
    (SQLite) or on the ``cache`` object (a task's replies). ``dry_run``: a
    ``bench.estimate.DryRun``, whose per-stage stores and sessions the
    clients read and "send" through, with no key (nothing is sent). The
    methods' waypoint counts are checked against the LLM stage here, before
    any query (``guiding.count_guides``)."""
    from ..guidance.factories import Endpoint, make_llm_stage, make_vlm_stage
    from ..guidance.guiding import count_guides

    def wired(which: str) -> Tuple[StageConfig, Endpoint]:
        config = spec.stages[which].replace(cache=cache_path)  # the run's cache file, resolved by the driver
        if dry_run is not None:
            return config, Endpoint(cache=dry_run.store(which), session=dry_run.session(which), keyless=True)
        limiter = None
        if spec.cluster and config.max_concurrency and config.parsed.kind == "model":
            from .cluster import cluster_limiter

            limiter = cluster_limiter(endpoint_name(config), config.max_concurrency)
        return config, Endpoint(cache=cache, limiter=limiter)

    llm = make_llm_stage(*wired("llm"), diagonal=spec.diagonal)
    vlm = make_vlm_stage(*wired("vlm"), diagonal=spec.diagonal) if spec.vlm is not None else None
    count_guides(llm, spec.guide_waypoint_counts)
    return llm, vlm


def endpoint_name(config: StageConfig) -> str:
    """The endpoint a stage talks to (its URL, no secret in it): one limit per endpoint."""
    from ..guidance.secrets import safe_url

    url = config.endpoint_url or config.parsed.provider or ""
    return "mmp-endpoint:" + safe_url(url.rstrip("/"))


# ------------------------------------------------------------------ caches a task carries


class TaskCache:
    """The cache a worker's clients use: per task (per thread, since a worker
    may run several tasks at once on one pair of stages) the replies the driver handed
    over, and a record of the replies the endpoints gave, which travel back with
    the result. A cache.ReplyStore, as cache.ResponseCache is."""

    def __init__(self, mode: str = "rw", local: Optional[threading.local] = None):
        self.mode = mode
        self._local = local if local is not None else threading.local()

    def bind(self, replies: Dict[str, Any]) -> None:
        """Start a task on this thread with these cached replies."""
        self._local.replies = dict(replies)
        self._local.new = []

    @property
    def new(self) -> List[Tuple[str, Any, Optional[str]]]:
        return getattr(self._local, "new", [])

    def in_mode(self, mode: str) -> "TaskCache":
        return TaskCache(mode, self._local)

    def get(self, key: str) -> Optional[CachedResponse]:
        replies = getattr(self._local, "replies", {})
        if key in replies:
            return CachedResponse(replies[key], 0.0)
        if self.mode == "replay":
            raise CacheMiss(f"request {key[:16]}... is not in the replay cache")
        return None

    def put(self, key: str, response: Any, *, model: Optional[str] = None) -> None:
        if self.mode == "rw":
            self._local.replies[key] = response
            self._local.new.append((key, response, model))


# A worker process keeps one pair of stages per spec: building them costs
# more than many searches (the offline guide's per-map abstraction lives
# in its stage), and a Dask worker runs many tasks of one run.
_worker_stages: Dict[str, Tuple[Any, TaskCache]] = {}
_worker_lock = threading.Lock()


def _stages_of(spec: PlannerSpec):
    key = repr(spec)
    with _worker_lock:
        entry = _worker_stages.get(key)
        if entry is None:
            cache = TaskCache(spec.cache_mode)
            entry = _worker_stages[key] = (build_stages(spec, cache=cache), cache)
        return entry


class _PrefetchStop(Exception):
    """The prefetch reached a request the cache does not hold: stop there
    (deliberately not an MMPError, so no failure policy swallows it)."""


class PrefetchCache:
    """Runs in the driver: records the cached replies a query's model stages ask
    for, and stops at the first one the cache does not hold (no request is
    ever sent from here). A cache.ReplyStore over the driver's ``cache``."""

    def __init__(self, cache: ReplyStore):
        self.cache = cache
        self.hits: Dict[str, Any] = {}

    def in_mode(self, mode: str) -> "PrefetchCache":
        return self

    @property
    def path(self) -> Optional[str]:
        """The driver's cache file, named in messages about its entries."""
        return getattr(self.cache, "path", None)

    def get(self, key: str) -> Optional[CachedResponse]:
        try:
            hit = self.cache.get(key)
        except CacheMiss:
            raise _PrefetchStop() from None
        if hit is None:
            raise _PrefetchStop()
        self.hits[key] = hit.response
        return hit

    def put(self, key: str, response: Any, *, model: Optional[str] = None) -> None:
        raise _PrefetchStop()


def prefetcher(spec: PlannerSpec, cache: ReplyStore) -> Callable[["QueryTask"], Dict[str, Any]]:
    """A function giving, for a task, the cached replies its model stages will ask for:
    the stages run here against the cache alone, as far as it holds answers."""
    from dataclasses import replace

    from ..guidance.guiding import count_guides, guide_query

    recorder = PrefetchCache(cache)
    # No request leaves the driver, so its stages need no cluster-wide limiter.
    llm, vlm = build_stages(replace(spec, cluster=False), cache=recorder)
    guides = count_guides(llm, spec.guide_waypoint_counts).values()

    def replies_for(task: "QueryTask") -> Dict[str, Any]:
        recorder.hits = {}
        for stage in guides:  # the model stages alone, as the task's query will run them
            try:
                guide_query(task.scene, task.start, task.goal, stage, vlm, compat=spec.compat or "off")
            except (_PrefetchStop, MMPError):
                pass
        return dict(recorder.hits)

    return replies_for


# ------------------------------------------------------------------ tasks


@dataclass
class QueryTask:
    """One query (the dataset's ``Item`` itself, from the dataset to the
    worker) and everything needed to run every method on it."""

    item: Item  # its scene pickles as plain data
    methods: Tuple[Method, ...]
    search_options: dict
    planner: Optional[PlannerSpec]  # None: the methods use no model stage
    replies: Dict[str, Any] = field(default_factory=dict)
    log_samples: str = "on"  # OUT/samples.jsonl: off | on | full (bench.samples)
    # The run's robot (plain data): the worker inflates the map itself (bench.robot).
    robot: Optional[Robot] = None

    @classmethod
    def of(
        cls,
        item: Item,
        methods: Sequence[Method],
        search_options: dict,
        planner: Optional[PlannerSpec],
        log_samples: str = "on",
        robot: Optional[Robot] = None,
    ) -> "QueryTask":
        # Every caller leaves out the items with a problem; the others have both ends.
        assert item.start is not None and item.goal is not None
        return cls(item, tuple(methods), dict(search_options), planner, log_samples=log_samples, robot=robot)

    # The item's fields that the executors and the prefetch read.
    qid = property(lambda self: self.item.qid)
    index = property(lambda self: self.item.index)
    group = property(lambda self: self.item.group)
    name = property(lambda self: self.item.name)
    scene = property(lambda self: self.item.scene)
    start = property(lambda self: self.item.start)
    goal = property(lambda self: self.item.goal)


@dataclass
class QueryResult:
    qid: str
    rows: List[dict]
    new_replies: List[Tuple[str, Any, Optional[str]]] = field(default_factory=list)
    # OUT/samples.jsonl's lines of this query (plain JSON dicts, scrubbed) and,
    # with --log-samples full, its images {file name under OUT/samples: PNG}.
    samples: List[dict] = field(default_factory=list)
    sample_files: Dict[str, bytes] = field(default_factory=dict)


def error_row(qid: str, index: int, group: str, name: str, reason: str, message: str) -> dict:
    """The one row of a query that could not be run; the message is one line."""
    line = " ".join(str(message).split())
    return {
        "qid": qid,
        "index": index,
        "group": group,
        "query": name,
        "method": None,
        "error": line[:500],
        "reason": reason,
    }


def run_task(task: QueryTask, stages=None) -> QueryResult:
    """Every method on one query. ``stages``: the (llm, vlm) stages shared
    in-process (threads; ``build_stages``); without them they are built here
    from ``task.planner`` on a TaskCache holding ``task.replies`` (a Dask worker)."""
    from .samples import sample_lines, scrubber_of

    cache = None
    samples: List[dict] = []
    files: Dict[str, bytes] = {}
    try:
        if stages is None and task.planner is not None:
            stages, cache = _stages_of(task.planner)
            cache.bind(task.replies)
        rows, results = plan_item(task.item, task.methods, stages, task.search_options, task.robot)
        for r in rows:
            r.update(qid=task.qid, index=task.index)
        if task.log_samples != "off" and stages is not None:
            samples, files = sample_lines(task.qid, results, task.log_samples, scrubber_of(stages))
    except CacheMiss as exc:
        rows = [error_row(task.qid, task.index, task.group, task.name, "replay cache miss", str(exc))]
    except MMPError as exc:
        rows = [error_row(task.qid, task.index, task.group, task.name, "error", f"{exc}")]
    except Exception as exc:  # a bug: reported on its row, the run goes on
        rows = [
            error_row(task.qid, task.index, task.group, task.name, "internal error", f"{exc.__class__.__name__}: {exc}")
        ]
    return QueryResult(task.qid, rows, list(cache.new) if cache is not None else [], samples, files)
