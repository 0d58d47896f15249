"""Synthetic waypoint oracles with controlled error, for the robustness
experiment the paper argues but does not measure (its Proposition 3: a
misleading waypoint costs LLM-A* (alpha = 1) a persistent detour, MMP-A*'s
decay attenuates it).

An oracle fills the LLM slot. It starts from true waypoints, the corners of
the taut version of an optimal path (each waypoint is the farthest path cell
still in straight line of sight), then corrupts each with probability
``rate``:

- ``displaced``: moved by up to ``radius`` cells in x and y, to a free cell;
- ``deadend``: replaced by a free cell against a wall, at least ``radius``
  cells from the optimal path (the kind of spot a hallucinating model picks);
- ``shuffled``: the corrupted waypoints swap places among themselves, so
  the order no longer follows the route.

Deterministic: the random stream is seeded by ``seed`` and the query.
"""

from __future__ import annotations

import random
import zlib
from typing import List, Sequence, Tuple, cast

import numpy as np

from .. import _core
from ..errors import InputError
from .stage_config import ORACLE_KINDS, parse_stage_spec
from .stages import Proposal

Point = Tuple[int, int]


def taut_waypoints(grid, path: Sequence[Point]) -> List[Point]:
    """Corners of the path pulled taut: from each kept point, the farthest
    later path cell in straight line of sight is the next one."""
    if len(path) < 3:
        return []
    out: List[Point] = []
    i = 0
    while True:
        j = len(path) - 1
        while j > i + 1 and not _core.segment_free(grid, path[i], path[j]):
            j -= 1
        if j == len(path) - 1:
            return out
        out.append(cast(Point, tuple(path[j])))
        i = j


class OracleLLM:
    """The LLM slot filled by an oracle of ``kind`` with error ``rate``."""

    def __init__(self, kind: str, rate: float, *, radius: int = 8, seed: int = 0):
        if kind not in ORACLE_KINDS:
            raise InputError(f"oracle kind {kind!r} is not one of {', '.join(ORACLE_KINDS)}")
        if not 0.0 <= rate <= 1.0:
            raise InputError(f"oracle error rate {rate} is outside [0, 1]")
        if radius < 1:
            raise InputError("oracle radius must be >= 1")
        self.kind, self.rate, self.radius, self.seed = kind, rate, radius, seed
        self.name = f"oracle:{kind}:{rate:g}"

    def _rng(self, scene, start, goal) -> random.Random:
        key = f"{self.seed}|{scene.name}|{start}|{goal}|{self.kind}|{self.rate}".encode()
        return random.Random(zlib.crc32(key))

    def propose(self, scene, start, goal) -> Proposal:
        r = _core.search_grid(scene.grid, tuple(start), tuple(goal), [])
        if not r.found:
            return Proposal([], note="oracle: goal unreachable, no waypoints")
        true = taut_waypoints(scene.grid, r.path)
        rng = self._rng(scene, start, goal)
        occ = scene.occupancy
        hit = [rng.random() < self.rate for _ in true]
        points = list(true)
        if self.kind == "displaced":
            points = [self._displace(occ, p, rng) if h else p for p, h in zip(true, hit)]
        elif self.kind == "deadend":
            spots = self._wall_spots(occ, r.path)
            points = [spots[rng.randrange(len(spots))] if h and spots else p for p, h in zip(true, hit)]
        elif self.kind == "shuffled":
            idx = [i for i, h in enumerate(hit) if h]
            moved = idx[:]
            rng.shuffle(moved)
            for a, b in zip(idx, moved):
                points[a] = true[b]
        note = f"oracle: {len(true)} true waypoints, {sum(hit)} corrupted ({self.kind})"
        return Proposal([p for p in points if p is not None], guide_operations=r.operations, note=note)

    def _displace(self, occ: np.ndarray, p: Point, rng: random.Random):
        h, w = occ.shape
        for _ in range(50):
            dx = rng.randint(-self.radius, self.radius)
            dy = rng.randint(-self.radius, self.radius)
            if max(abs(dx), abs(dy)) < self.radius // 2:
                continue
            x, y = p[0] + dx, p[1] + dy
            if 0 <= x < w and 0 <= y < h and not occ[y, x]:
                return (x, y)
        return None

    def _wall_spots(self, occ: np.ndarray, path: Sequence[Point]) -> List[Point]:
        """Free cells touching a wall, at least ``radius`` (Chebyshev) from the optimal path."""
        h, w = occ.shape
        padded = np.pad(occ, 1, constant_values=True)
        near_wall = np.zeros_like(occ)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx or dy:
                    near_wall |= padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        candidate = ~occ & near_wall
        near_path = np.zeros_like(occ)
        r = self.radius
        for x, y in path:
            near_path[max(0, y - r) : y + r + 1, max(0, x - r) : x + r + 1] = True
        ys, xs = np.nonzero(candidate & ~near_path)
        return list(zip(xs.tolist(), ys.tolist()))


def parse_oracle_spec(spec: str) -> OracleLLM:
    """``oracle:KIND:RATE`` (e.g. ``oracle:deadend:0.5``), as ``stage_config.parse_stage_spec`` reads it."""
    parsed = parse_stage_spec(spec, "llm")
    if parsed.oracle is None:
        raise InputError(f"--llm {spec!r}: use oracle:KIND:RATE with KIND in {', '.join(ORACLE_KINDS)}")
    return OracleLLM(*parsed.oracle)
