"""Benchmarks (docs/design.md sections 10, 11, 13): datasets and their
generation, the method grammar, one query's rows, the metrics and reports,
the results stream, the query tasks, executors (threads, Dask) and the run.

    >>> from mmp_astar.bench import RunOptions, evaluate
    >>> ev = evaluate("data/complexity", "astar,mmp-astar,wastar:1.5", out="runs/c")   # doctest: +SKIP
    >>> ev.summary["mmp-astar"]["overall"]["ops_geo"]                                   # doctest: +SKIP
    >>> opts = RunOptions(limit=5, heuristic="octile")   # the same options as one checked value
    >>> ev = evaluate("data/complexity", "astar,mmp-astar", options=opts, out="runs/c5")  # doctest: +SKIP

The names below are loaded on first use (``import mmp_astar.bench`` imports
no module of it yet); ``bench.generate`` and ``bench.robustness`` are modules.
"""

from importlib import import_module

_EXPORTS = {
    "evaluate": "run",
    "RunOptions": "options",
    "Evaluation": "run",
    "prepare_out_dir": "out_dir",
    "load_dataset": "datasets",
    "Item": "datasets",
    "parse_methods": "methods",
    "Method": "methods",
    "MethodNames": "methods",
    "item_rows": "query",
    "path_valid": "query",
    "summarize": "metrics",
    "write_outputs": "reports",
    "read_stream": "results",
    "read_run": "results",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
