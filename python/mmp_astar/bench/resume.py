"""The checks that ``--resume`` makes before a run continues in its --out
folder (docs/design.md section 13): the same settings (dataset, methods,
stages, search rule), and rows that ran each method name under this run's
setting. The run (``run.run_benchmark``) and its dry run
(``estimate.estimate``) both call ``check_resume``, so both refuse the same
folders with the same line.
"""

from __future__ import annotations

from typing import Sequence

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
    guided = any(not str(n).startswith(("astar", "wastar")) for n in before.get("methods") or ())
    return {**before, "route_table": True if guided and before.get("llm") in (None, "coarse") else None}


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
