"""The checks that ``--resume`` makes before a run continues in its --out
folder (docs/design.md section 13): the same settings (dataset, methods,
stages, search rule), and rows that ran each method name under this run's
setting. The run (``run.run_items``) and its dry run
(``estimate.estimate``) both call ``check_resume``, so both refuse the same
folders with the same line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Sequence

from ..errors import InputError, option
from ..guidance.planner import DEFAULT_ALPHA, DEFAULT_DECAY
from .methods import Method, describe, number_name, recorded_decay


def other_settings(out, diff: str) -> str:
    """The refusal to resume a run made with other settings (``diff``: results.settings_difference)."""
    return (
        f"{option('resume', True)}: {out} holds a run with other settings ({diff}); use the same settings, "
        f"or another {option('out')}"
    )


# What an unnamed mmp-astar was before its default became the paper's (design.md section 5.7).
EARLIER_MMP_DEFAULT = "alpha 0.9 / normalised"


def earlier_settings(before: dict) -> dict:
    """The settings of a run.json, with what a version that did not record a
    setting did filled in: ``route_table`` (recorded since the table became
    opt-in) was on wherever the coarse guide guided a method; ``mode``
    (recorded since the fast mode was a setting) was reference."""
    before = {"mode": "reference", **before}
    if "route_table" in before:
        return before
    from ..guidance.stage_config import stage_kind

    guided = any(not str(n).startswith(("astar", "wastar")) for n in before.get("methods") or ())
    coarse = stage_kind(before.get("llm"), "llm") == "coarse"
    return {**before, "route_table": True if guided and coarse else None}


def check_rows_ran_as(rows: Sequence[dict], methods: Sequence[Method], out, *, earlier: bool = False) -> None:
    """Refuse (one line) to continue a run whose rows ran a method name under
    another setting than this run's (alpha and its decay schedule): never two
    settings under one name. ``earlier``: the run was made before
    mmp-astar's default became the paper's (its ``mmp-astar`` ran at 0.9 /
    normalised), which the message says."""
    by_name = {m.name: m for m in methods}
    for r in rows:
        m = by_name.get(r.get("method") or "")
        if m is None or r.get("error"):
            continue
        ran = (r.get("alpha"), r.get("decay"))
        if ran == (m.alpha, recorded_decay(m)):
            continue
        alpha = number_name(ran[0]) if isinstance(ran[0], (int, float)) else "not recorded"
        decay = ran[1] if "decay" in r else "decay not recorded"
        why = (
            f" (a run made before mmp-astar's default became the paper's, alpha {DEFAULT_ALPHA:g} / "
            f"{DEFAULT_DECAY}, ran it at {EARLIER_MMP_DEFAULT})"
            if earlier
            else ""
        )
        raise InputError(
            f"{option('resume', True)}: {out}: its {m.name} rows ran at alpha {alpha}"
            f"{f', {decay}' if decay else ''}, this run's {m.name} is {describe(m)}{why}; resuming would mix "
            f"the two: finish it with the version that started it, or use another {option('out')}"
        )


@dataclass
class Resumed:
    """What an earlier session left that the run continues from."""

    done: Dict[str, List[dict]]  # qid -> its final rows: the queries not run again
    notes: List[str] = field(default_factory=list)  # rows left out, and why (results.left_out_note)


def check_resume(out: Path, methods: Sequence[Method], items: Sequence, settings: dict, info: dict) -> Resumed:
    """The checks before ``resume`` continues the run in ``out`` (one-line
    InputError naming the difference), then what it keeps. ``settings`` and
    ``info``: this run's (``run.prepare_run``); ``items``: its queries."""
    from .results import RESULTS_FILE, is_final, read_run, read_stream, settings_difference

    earlier = read_run(out)
    state = read_stream(out / RESULTS_FILE, methods=[m.name for m in methods], qids=[it.qid for it in items])
    if "method_settings" not in earlier:  # made by a version before the paper's defaults
        check_rows_ran_as(state.rows, methods, out, earlier=True)
    before = earlier_settings(earlier["settings"])
    diff = settings_difference(before, settings)
    if diff is not None:
        if diff.startswith("dataset "):
            diff = dataset_difference(earlier, info)
        raise InputError(other_settings(out, diff))
    check_rows_ran_as(state.rows, methods, out)
    done = {q: rows for q, rows in state.done.items() if all(is_final(r) for r in rows)}
    return Resumed(done, state.notes())


# Query files named in a refusal, at most (then "and N more").
LISTED_FILES = 5


def dataset_difference(earlier: dict, info: dict) -> str:
    """The phrase of a dataset that is not the earlier session's: the query
    files changed, added or removed (by run.json's ``dataset_files``; a run
    made before they were recorded says only that they differ) and the two
    dataset paths when they are not one."""
    before, now = earlier.get("dataset_files"), info.get("dataset_files") or {}
    if isinstance(before, dict):
        changed = [f"{n} changed" for n in now if n in before and before[n] != now[n]]
        added = [f"{n} added" for n in now if n not in before]
        removed = [f"{n} removed" for n in before if n not in now]
        listed = changed + added + removed
        files = ", ".join(listed[:LISTED_FILES]) + (
            f" and {len(listed) - LISTED_FILES} more" if len(listed) > LISTED_FILES else ""
        )
    else:
        files = ""
    files = files or "its query files differ from those the earlier session read"
    was, path = earlier.get("dataset_path"), info.get("dataset_path")
    where = f"; the earlier session read {was}, this one {path}" if was and was != path else f" in {path}"
    return f"dataset: {files}{where}"
