"""Robustness to waypoint errors (Proposition 3): synthetic oracles with
growing error rates in the LLM slot, summarised per kind and rate
(``robustness``), and the run that writes OUT/robustness.json and
robustness.md (``run``: what ``mmp bench --robustness`` does).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Sequence

from ..errors import InputError, option
from .datasets import Item
from .methods import Method, Methods
from .metrics import pct
from .tasks import QueryTask

# ------------------------------------------------------------------ robustness (Proposition 3)

ROBUSTNESS_KINDS = ("displaced", "deadend", "shuffled")
ROBUSTNESS_RATES = (0.0, 0.25, 0.5, 0.75, 1.0)


def robustness(
    items: Sequence[Item],
    methods: Sequence[Method],
    *,
    kinds=ROBUSTNESS_KINDS,
    rates=ROBUSTNESS_RATES,
    workers: int = 1,
    search_options: Optional[dict] = None,
) -> List[dict]:
    """Summary rows (kind, rate, method, overall stats) with synthetic oracles in the LLM slot."""
    from ..guidance.oracles import OracleLLM
    from ..guidance.vlm import NoVLM
    from .executors import ThreadExecutor
    from .metrics import summarize

    options = dict(search_options or {})
    table = []
    for kind in kinds:
        for rate in rates:
            stages = (OracleLLM(kind, rate), NoVLM())  # the VLM slot keeps every oracle waypoint
            tasks = [QueryTask.of(it, methods, options, None) for it in items]
            rows = [r for res in ThreadExecutor(workers, stages).run(tasks) for r in res.rows]
            rows.sort(key=lambda r: r["index"])
            for method, by in summarize([r for r in rows if not r.get("error")]).items():
                table.append({"kind": kind, "rate": rate, "method": method, **by["overall"]})
    return table


def robustness_markdown(table: Sequence[dict], *, command: str, machine: str) -> str:
    lines = [
        "# Robustness to waypoint errors (Proposition 3)",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine}",
        "",
        "Oracle waypoints are the corners of a taut optimal path, each corrupted with probability "
        "`rate` (see `python/mmp_astar/oracles.py`). Ratios vs A* x 100, geometric means over queries.",
        "",
        "| error | rate | method | operation ratio | storage ratio | relative path length | valid |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in table:
        if t["method"] == "astar":
            continue
        lines.append(
            f"| {t['kind']} | {t['rate']:g} | {t['method']} | {pct(t['ops_geo'])} | "
            f"{pct(t['storage_geo'])} | {pct(t['length_geo'])} | {t['valid_ratio']:.1f} |"
        )
    return "\n".join(lines) + "\n"


# The methods a robustness run compares: the oracle takes the LLM's slot, so only these take it.
ROBUSTNESS_METHODS = ("astar", "llm-astar", "mmp-astar")


@dataclass
class Robustness:
    """What ``run`` returns: the summary rows and where they were written."""

    table: List[dict]  # (kind, rate, method, overall stats), as robustness.json holds them
    queries: int  # the dataset's queries run (after limit, those with a problem left out)
    out: Path
    seconds: float
    notes: List[str] = field(default_factory=list)  # names of one setting merged (methods.canonical_methods)

    @property
    def report(self) -> Path:
        return self.out / "robustness.md"


def run(
    dataset,
    methods: Methods = "astar,llm-astar,mmp-astar",
    *,
    out,
    force: bool = False,
    alpha_sweep: bool = False,
    pareto: bool = False,
    workers: int = 1,
    limit: Optional[int] = None,
    compat: Optional[str] = None,
    heuristic: str = "euclidean",
    diagonal: Optional[str] = None,
    mode: str = "reference",
    command: str = "",
) -> Robustness:
    """The robustness table of ``methods`` (those of ``ROBUSTNESS_METHODS``;
    as ``evaluate`` takes them: each carries its alpha and decay, a
    ``MethodNames`` those of the names that name none) on ``dataset`` with
    oracle waypoints, written to ``out``/robustness.json and robustness.md
    (the folder prepared as a bench's: ``out_dir``; ``force`` replaces an
    earlier run's files). ``diagonal`` None: the dataset's convention. Bad
    input raises InputError before anything is written."""
    import json

    from ..files import atomic_write_text
    from .datasets import dataset_diagonal, load_dataset
    from .executors import check_workers
    from .methods import parse_methods
    from .out_dir import check_apart, prepare_out_dir
    from .reports import finite_json, machine_note

    if out is None:
        raise InputError(f"a robustness run writes its report to a folder: give {option('out')}")
    check_workers(workers)
    notes: List[str] = []
    method_list = parse_methods(methods, sweep=alpha_sweep, pareto=pareto, notes=notes)
    items = [it for it in load_dataset(str(dataset), compat=compat)[:limit] if not it.problem]
    if diagonal is None:
        diagonal = dataset_diagonal(items)
    check_apart(str(out), str(dataset))
    folder = prepare_out_dir(str(out), force=force)
    t0 = time.perf_counter()
    with folder.lock:
        table = robustness(
            items,
            [m for m in method_list if m.kind in ROBUSTNESS_METHODS],
            workers=workers,
            search_options=dict(heuristic=heuristic, diagonal=diagonal, compat=compat, mode=mode),
        )
        atomic_write_text(folder.path / "robustness.json", json.dumps(finite_json(table), indent=1, allow_nan=False))
        atomic_write_text(
            folder.path / "robustness.md", robustness_markdown(table, command=command, machine=machine_note())
        )
    return Robustness(table, len(items), folder.path, time.perf_counter() - t0, notes)
