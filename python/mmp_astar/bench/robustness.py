"""Robustness to waypoint errors (Proposition 3): synthetic oracles with
growing error rates in the LLM slot, summarised per kind and rate.
"""

from __future__ import annotations

from typing import List, Optional, Sequence

from .datasets import Item
from .methods import Method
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
    from ..guidance.planner import Planner
    from ..guidance.vlm import NoVLM
    from .executors import ThreadExecutor
    from .metrics import summarize

    options = dict(search_options or {})
    table = []
    for kind in kinds:
        for rate in rates:
            planner = Planner(method="llm-astar", llm=OracleLLM(kind, rate), vlm=NoVLM(), compat=options.get("compat"))
            tasks = [QueryTask.of(it, methods, options, None) for it in items]
            rows = [r for res in ThreadExecutor(workers, planner).run(tasks) for r in res.rows]
            rows.sort(key=lambda r: r["index"])
            for method, by in summarize([r for r in rows if not r.get("error")]).items():
                table.append({"kind": kind, "rate": rate, "method": method, **by["overall"]})
    return table
