"""Random barrier maps for tests and quick experiments (tests/guidance/test_offline.py,
perf/bench_offline_guides.py); not part of the library: mmp_astar.bench.generate
makes the benchmark's maps."""

from typing import List, Tuple

import numpy as np

from mmp_astar.search import search as _search

Point = Tuple[int, int]


def random_barrier_maps(width: int, height: int, n_maps: int, n_barriers: int, n_queries: int, seed: int):
    """[(occupancy, [(start, goal), ...])]: bordered maps with random one-cell
    barriers and random reachable queries whose ends are at least a third of
    the map's size apart. Unstructured, unlike the complexity levels: quick
    experiments (perf/bench_offline_guides.py) and tests use it."""
    rng = np.random.default_rng(seed)
    out: List[Tuple[np.ndarray, List[Tuple[Point, Point]]]] = []
    while len(out) < n_maps:
        occ = np.zeros((height, width), dtype=bool)
        occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
        for _ in range(n_barriers):
            if rng.random() < 0.5:
                y = int(rng.integers(2, height - 2))
                ln = int(rng.integers(width // 5, width * 3 // 5))
                x0 = int(rng.integers(0, width - ln))
                occ[y, x0 : x0 + ln + 1] = True
            else:
                x = int(rng.integers(2, width - 2))
                ln = int(rng.integers(height // 5, height * 3 // 5))
                y0 = int(rng.integers(0, height - ln))
                occ[y0 : y0 + ln + 1, x] = True
        free = np.argwhere(~occ)
        queries: List[Tuple[Point, Point]] = []
        tries = 0
        min_d = max(width, height) / 3
        while len(queries) < n_queries and tries < 50 * n_queries:
            tries += 1
            a = free[rng.integers(len(free))]
            b = free[rng.integers(len(free))]
            s, g = (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
            if np.hypot(s[0] - g[0], s[1] - g[1]) < min_d:
                continue
            if not _search(occ, s, g).found:
                continue
            queries.append((s, g))
        if len(queries) == n_queries:
            out.append((occ, queries))
    return out
