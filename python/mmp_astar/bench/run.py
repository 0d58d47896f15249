"""A benchmark run: the --out folder locked and prepared (``out_dir``), every
query not yet in the results stream (``resume``) run on an executor, its rows
streamed to ``OUT/results.jsonl`` (docs/design.md section 13).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .. import __version__
from ..errors import InputError, MMPError, option
from ..guidance.planner import CORRIDOR, CORRIDOR_GUIDE
from ..options import resolve_heuristic
from ..robot import Robot
from .datasets import Item
from .methods import Method, MethodNames, Methods, method_setting
from .options import DEFAULT_METHODS, RunOptions, takes_run_options
from .out_dir import check_apart, has_rows, prepare_out_dir, remove_empty_run, response_cache_path
from .resume import check_resume
from .tasks import PlannerSpec, QueryTask, error_row

# ------------------------------------------------------------------ the run loop


@dataclass
class RunOutcome:
    rows: List[dict]  # every row of the run so far, in dataset order
    total: int  # queries in the dataset (after --limit)
    carried: int  # queries finished by an earlier session (--resume)
    finished: int  # queries finished in this session
    seconds: float
    dropped: List[str] = field(default_factory=list)  # rows of the earlier session left out, and why


def _progress(total: int, initial: int):
    """A tqdm bar on stderr (done/total, rate, ETA), only on a terminal."""
    import sys

    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="query",
        file=sys.stderr,
        dynamic_ncols=True,
        disable=not sys.stderr.isatty(),
        leave=False,
    )


class _NoStream:
    """The results stream (or samples file) of a run with no folder, or of a
    run logging no samples: the rows stay in memory."""

    def write_query(self, rows) -> None:
        pass

    def close(self) -> None:
        pass


def check_strict(items: Sequence[Item]) -> None:
    """--strict: a query that cannot be planned stops the run before any query."""
    bad = next((it for it in items if it.problem), None)
    if bad is not None:
        assert bad.problem is not None  # picked for its problem
        raise InputError(f"{option('strict', True)}: {bad.qid}: {bad.problem[1]}")


def run_items(
    items: Sequence[Item],
    methods: Sequence[Method],
    *,
    planner_spec: Optional[PlannerSpec],
    search_options: dict,
    out,
    settings: dict,
    info: dict,
    executor,
    resume: bool = False,
    strict: bool = False,
    cache=None,
    log_samples: str = "on",
    robot: Optional[Robot] = None,
) -> RunOutcome:
    """Run every query not yet in ``OUT/results.jsonl`` and stream its rows there.

    ``settings``: what shapes the rows (compared on --resume, stored in
    run.json with ``info``). ``cache``: the driver's ResponseCache, where the
    replies that come back from workers are stored (Dask). Raises InputError
    under ``strict`` at the first query that cannot be planned.
    ``log_samples``: what the model stages said, per query, to
    ``OUT/samples.jsonl`` just before the query's rows (``bench.samples``:
    off, on, full); on resume the file keeps exactly the kept queries' lines.
    ``robot``: every query plans on its map as that robot does (``bench.robot``).
    """
    from pathlib import Path

    from .results import RESULTS_FILE, ResultsWriter, write_run
    from .samples import SAMPLES_FILE, check_log_samples, read_samples, skipped_phrase, write_files

    out = Path(out) if out is not None else None
    t0 = time.perf_counter()
    if strict:
        check_strict(items)
    check_log_samples(log_samples)
    kept: List[dict] = []
    kept_samples: List[dict] = []
    dropped: List[str] = []
    if resume and out is None:
        raise InputError("resume needs the folder of the run to continue (out)")
    if resume:
        resumed = check_resume(out, methods, items, settings, info)
        kept = [r for rows in resumed.done.values() for r in rows]
        dropped = list(resumed.notes)
        position = {it.qid: it.index for it in items}
        for r in kept:
            r["index"] = position[r["qid"]]  # the dataset's order, whatever the stream says
        bad_samples: List[str] = []
        kept_samples = read_samples(out / SAMPLES_FILE, qids={r["qid"] for r in kept}, skipped=bad_samples)
        if bad_samples:  # the file is rewritten below without them
            dropped.append(skipped_phrase(bad_samples))
    if out is not None:
        write_run(out, settings, info)
    done = {r["qid"] for r in kept}
    writer = ResultsWriter(out / RESULTS_FILE, keep=kept) if out is not None else _NoStream()
    # Only a run whose stages call a model logs samples (an offline run writes
    # no samples.jsonl); one logging none still rewrites an earlier session's
    # file to its kept lines: never a line of a query that is run again.
    logging = log_samples != "off" and planner_spec is not None and planner_spec.uses_models
    samples_path = out / SAMPLES_FILE if out is not None else None
    samples = (
        ResultsWriter(samples_path, keep=kept_samples, what="the samples file")
        if samples_path is not None and (logging or os.path.lexists(samples_path))
        else _NoStream()
    )
    rows = list(kept)
    finished = 0
    bar = _progress(len(items), len(done))
    try:
        for it in items:
            if it.problem and it.qid not in done:
                row = error_row(it.qid, it.index, it.group, it.name, *it.problem)
                writer.write_query([row])
                rows.append(row)
                finished += 1
                bar.update(1)
        tasks = (
            QueryTask.of(it, methods, search_options, planner_spec, log_samples, robot)
            for it in items
            if not it.problem and it.qid not in done
        )
        failures = sum(1 for r in rows if r.get("error"))
        bar.set_postfix(failed=failures, refresh=False)
        for result in executor.run(tasks):
            if cache is not None:
                for key, response, model in result.new_replies:
                    cache.put(key, response, model=model)  # before the rows: never a paid reply lost
            # The samples just before the rows: a query whose rows are on disk has
            # its lines too, and a kill between the two writes leaves lines of a
            # query without rows, which --resume drops before running it again.
            if logging and out is not None:
                write_files(out, result.sample_files)  # before the line that names them
                samples.write_query(result.samples)
            writer.write_query(result.rows)
            rows.extend(result.rows)
            finished += 1
            bad_rows = [r for r in result.rows if r.get("error")]
            if bad_rows:
                failures += 1
                bar.set_postfix(failed=failures, refresh=False)
                if strict:
                    raise MMPError(f"{option('strict', True)}: {result.qid}: {bad_rows[0]['error']}")
            bar.update(1)
    finally:
        bar.close()
        writer.close()
        samples.close()
    rows.sort(key=lambda r: r["index"])  # stable: a query's rows stay in method order
    return RunOutcome(rows, len(items), len(done), finished, time.perf_counter() - t0, dropped)


# ------------------------------------------------------------------ the Python API of `mmp bench`

# Settings that shape a benchmark's rows: a resumed run must have the same.
# (Executor, workers, scheduler, concurrency and the cache path may change.)
RUN_SETTINGS = (
    "methods",
    "alpha",
    "alpha_sweep",
    "llm",
    "vlm",
    "prompt",
    "include_size",
    "llm_base_url",
    "vlm_base_url",
    "vlm_size",
    "heuristic",
    "diagonal",
    "compat",
    "mode",
    "decay",
    "pareto",
    "limit",
    "route_table",
    "robot",  # the robot's settings (robot.Robot.settings), None without one
)


@dataclass
class Evaluation:
    """What ``evaluate`` returns: every row of the run (this session's and
    the ones a resumed run kept, in dataset order) and the summary built from
    them, as report.md and summary.json show it."""

    rows: List[dict]
    summary: dict
    methods: List[Method]
    total: int  # queries in the dataset (after limit)
    carried: int  # queries finished by an earlier session (resume)
    finished: int  # queries finished in this call
    seconds: float
    out: Optional[Path] = None
    dropped: List[str] = field(default_factory=list)  # rows of the earlier session left out, and why
    model_calls: dict = field(default_factory=dict)  # metrics.model_calls: the account per model stage
    model_failure: Optional[str] = None  # a stage failed on more than max_failed_calls of its queries
    notes: List[str] = field(default_factory=list)  # names of one setting merged (methods.canonical_methods)
    started: bool = False  # resume was asked, and out held no run yet: this call began it

    @property
    def failed(self) -> int:
        """Queries that gave no result (an error row)."""
        return sum(1 for r in self.rows if r.get("error"))

    @property
    def reference_mismatches(self) -> List[dict]:
        """A* rows whose length differs from the .scen's optimal length
        (searched with the rule it assumes; report.md lists them)."""
        return [r for r in self.rows if r.get("reference_check") == "mismatch"]


@dataclass
class RunPlan:
    """What a run will do, worked out before anything is written or sent
    (``prepare_run``): the same for ``evaluate`` and its dry run
    (``bench.estimate.estimate``), so both refuse the same input and skip the
    same queries."""

    items: List[Item]  # the dataset's queries (after limit), those with a problem included
    methods: List[Method]
    spec: Optional[PlannerSpec]  # the model stages; None when no method uses one
    search_options: dict
    settings: dict  # what shapes the rows (run.json, compared on resume)
    info: dict  # the rest of run.json
    scheduler: Optional[str]
    notes: List[str] = field(default_factory=list)  # names of one setting merged (methods.canonical_methods)
    robot: Optional[Robot] = None  # every map inflated for this robot (bench.robot)


def prepare_run(dataset, methods: Methods, options: RunOptions) -> RunPlan:
    """Load the dataset for a run of ``methods`` with ``options`` (already
    checked: ``RunOptions``) and check what only the dataset, the methods and
    the environment tell (no file written, no endpoint reached): the run's
    plan. Bad input raises InputError."""
    from .cluster import check_scheduler_address, connect_timeout, import_distributed
    from .datasets import dataset_diagonal, dataset_digests, load_dataset
    from .methods import parse_methods
    from .tasks import planner_spec

    o = options
    scheduler = o.scheduler
    if o.executor == "dask" and not scheduler:
        scheduler = os.environ.get("MMP_DASK_SCHEDULER") or None
        if scheduler:
            check_scheduler_address(scheduler, "$MMP_DASK_SCHEDULER")
    if scheduler:
        connect_timeout()  # a bad $MMP_DASK_CONNECT_TIMEOUT is bad input too, before anything is written
    notes: List[str] = []
    method_list = parse_methods(methods, sweep=o.alpha_sweep, pareto=o.pareto, notes=notes)
    if not any(m.kind == "astar" for m in method_list):
        method_list.insert(0, Method("astar", "astar"))  # every ratio is against A*
    if o.executor == "dask":
        import_distributed()  # a one-line error naming the extra, before anything is written
    items = load_dataset(str(dataset), compat=o.compat)
    if o.limit is not None:
        items = items[: o.limit]
    robot = o.robot
    if robot is not None:  # a start or goal in the inflated zone: its query is skipped, with the reason
        from .robot import mark_zone_problems

        mark_zone_problems(items, robot)
    diagonal = dataset_diagonal(items) if o.diagonal is None else o.diagonal
    spec = planner_spec(
        method_list, llm=o.llm, vlm=o.vlm, compat=o.compat, diagonal=diagonal, cluster=o.executor == "dask"
    )
    guide = spec is not None and spec.llm.parsed.kind == "coarse"  # the route table is the coarse guide's
    if not guide and any(m.kind == CORRIDOR for m in method_list):
        raise InputError(CORRIDOR_GUIDE)  # before anything is written (design.md section 5.8)
    if o.route_table and not guide:
        raise InputError(
            f"{option('route_table', True)} is a setting of the offline guide coarse: it needs "
            f"{option('llm', 'coarse')} and a guided method"
        )
    # "auto" resolved once for the run, so run.json names the heuristic its rows ran with
    # (reference mode: euclidean, as before "auto" existed, so a resume still matches).
    heuristic = resolve_heuristic(o.heuristic, diagonal, o.mode, o.compat)
    search_options = dict(heuristic=heuristic, diagonal=diagonal, compat=o.compat, mode=o.mode)
    # The settings as given, but for the rule the dataset chose, the heuristic it resolves and the guide's route table.
    # The names' defaults as given (run.json has always kept them; None: the paper's).
    alpha, decay = (methods.alpha, methods.decay) if isinstance(methods, MethodNames) else (None, None)
    given = dict(
        methods=methods,
        alpha=alpha,
        decay=decay,
        diagonal=diagonal,
        heuristic=heuristic,
        route_table=bool(o.route_table) if guide else None,
        llm=o.llm.spec,  # the specs as given (None: the slot's default), as run.json has always kept them
        vlm=o.vlm.spec,
        robot=None if robot is None else robot.settings(),
    )
    settings: Dict[str, Any] = {k: given[k] if k in given else getattr(o, k) for k in RUN_SETTINGS}
    fingerprint, files = dataset_digests(str(dataset))
    settings.update(methods=[m.name for m in method_list], dataset=fingerprint, queries=len(items))
    info: Dict[str, Any] = {
        "package_version": __version__,  # the one that ran (the reports' header)
        "command": o.command,
        "dataset_path": str(Path(dataset).resolve()),
        "dataset_files": files,  # each query file's SHA-256: a --resume refusal names those that differ
        "qids": [it.qid for it in items],
        "methods": len(method_list),
        "title": f"Benchmark: {dataset}",
        "executor": o.executor,
        # Each method's setting in full (alpha beside its decay schedule), whatever
        # defaults filled in: the record of what the rows ran (design.md section 5.7).
        "method_settings": {m.name: method_setting(m) for m in method_list},
    }
    return RunPlan(items, method_list, spec, search_options, settings, info, scheduler, notes, robot)


@takes_run_options
def evaluate(
    dataset, methods: Methods = DEFAULT_METHODS, *, options: Optional[RunOptions] = None, **keywords
) -> Evaluation:
    """Run ``methods`` on every query of ``dataset``: what ``mmp bench`` does.

    The options are ``options`` (a ``RunOptions``; default: its defaults)
    with the fields given as keywords replaced: ``evaluate(dataset, methods,
    llm=..., out=...)`` or ``evaluate(dataset, methods,
    options=RunOptions(llm=..., out=...))``; a keyword that names no field
    is a TypeError, a bad value an InputError (``RunOptions``' check).

    ``dataset``: a folder of query files, an LLM-A* environment list or a
    MovingAI .scen. ``methods``: the ``--methods`` grammar's text (or a
    ``MethodNames``), or a list of names and ``Method``s (A* is added when
    missing: every ratio is against it). ``llm`` / ``vlm``: stage specs
    (``coarse`` / ``clearance`` by default, ``PROVIDER:MODEL``, ``replay:...``).
    With ``out`` (a folder) the rows stream to ``out/results.jsonl`` as
    queries finish, the folder is locked for the run, ``resume`` continues a
    run there (the same settings), and report.md, results.csv, summary.json
    and the plots are written; ``cache`` defaults to ``out/responses.sqlite``
    when a stage calls a model. Without ``out`` nothing is written.
    ``executor``: ``threads`` (``workers`` threads) or ``dask`` (a
    LocalCluster of ``workers`` processes, or the cluster at ``scheduler``).
    ``max_failed_calls``: the share of its queries a model stage may fail on
    before the run counts as failed (``model_failure`` says which stage, the
    share and the first error; every row is still written). ``diagonal``
    None: the dataset's convention (no-corner-cut for a MovingAI .scen or
    .map, always for the others; ``datasets.dataset_diagonal``), recorded in
    run.json as the rule used. ``log_samples``: ``OUT/samples.jsonl``, one
    line per query and model stage that called a model (``on``), also the
    prompt text and the VLM images under ``OUT/samples/`` (``full``), or none
    (``off``); it may change between sessions. Each method's alpha and
    decay are its own: ``mmp-astar`` is the paper's 0.7 and per-switch
    (design.md section 5.7), ``mmp-astar@0.9/normalised`` names others, and
    ``MethodNames(text, alpha=..., decay=...)`` sets those of the names that
    name none (``--alpha`` / ``--decay``); two names of one setting run once,
    under the first (``Evaluation.notes`` says so). ``route_table``: the
    offline guide ``coarse`` builds its all-pairs route table per map (off by
    default; the rows' ``guide_build_operations`` count it). ``prices``: USD per million
    tokens per model stage, ``{"llm": (price_in, price_out), "vlm": ...}``:
    the Model calls account (report.md, summary.json) gives each stage's
    cost, per stage and per query (run.json keeps them for ``mmp report``).
    ``robot_radius`` (and ``inflation_radius``, ``cost_scaling_factor``,
    ``cost_travel_multiplier``: Nav2's, its defaults): every map inflated for
    a robot of that size, every method planning on its travel costs; the rows
    add ``cost`` and ``clearance``, run.json's settings ``robot``, and a query
    whose start or goal lies in the inflated zone is an error row with the
    reason (design.md section 14.4).
    ``bench.estimate.estimate`` takes the same arguments and says what the
    run would send, sending nothing. Bad input raises InputError before
    anything is written.
    """
    from .metrics import prices_json
    from .reports import write_outputs

    o = RunOptions.of(options, keywords, "evaluate")
    prices = o.stage_prices
    plan = prepare_run(dataset, methods, o)
    items, method_list, spec, search_options, settings, info = (
        plan.items,
        plan.methods,
        plan.spec,
        plan.search_options,
        plan.settings,
        plan.info,
    )
    if prices:
        info["prices"] = prices_json(prices)  # run.json: mmp report prices the run's tokens again
    resume = o.resume

    def run(folder: Optional[Path]) -> Evaluation:
        from .served import ask_listings, run_models, with_served

        cache_path = response_cache_path(o.cache, folder, spec)
        ex, driver_cache = _executor(o.executor, o.workers, plan.scheduler, spec, cache_path, o.cache_mode)
        # What each stage is, and what the servers list (one GET /models per
        # model stage and run; a replay sends nothing): run.json's record.
        models = run_models(spec)
        if spec is not None and spec.uses_models and spec.cache_mode != "replay":
            ask_listings(models, spec)
        info["models"] = models
        try:
            outcome = run_items(
                items,
                method_list,
                planner_spec=spec,
                search_options=search_options,
                out=folder,
                settings=settings,
                info=info,
                executor=ex,
                resume=resume,
                strict=o.strict,
                cache=driver_cache,
                log_samples=o.log_samples,
                robot=plan.robot,
            )
        finally:
            if driver_cache is not None:
                driver_cache.close()
        from .metrics import model_calls, model_failure, summarize

        # The ids the replies named, counted over the rows: run.json again, whole.
        info["models"] = with_served(models, outcome.rows)
        if folder is not None:
            from .results import left_out_note, reports_lock, write_run
            from .samples import skipped_note

            write_run(folder, settings, info)
            note = left_out_note(outcome.dropped, "the earlier session's rows")
            skipped: List[str] = []
            with reports_lock(folder):  # after any `mmp report` made during the run: these are the last
                samples = _samples_of(folder, outcome.rows, skipped)
                summary = write_outputs(
                    outcome.rows,
                    folder,
                    title=info["title"],
                    command=o.command,
                    note=" ".join(n for n in (note, skipped_note(skipped)) if n),
                    samples=samples,
                    prices=prices,
                    models=info["models"],
                    version=info["package_version"],
                    robot=settings["robot"],
                )["summary"]
        else:
            results = [r for r in outcome.rows if not r.get("error")]
            summary = summarize(results) if results else {}
        calls = model_calls(outcome.rows, prices, models=info["models"])
        return Evaluation(
            outcome.rows,
            summary,
            method_list,
            outcome.total,
            outcome.carried,
            outcome.finished,
            outcome.seconds,
            folder,
            outcome.dropped,
            calls,
            model_failure(calls, o.max_failed_calls),
            plan.notes,
        )

    if o.out is None:
        return run(None)
    check_apart(str(o.out), str(dataset))
    folder = prepare_out_dir(str(o.out), force=o.force, resume=resume)
    started = resume and not folder.resuming
    resume = folder.resuming
    try:
        ev = run(folder.path)
        ev.started = started
        return ev
    except BaseException:
        # A run that failed or was interrupted before its first row leaves
        # nothing behind, so the same command can simply be run again.
        if folder.fresh and not has_rows(folder.path):
            remove_empty_run(folder)
        raise
    finally:
        folder.lock.release()


def _samples_of(out: Path, rows: Sequence[dict], skipped: Optional[List[str]] = None) -> List[dict]:
    """The sample lines of the rows' queries in OUT/samples.jsonl (none when there is no file)."""
    from .samples import SAMPLES_FILE, read_samples

    return read_samples(out / SAMPLES_FILE, qids={r["qid"] for r in rows}, skipped=skipped)


def _executor(kind: str, workers: int, scheduler: Optional[str], spec, cache_path: Optional[str], cache_mode: str):
    """(executor, the driver's cache or None). On Dask the driver's cache is the
    one writer; workers get the replies they may use with their task."""
    from ..guidance.cache import ResponseCache
    from .executors import DaskExecutor, ThreadExecutor
    from .tasks import build_stages, prefetcher

    if kind != "dask":
        stages = build_stages(spec, cache_path=cache_path) if spec is not None else None
        return ThreadExecutor(workers, stages), None
    cache = ResponseCache(cache_path, mode="rw" if cache_mode == "rw" else "replay") if cache_path else None
    if spec is not None and spec.uses_models and spec.cache_mode == "replay" and cache is None:
        raise InputError("replay needs a response cache: give --cache PATH")
    replies_for = prefetcher(spec, cache) if cache is not None and spec is not None and spec.uses_models else None
    try:
        return DaskExecutor(workers, scheduler, replies_for=replies_for), cache
    except BaseException:
        if cache is not None:
            cache.close()
        raise
