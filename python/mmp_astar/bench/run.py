"""A benchmark run: the --out folder locked and prepared, every query not yet
in the results stream run on an executor, its rows streamed to
``OUT/results.jsonl`` (docs/design.md section 13).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, List, Optional, Sequence

from ..errors import InputError, MMPError
from .datasets import Item
from .methods import Method
from .tasks import PlannerSpec, QueryTask, error_row

# What `mmp bench` writes into --out (and so all that --force replaces); the
# response cache is kept: its replies were paid for.
BENCH_OUTPUTS = ("results.jsonl", "run.json", "report.md", "results.csv", "summary.json",
                 "operation_ratio_by_group.png", "storage_ratio_by_group.png", "alpha_sweep.png",
                 "pareto_ops.png", "pareto_storage.png", "pareto_all.png",
                 "robustness.json", "robustness.md")


@dataclass
class OutDir:
    """A benchmark's --out folder, locked for this command (results.OutLock)."""

    path: Path
    created: bool      # this command made the folder
    fresh: bool        # it held nothing before this command (made, or empty)
    lock: Any          # results.OutLock; release() when the command ends


def prepare_out_dir(path: str, *, force: bool = False, resume: bool = False) -> OutDir:
    """The --out folder, locked before anything in it is read or changed. A
    folder that holds anything needs --resume (to continue the run in it) or
    --force (to replace this command's own files in it; nothing else there is
    touched). A lock file left by a killed command counts as nothing."""
    from .results import LOCK_FILE, RUN_FILE, OutLock

    if resume and force:
        raise InputError("--resume and --force are exclusive: --resume continues the run in --out, "
                         "--force starts it over")
    out = Path(path).expanduser()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {path}: exists and is not a folder")
    if resume:
        if not out.is_dir():
            raise InputError(f"--resume: {path} holds no run to resume (no such folder)")
        lock = OutLock(out, "bench --resume")
        if not os.path.lexists(out / RUN_FILE):
            lock.release()
            raise InputError(f"--resume: {path} holds no run to resume (no run.json)")
        return OutDir(out, False, False, lock)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {path}: cannot create the folder ({exc.strerror})") from None
    lock = OutLock(out, "bench")
    try:
        others = [p.name for p in out.iterdir() if p.name != LOCK_FILE]
        if others and not force:
            hint = "--resume to continue the run in it, or " if RUN_FILE in others else ""
            raise InputError(f"--out {path}: folder is not empty (use {hint}--force to replace the report files)")
        for name in BENCH_OUTPUTS if others else ():
            try:
                (out / name).unlink()   # a link planted at the name is removed, never followed
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise InputError(f"--out {path}: cannot replace {name} ({exc.strerror})") from None
    except BaseException:
        lock.release()
        raise
    return OutDir(out, created, not others, lock)


def check_apart(out: str, dataset: str) -> None:
    """Refuse an --out inside the dataset (its files would be read as queries
    by later runs, or a group replaced) and a dataset inside --out."""
    o = Path(out).expanduser().resolve()
    d = Path(dataset).expanduser().resolve()
    if o == d or d in o.parents:
        raise InputError(f"--out {out} is inside the dataset {dataset}: choose a folder outside it")
    if o in d.parents:
        raise InputError(f"--dataset {dataset} is inside --out {out}: choose an --out outside the dataset")


# ------------------------------------------------------------------ the run loop


@dataclass
class RunOutcome:
    rows: List[dict]          # every row of the run so far, in dataset order
    total: int                # queries in the dataset (after --limit)
    carried: int              # queries finished by an earlier session (--resume)
    finished: int             # queries finished in this session
    seconds: float
    dropped: List[str] = field(default_factory=list)   # rows of the earlier session left out, and why


def _progress(total: int, initial: int):
    """A tqdm bar on stderr (done/total, rate, ETA), only on a terminal."""
    import sys

    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="query", file=sys.stderr, dynamic_ncols=True,
                disable=not sys.stderr.isatty(), leave=False)


def run_benchmark(items: Sequence[Item], methods: Sequence[Method], *, planner_spec: Optional[PlannerSpec],
                  search_options: dict, out, settings: dict, info: dict, executor, resume: bool = False,
                  strict: bool = False, cache=None) -> RunOutcome:
    """Run every query not yet in ``OUT/results.jsonl`` and stream its rows there.

    ``settings``: what shapes the rows (compared on --resume, stored in
    run.json with ``info``). ``cache``: the driver's ResponseCache, where the
    replies that come back from workers are stored (Dask). Raises InputError
    under ``strict`` at the first query that cannot be planned.
    """
    from pathlib import Path

    from .results import (
        RESULTS_FILE,
        ResultsWriter,
        is_final,
        read_run,
        read_stream,
        settings_difference,
        write_run,
    )

    out = Path(out)
    t0 = time.perf_counter()
    if strict:
        bad = next((it for it in items if it.problem), None)
        if bad is not None:
            raise InputError(f"--strict: {bad.qid}: {bad.problem[1]}")
    kept: List[dict] = []
    dropped: List[str] = []
    if resume:
        before = read_run(out)["settings"]
        diff = settings_difference(before, settings)
        if diff is not None:
            raise InputError(f"--resume: {out} holds a run with other settings ({diff}); "
                             "use the same settings, or another --out")
        state = read_stream(out / RESULTS_FILE, methods=[m.name for m in methods], qids=[it.qid for it in items])
        kept = [r for rows in state.done.values() if all(is_final(r) for r in rows) for r in rows]
        dropped = state.notes()
        position = {it.qid: it.index for it in items}
        for r in kept:
            r["index"] = position[r["qid"]]   # the dataset's order, whatever the stream says
    write_run(out, settings, info)
    done = {r["qid"] for r in kept}
    writer = ResultsWriter(out / RESULTS_FILE, keep=kept)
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
        tasks = (QueryTask.of(it, methods, search_options, planner_spec)
                 for it in items if not it.problem and it.qid not in done)
        failures = sum(1 for r in rows if r.get("error"))
        bar.set_postfix(failed=failures, refresh=False)
        for result in executor.run(tasks):
            if cache is not None:
                for key, response, model in result.new_replies:
                    cache.put(key, response, model=model)   # before the rows: never a paid reply lost
            writer.write_query(result.rows)
            rows.extend(result.rows)
            finished += 1
            bad_rows = [r for r in result.rows if r.get("error")]
            if bad_rows:
                failures += 1
                bar.set_postfix(failed=failures, refresh=False)
                if strict:
                    raise MMPError(f"--strict: {result.qid}: {bad_rows[0]['error']}")
            bar.update(1)
    finally:
        bar.close()
        writer.close()
    rows.sort(key=lambda r: r["index"])  # stable: a query's rows stay in method order
    return RunOutcome(rows, len(items), len(done), finished, time.perf_counter() - t0, dropped)
