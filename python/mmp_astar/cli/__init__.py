"""The ``mmp`` command: argument parsing and settings only; the work is done
by the Python API below it (``mmp_astar.bench.evaluate``, ``mmp_astar.bench.plan_query``)."""

from .main import main

__all__ = ["main"]
