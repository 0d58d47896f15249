"""MMP-A*: LLM/VLM-guided A* path planning on 2-D occupancy grids.

The search runs in the native core (``mmp_astar._core``); this package adds
map loading, the model stages (prompts, client, parsing, cache), rendering
and the pipeline around it.

    >>> import numpy as np, mmp_astar
    >>> occ = np.zeros((31, 51), bool)          # [y, x], True = blocked
    >>> r = mmp_astar.search(occ, (1, 1), (40, 20), waypoints=[(20, 5)], alpha=0.7)
    >>> r.found, r.operations, r.storage
"""

from __future__ import annotations

from ._core import (
    BlockLabels,
    CancelToken,
    CellCosts,
    CorridorSearchResult,
    Grid,
    SearchResult,
    TargetSwitch,
    segment_free,
)
from ._version import __version__ as __version__  # written there alone
from .costs import distance_transform, inflate
from .errors import InputError, MMPError
from .maps import Scene, demo_scene_path, load_map, load_maps
from .options import CorridorSpec, SearchOptions
from .search import Searcher, pool_cache_bytes, search, search_batch, set_pool_cache_limit

__all__ = [
    "BlockLabels",
    "CancelToken",
    "CellCosts",
    "CorridorSearchResult",
    "CorridorSpec",
    "Grid",
    "InputError",
    "MMPError",
    "Scene",
    "SearchOptions",
    "SearchResult",
    "Searcher",
    "TargetSwitch",
    "demo_scene_path",
    "distance_transform",
    "inflate",
    "load_map",
    "load_maps",
    "pool_cache_bytes",
    "search",
    "search_batch",
    "segment_free",
    "set_pool_cache_limit",
]
