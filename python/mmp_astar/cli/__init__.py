"""The ``mmp`` command: argument parsing and the config file only; the work is done
by the Python API below it (``mmp_astar.bench.evaluate``, ``mmp_astar.guidance.plan_query``)."""

from .main import main

__all__ = ["main"]
