"""Maps: the one loader registry and the Scene every later stage reads.

A Scene is a map plus what is known about how it was described: barrier
lists (LLM-A* and MMP-A* formats), irregular obstacles with their skeletons,
or only an occupancy grid (MovingAI, images, NumPy). The native core parses
JSON and MovingAI files and a ROS map's YAML and PGM image; Pillow reads the
other images (images.py).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple, cast

import numpy as np

from . import _core
from .errors import InputError, MMPError
from .images import check_regular_file, image_gray, native_path, quoted, ros_image_levels
from .world_frame import world_floor

Point = Tuple[int, int]


class Query(NamedTuple):
    start: Point
    goal: Point
    optimal_length: Optional[float] = None  # MovingAI .scen only


# The move rule of a format (docs/design.md section 4): the MovingAI
# benchmarks' optimal lengths step diagonally only past two free cells, and
# a robot on a ROS map or an image map never squeezes between two blocked
# cells touching at a corner (the native twin: io.hpp format_diagonal). The
# paper's JSON formats keep the core's default (their published counts).
FORMAT_DIAGONALS = {"movingai": "no-corner-cut", "ros": "no-corner-cut", "image": "no-corner-cut"}
DEFAULT_DIAGONAL = "always"

# MovingAI rounds its optimal lengths to 8 decimals; a search that ran with
# the rule they assume matches within this.
REFERENCE_TOLERANCE = 1e-4

# The parsers of ``X,Y`` points and of the query that --map-index and
# --query-index name: the core's, so that mmp and mmp_plan read them alike.
parse_point = _core.parse_point
parse_points = _core.parse_points
parse_world_point = _core.parse_world_point
locate_query = _core.locate_query


def format_diagonal(fmt: str) -> str:
    """The diagonal rule of a map format's convention: ``no-corner-cut`` for
    MovingAI .map/.scen, ROS map YAML and images, ``always`` for the others."""
    return FORMAT_DIAGONALS.get(fmt, DEFAULT_DIAGONAL)


def reference_checked(diagonal: str, heuristic: str) -> bool:
    """True when an A* search with these settings finds the lengths a .scen
    gives: the MovingAI rule (no-corner-cut; steps cost 1 and sqrt 2, the
    core's only costs) and an admissible heuristic (manhattan over-estimates
    a diagonal step, so its A* may return a longer path; "auto" is octile or
    euclidean under no-corner-cut)."""
    return diagonal == "no-corner-cut" and heuristic in ("euclidean", "octile", "auto")


def reference_mismatch(length: float, reference: float) -> bool:
    """True when a length differs from a .scen's optimal length by more than
    the file's rounding (``REFERENCE_TOLERANCE``)."""
    return not abs(length - reference) <= REFERENCE_TOLERANCE


class Frame(NamedTuple):
    """A map's world frame (ROS map_server): metres per cell and the world
    position of the lower-left corner of the lower-left cell."""

    resolution: float
    origin_x: float
    origin_y: float


@dataclass
class Scene:
    """One map. ``occupancy`` is a bool array [y, x], True = blocked."""

    name: str
    format: str
    grid: _core.Grid
    horizontal_barriers: List[List[int]] = field(default_factory=list)  # [y, x_start, x_end]
    vertical_barriers: List[List[int]] = field(default_factory=list)  # [x, y_start, y_end]
    irregular_obstacles: list = field(default_factory=list)
    queries: List[Query] = field(default_factory=list)
    barrier_source: str = "occupancy"  # "barriers" when barrier lists describe the map
    compat: str = "off"  # the mode it was loaded in ("llm-astar": zero-length barriers left off the grid)
    metadata: dict = field(default_factory=dict)
    frame: Optional[Frame] = None  # metres per cell and origin; None for maps without a world frame
    # ROS maps: a bool array [y, x], True where the image left the cell unknown
    # (neither free nor occupied, whatever --unknown made of it); None elsewhere.
    unknown_mask: Optional[np.ndarray] = field(default=None, compare=False, repr=False)

    def _world_frame(self) -> Frame:
        if self.frame is None:
            raise InputError(
                f"map {self.name} has no world frame (only a ROS map YAML with resolution and origin has one)"
            )
        return self.frame

    def to_world(self, cell) -> Tuple[float, float]:
        """The world position in metres of a cell's centre: x to the right,
        y up (cells are [y, x] with row 0 at the top, as in the image)."""
        f = self._world_frame()
        x, y = (int(v) for v in cell)
        if not (0 <= x < self.width and 0 <= y < self.height):
            raise InputError(f"cell ({x}, {y}) is outside the {self.width} x {self.height} map {self.name}")
        return (f.origin_x + (x + 0.5) * f.resolution, f.origin_y + (self.height - 1 - y + 0.5) * f.resolution)

    def to_cell(self, point) -> Point:
        """The cell holding a world point in metres (a point on a border
        between cells belongs to the cell right of it / above it, decided
        exactly on the numbers' decimals: ``world_frame.world_floor``); a point
        outside the map is an InputError."""
        f = self._world_frame()
        wx, wy = (float(v) for v in point)
        # Exact on the decimals typed (a point on a border is never put in the
        # cell below it by rounding); a non-finite quotient is outside.
        col = world_floor(wx, f.origin_x, f.resolution)
        up = world_floor(wy, f.origin_y, f.resolution)
        if not (0 <= col < self.width and 0 <= up < self.height):
            x0, y0 = f.origin_x, f.origin_y
            x1, y1 = x0 + self.width * f.resolution, y0 + self.height * f.resolution
            raise InputError(
                f"world point ({wx:g}, {wy:g}) m is outside the map {self.name} "
                f"(x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}))"
            )
        return (int(col), self.height - 1 - int(up))

    def cell_unknown(self, cell) -> bool:
        """Was this cell unknown in the map's image (``unknown_mask``)? False
        for a cell outside the map and for maps without unknown cells."""
        x, y = (int(v) for v in cell)
        m = self.unknown_mask
        return m is not None and 0 <= x < self.width and 0 <= y < self.height and bool(m[y, x])

    @property
    def diagonal_convention(self) -> str:
        """The diagonal rule this map's format assumes (``format_diagonal``):
        what ``mmp plan``, ``mmp bench`` and ``mmp_plan`` search with when no
        ``--diagonal`` is given."""
        return format_diagonal(self.format)

    def fully_blocked_message(self, path: str) -> Optional[str]:
        """The one line to give when no cell of the map is free (so no start
        can be), else None; mmp_plan says the same."""
        if not bool(np.all(self.occupancy)):
            return None
        hint = ""
        if self.format == "ros" and self.metadata.get("unknown") == "blocked" and self.metadata.get("unknown_cells"):
            hint = " (unknown cells are blocked: --unknown free)"
        return f"{path}: the map is fully blocked (all {self.width} x {self.height} cells){hint}"

    @property
    def width(self) -> int:
        return self.grid.width

    @property
    def height(self) -> int:
        return self.grid.height

    @property
    def occupancy(self) -> np.ndarray:
        """The grid as a read-only bool array [y, x]: a view of the native
        cells, not a copy, so it shows the map as it is now (the grid can be
        written in place through ``grid.occupancy_view()``). Read-only from
        the start, so the grid need not count it as a writer (its cached
        abstractions stay trusted without a pass over the cells)."""
        return self.grid.occupancy_view(writeable=False)

    def query(self, index: int) -> Query:
        if not 0 <= index < len(self.queries):
            raise InputError(f"query index {index} is out of range: {self.name} has {len(self.queries)} queries")
        return self.queries[index]

    @classmethod
    def from_array(cls, occupancy, name: str = "array", fmt: str = "array") -> "Scene":
        arr = np.asarray(occupancy)
        return cls(name=name, format=fmt, grid=_core.Grid(arr))

    def __reduce__(self):
        # A Scene travels to other processes (Dask workers, docs/design.md section 13) as
        # plain data: the occupancy bit-packed, irregular obstacles as
        # ObstacleShape snapshots; the native Grid is rebuilt on arrival.
        occ = np.asarray(self.occupancy, dtype=bool)
        state = dict(
            name=self.name,
            format=self.format,
            shape=occ.shape,
            bits=np.packbits(occ).tobytes(),
            horizontal_barriers=self.horizontal_barriers,
            vertical_barriers=self.vertical_barriers,
            irregular_obstacles=[ObstacleShape.of(o) for o in self.irregular_obstacles],
            queries=self.queries,
            barrier_source=self.barrier_source,
            metadata=self.metadata,
            compat=self.compat,
            frame=self.frame,
            unknown_mask=self.unknown_mask,
        )
        return (_scene_from_state, (state,))


@dataclass(frozen=True)
class ObstacleShape:
    """An irregular obstacle as plain data, with the attributes of the core's
    IrregularObstacle that the prompt and the pictures read."""

    kind: str
    vertices: list
    center: tuple
    radius: float
    cells: list
    skeleton_horizontal: list
    skeleton_vertical: list

    @classmethod
    def of(cls, ob) -> "ObstacleShape":
        if isinstance(ob, cls):
            return ob
        return cls(
            kind=ob.kind,
            vertices=[tuple(v) for v in ob.vertices],
            center=tuple(ob.center),
            radius=float(ob.radius),
            cells=[tuple(c) for c in ob.cells],
            skeleton_horizontal=list(ob.skeleton_horizontal),
            skeleton_vertical=list(ob.skeleton_vertical),
        )


def _scene_from_state(state: dict) -> Scene:
    shape = tuple(state.pop("shape"))
    bits = np.frombuffer(state.pop("bits"), dtype=np.uint8)
    occ = np.unpackbits(bits, count=shape[0] * shape[1]).reshape(shape).astype(bool)
    return Scene(grid=_core.Grid(occ), **state)


def _from_core(s) -> Scene:
    return Scene(
        name=s.name,
        format=s.format,
        grid=s.grid,
        horizontal_barriers=[list(b) for b in s.horizontal_barriers],
        vertical_barriers=[list(b) for b in s.vertical_barriers],
        irregular_obstacles=list(s.irregular_obstacles),
        queries=[Query(tuple(a), tuple(b), opt) for a, b, opt in s.queries],
        barrier_source="barriers" if s.has_barriers else "occupancy",
        compat=s.compat,
    )


def scene_from_json(text: str, source: str = "<string>", compat: Optional[str] = None) -> Scene:
    """One scene from JSON text in the MMP-A* query / scene format."""
    scenes = [_from_core(s) for s in _core.parse_json_maps(text, source, compat or "off")]
    if len(scenes) != 1:
        raise InputError(f"{source}: expected one map, found {len(scenes)}")
    return scenes[0]


def _load_native(path: str, *, compat: str = "off", **_options) -> List[Scene]:
    try:
        return [_from_core(s) for s in _core.load_maps(cast(str, native_path(path)), compat)]
    except UnicodeDecodeError:
        raise InputError(f"{ascii(path)[1:-1]}: a name in the map is not UTF-8 text") from None


def _load_image(path: str, *, threshold: int = 128, **_options) -> List[Scene]:
    """PNG/PGM/...: dark pixels (gray < threshold, on the 0..255 scale at any
    bit depth) are blocked."""
    if not 0 < threshold <= 255:
        raise InputError(f"image threshold {threshold} must be in 1..255")
    gray = image_gray(path)
    return [Scene.from_array(gray < threshold, name=os.path.basename(path), fmt="image")]


UNKNOWN_RULES = ("blocked", "free")


def _load_ros_yaml(path: str, *, unknown: str = "blocked", **_options) -> List[Scene]:
    """ROS map_server YAML + image: the YAML read and checked by the core
    (yaml-cpp, as map_server reads it; mmp/ros_map.hpp), the image's gray
    levels as map_server takes them (``images.ros_image_levels``), each
    pixel classified by the core's rule (``_core.ros_cells``). Occupied
    cells are blocked; unknown cells are blocked too unless
    ``unknown="free"``, since by default a planner must not route through
    them. ``resolution`` and ``origin`` give the Scene its world frame
    (``Scene.to_cell``, ``Scene.to_world``): the image's top row is the map's
    top (highest y)."""
    if unknown not in UNKNOWN_RULES:
        raise InputError(f"unknown={unknown!r} must be one of {', '.join(UNKNOWN_RULES)}")
    info = _core.read_ros_map_yaml(native_path(path))
    image_path = os.path.join(os.path.dirname(path), info.image)
    gray, opaque = ros_image_levels(image_path, info.mode)
    _core.check_world_extent(info, gray.shape[1], gray.shape[0], cast(str, native_path(path)))
    cells = _core.ros_cells(gray, info)
    occupied_cells, free_cells = cells == 1, cells == 0
    if info.mode == "scale" and opaque is not None:  # Nav2: a pixel not fully opaque is unknown
        occupied_cells &= opaque
        free_cells &= opaque
    blocked = ~free_cells if unknown == "blocked" else occupied_cells
    scene = Scene.from_array(blocked, name=os.path.basename(path), fmt="ros")
    unknown_cells = ~occupied_cells & ~free_cells
    scene.unknown_mask = unknown_cells
    origin = info.origin
    if origin is not None and info.has_resolution:  # map_server needs both to place the map
        scene.frame = Frame(info.resolution, origin[0], origin[1])
    scene.metadata.update(
        resolution=info.resolution,
        origin=list(origin) if origin is not None else None,
        image=image_path,
        mode=info.mode,
        negate=info.negate,
        occupied_thresh=info.occupied_thresh,
        free_thresh=info.free_thresh,
        unknown=unknown,
        unknown_cells=int(unknown_cells.sum()),
    )
    return [scene]


# The one loader registry: extension -> loader.
LOADERS: Dict[str, Callable[..., List[Scene]]] = {
    ".json": _load_native,
    ".map": _load_native,
    ".scen": _load_native,
    ".png": _load_image,
    ".pgm": _load_image,
    ".ppm": _load_image,
    ".bmp": _load_image,
    ".yaml": _load_ros_yaml,
    ".yml": _load_ros_yaml,
}


def load_maps(path: str, *, compat: Optional[str] = None, **options) -> List[Scene]:
    """Every map in a file (an LLM-A* environment list holds many).

    ``compat="llm-astar"`` loads barrier maps as the published LLM-A* code
    reads them: zero-length barriers block nothing (docs/design.md sections 3 and 5).
    The barrier lists stay as the file gives them; ``Scene.compat`` records
    the mode.
    """
    path = os.fspath(path)
    if "\0" in path:  # the system would read the name cut at the NUL
        raise InputError(f"{quoted(path, 4096)}: the file name holds a NUL byte")
    compat = _core.parse_compat(compat or "off")
    ext = os.path.splitext(path)[1].lower()
    loader = LOADERS.get(ext)
    if loader is None:
        known = ", ".join(sorted(LOADERS))
        raise InputError(f"{path}: unsupported map format '{ext}' (known: {known})")
    check_regular_file(path)
    scenes = loader(path, compat=compat, **options)
    for scene in scenes:  # images and ROS maps have no barriers: the mode is only recorded
        scene.compat = compat
    return scenes


def load_map(path: str, index: int = 0, **options) -> Scene:
    """One map from a file; ``index`` picks the map inside an environment list."""
    scenes = load_maps(path, **options)
    if not 0 <= index < len(scenes):
        raise InputError(f"{path}: map index {index} is out of range ({len(scenes)} maps)")
    return scenes[index]


def demo_scene_path() -> Path:
    """The bundled demo scene (a 51 x 31 map with one query): installed beside
    the package, or in the repository's examples/."""
    package = Path(__file__).resolve().parent
    for candidate in (package / "examples" / "demo_scene.json", package.parent.parent / "examples" / "demo_scene.json"):
        if candidate.exists():
            return candidate
    raise MMPError("the bundled demo scene is missing from this installation")
