"""A benchmark's --out folder (docs/design.md section 13): the refusals made
before anything is written (not a folder, not empty without --resume or
--force, inside the dataset, links planted where the run writes), the lock
held for the command, and what a failed first start leaves (nothing). Used
alike by the run (``run.evaluate``) and its dry run (``estimate.estimate``),
which makes the same refusals without creating or locking anything.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from ..errors import InputError, option

# What `mmp bench` writes into --out (and so all that --force replaces); the
# response cache is kept: its replies were paid for.
BENCH_OUTPUTS = (
    "results.jsonl",
    "samples.jsonl",
    "run.json",
    "report.md",
    "report.html",
    "results.csv",
    "summary.json",
    "operation_ratio_by_group.png",
    "storage_ratio_by_group.png",
    "alpha_sweep.png",
    "pareto_ops.png",
    "pareto_storage.png",
    "pareto_all.png",
    "robustness.json",
    "robustness.md",
)


@dataclass
class OutDir:
    """A benchmark's --out folder, locked for this command (results.OutLock)."""

    path: Path
    created: bool  # this command made the folder
    fresh: bool  # it held nothing before this command (made, or empty)
    lock: Any  # results.OutLock; release() when the command ends
    resuming: bool = False  # it holds a run this command continues


def prepare_out_dir(path: str, *, force: bool = False, resume: bool = False) -> OutDir:
    """The --out folder, locked before anything in it is read or changed. A
    folder that holds anything needs --resume (to continue the run in it) or
    --force (to replace this command's own files in it; nothing else there is
    touched). A lock file left by a killed command counts as nothing."""
    from .results import LOCK_FILE, RUN_FILE, OutLock

    out = check_out_dir(path, force=force, resume=resume)  # refused before anything is made
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option('out', path)}: cannot create the folder ({exc.strerror})") from None
    # The lock first, then what the folder holds: a command starting beside
    # another on the same --out reads "in use", never what the other is
    # writing meanwhile (a cache, a temporary file, no run.json yet).
    lock = OutLock(out, "bench --resume" if resume else "bench")
    try:
        if resuming(out, resume):
            if not os.path.lexists(out / RUN_FILE):
                raise InputError(_no_run(path))
            return OutDir(out, False, False, lock, resuming=True)
        others = [p.name for p in out.iterdir() if p.name != LOCK_FILE]
        if others and not force:  # checked again under the lock
            raise InputError(_not_empty(path, others))
        for name in BENCH_OUTPUTS if others else ():
            try:
                (out / name).unlink()  # a link planted at the name is removed, never followed
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise InputError(f"{option('out', path)}: cannot replace {name} ({exc.strerror})") from None
        if others:
            from .samples import remove_files

            remove_files(out)  # the sample images of the run replaced
    except BaseException:
        lock.release()
        raise
    return OutDir(out, created, not others, lock)


def check_out_dir(path: str, *, force: bool = False, resume: bool = False) -> Path:
    """The refusals ``prepare_out_dir`` would make of ``path``, made without
    creating, locking or changing anything (a dry run's): the folder's path."""
    from .results import LOCK_FILE, RUN_FILE, refuse_in_use

    if resume and force:
        flag, other = option("resume", True), option("force", True)
        raise InputError(
            f"{flag} and {other} are exclusive: {flag} continues the run in {option('out')}, {other} starts it over"
        )
    from .samples import check_samples_dir

    out = Path(path).expanduser()
    if out.exists() and not out.is_dir():
        raise InputError(f"{option('out', path)}: exists and is not a folder")
    if resuming(out, resume):
        if not os.path.lexists(out / RUN_FILE):
            refuse_in_use(out)  # another command is filling it: that is what to say
            raise InputError(_no_run(path))
    elif out.is_dir() and not force:
        others = [p.name for p in out.iterdir() if p.name != LOCK_FILE]
        if others:
            refuse_in_use(out)
            raise InputError(_not_empty(path, others))
    if out.is_dir():
        check_samples_dir(out)
    return out


def resuming(out: Path, resume: bool) -> bool:
    """Whether ``resume`` continues a run in ``out``. A folder that does not
    exist yet, or holds nothing (a lock file aside), is started instead: one
    command line serves a job's first start and its restarts (a requeued
    cluster job runs the same line). A folder that holds anything but no
    run.json is refused by the callers: it is not ours to fill."""
    from .results import LOCK_FILE

    return resume and out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir())


def _no_run(path: str) -> str:
    return f"{option('resume', True)}: {path} holds no run to resume (no run.json, and the folder is not empty)"


def _not_empty(path: str, others: Sequence[str]) -> str:
    from .results import RUN_FILE

    hint = f"{option('resume', True)} to continue the run in it, or " if RUN_FILE in others else ""
    return f"{option('out', path)}: folder is not empty (use {hint}{option('force', True)} to replace the report files)"


def check_apart(out: str, dataset: str) -> None:
    """Refuse an --out inside the dataset (its files would be read as queries
    by later runs, or a group replaced) and a dataset inside --out."""
    o = Path(out).expanduser().resolve()
    d = Path(dataset).expanduser().resolve()
    if o == d or d in o.parents:
        raise InputError(f"{option('out', out)} is inside the dataset {dataset}: choose a folder outside it")
    if o in d.parents:
        raise InputError(
            f"{option('dataset', dataset)} is inside {option('out', out)}: "
            f"choose an {option('out')} outside the dataset"
        )


def has_rows(out: Path) -> bool:
    from .results import RESULTS_FILE

    try:
        return os.lstat(out / RESULTS_FILE).st_size > 0
    except OSError:
        return False


def remove_empty_run(folder: OutDir) -> None:
    from .results import LOCK_FILE, RESULTS_FILE, RUN_FILE

    for name in (
        RESULTS_FILE,
        RUN_FILE,
        "samples.jsonl",
        "responses.sqlite",
        "responses.sqlite-wal",
        "responses.sqlite-shm",
        LOCK_FILE,
    ):
        try:
            (folder.path / name).unlink()
        except OSError:
            pass
    if folder.created:
        try:
            folder.path.rmdir()
        except OSError:
            pass


def response_cache_path(cache: Optional[str], out: Optional[Path], spec) -> Optional[str]:
    """The response cache's file: the one given, else OUT/responses.sqlite when a stage calls a model."""
    from ..files import refuse_link

    if cache is None:
        cache = str(out / "responses.sqlite") if out is not None and spec is not None and spec.uses_models else "off"
    if cache == "off":
        return None
    if out is not None and Path(cache).parent.resolve() == out.resolve():
        # SQLite opens its files by name, following links: none may be planted in OUT.
        for suffix in ("", "-wal", "-shm", "-journal"):
            refuse_link(cache + suffix, "the response cache")
    return cache


def existing_cache_path(cache: Optional[str], out: Optional[Path], spec) -> Optional[str]:
    """The cache the run would use (``response_cache_path``: the one given, else
    OUT/responses.sqlite), when it exists; refused as the run refuses it
    (a dry run reads it, never makes it)."""
    from ..guidance.cache import check_cache_file

    if spec is None or not spec.uses_models:
        return None
    path = response_cache_path(cache, out, spec)
    if path is None:
        return None
    check_cache_file(path)
    return path if os.path.isfile(path) else None
