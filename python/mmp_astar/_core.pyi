"""Type stubs for the native core (cpp/bindings/core_module.cpp)."""

from typing import List, Optional, Sequence, Tuple

import numpy as np

Point = Tuple[int, int]

class Grid:
    def __init__(self, occupancy: np.ndarray) -> None: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def occupancy(self) -> np.ndarray: ...
    def occupancy_view(self) -> np.ndarray: ...
    def blocked(self, x: int, y: int) -> bool: ...

class TargetSwitch:
    operation: int
    expanded: Point
    reached: Point
    k: int

class SearchResult:
    found: bool
    path: List[Point]
    length: float
    operations: int
    storage: int
    expansions: int
    peak_open: int
    target_switches: int
    waypoints: List[Point]
    dropped_waypoints: List[Point]
    switches: List[TargetSwitch]
    closed_cells: List[Point]
    open_cells: List[Point]
    wall_time_s: float
    def to_json(self) -> str: ...

class Searcher:
    def __init__(self, grid: Grid) -> None: ...
    def search(self, start: Point, goal: Point, waypoints: Sequence[Point] = ..., *, alpha: float = ...,
               heuristic: str = ..., diagonal: str = ..., weight: float = ..., prefer_larger_g: bool = ...,
               skip_stale: bool = ..., switch_on_free_only: bool = ..., admissible_finish: bool = ...,
               record_sets: bool = ...) -> SearchResult: ...

class IrregularObstacle:
    kind: str
    vertices: List[Tuple[float, float]]
    center: Tuple[float, float]
    radius: float
    cells: List[Point]
    skeleton_horizontal: Tuple[int, int, int]
    skeleton_vertical: Tuple[int, int, int]

class Scene:
    grid: Grid
    name: str
    format: str
    has_barriers: bool
    horizontal_barriers: List[Tuple[int, int, int]]
    vertical_barriers: List[Tuple[int, int, int]]
    irregular_obstacles: List[IrregularObstacle]
    queries: List[Tuple[Point, Point, Optional[float]]]

def search_grid(grid: Grid, start: Point, goal: Point, waypoints: Sequence[Point] = ..., **options) -> SearchResult: ...
def search_batch(grid: Grid, queries: Sequence[Tuple[Point, Point, Sequence[Point]]], *, threads: int = ...,
                 **options) -> List[SearchResult]: ...
def segment_free(grid: Grid, a: Point, b: Point) -> bool: ...
def set_pool_cache_limit(nbytes: int) -> int: ...
def pool_cache_bytes() -> int: ...

DEFAULT_POOL_CACHE_BYTES: int
def parse_point(text: str, what: str) -> Point: ...
def parse_points(text: str, what: str) -> List[Point]: ...
def locate_query(query_counts: Sequence[int], map_index: Optional[int], query_index: Optional[int],
                 source: str) -> Tuple[int, int]: ...
def load_maps(path: str) -> List[Scene]: ...
def parse_json_maps(text: str, source: str = ...) -> List[Scene]: ...
def parse_movingai_map(text: str, source: str = ...) -> Scene: ...
def make_polygon(vertices: Sequence[Tuple[float, float]], width: int, height: int) -> IrregularObstacle: ...
def make_circle(center: Tuple[float, float], radius: float, width: int, height: int) -> IrregularObstacle: ...
