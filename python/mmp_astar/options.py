"""The search options: one type for every entry point (``search``,
``Searcher.search``, ``search_batch``), mirroring the core's SearchOptions
(cpp/include/mmp/search.hpp; docs/design.md section 5.3).

Every value is checked here, before the binding: an unknown keyword is a
one-line TypeError naming it and the nearest valid name, a bad value a
one-line InputError. Defaults (SPEC section 9):

- ``alpha`` 0.7 and ``decay`` per-switch: a waypoint list without an alpha
  is the paper's MMP-A* (cpp/include/mmp/method_defaults.hpp); ``alpha=1`` is
  LLM-A*; no waypoints is A* whatever alpha says;
- ``diagonal`` None: the map's own move rule (``Scene.diagonal_convention``;
  ``always`` for a bare array or Grid);
- ``mode`` "fast" (``prefer_larger_g`` and ``skip_stale``: the same A* path
  cost, far fewer expansions where f ties abound); "reference" is the paper's
  rules and counts (``mmp plan`` and ``mmp bench`` use it). An explicit
  ``prefer_larger_g`` / ``skip_stale`` wins over the mode's.
- ``heuristic`` "auto": in fast mode the move rule's tightest admissible
  heuristic (manhattan under ``never``, octile under ``always`` and
  ``no-corner-cut``); in reference mode and under compat llm-astar Euclidean,
  the published code's (``resolve_heuristic``). An explicit name wins; the
  result's ``heuristic`` says which one ran.
- ``max_operations`` / ``time_limit`` (seconds) / ``cancel`` (a CancelToken)
  bound a search: it stops with ``found`` False, ``stopped`` "operations",
  "time" or "cancelled", and its counts so far. None: no bound.
- ``costs``: a travel cost per cell, a number array [y, x] of the map's
  shape (free cells >= 1; ``inf`` blocks a cell, so ``inflate``'s output is
  costs as it is) or a ``CellCosts`` made for the map's Grid; None: the
  Grid's own costs, if any, else every move costs its length. A move costs
  its step length times the cost of the cell it enters; ``result.cost`` is
  the path's sum (docs/design.md section 5.9). Not with ``compat``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional, Tuple, Union

import numpy as np

from . import _core
from .errors import InputError

# The option vocabularies of the core (SearchOptions), spelled once: the CLI's
# choices, the bench's method grammar and the offline guide read them here.
DIAGONALS = ("always", "no-corner-cut", "never")
HEURISTICS = ("euclidean", "octile", "manhattan", "auto")
DEFAULT_HEURISTIC = "auto"
DECAYS = ("per-switch", "normalised", "progress")
MODES = ("reference", "fast")
COMPAT_MODES = ("off", "llm-astar")
DEFAULT_MODE: str = _core.DEFAULT_MODE  # "fast" (search.hpp kDefaultMode)
DEFAULT_DIAGONAL = "always"  # a bare array or Grid carries no move rule

Labels = Union[np.ndarray, _core.BlockLabels]


def _whole(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise InputError(f"corridor {name} must be an integer in {lo}..{hi}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class CorridorSpec:
    """A block corridor the search finds itself (docs/design.md section 5.8):
    the coarse route over the map's (block, component) abstraction in
    ``block`` x ``block`` blocks (built once per map and kept with its Grid),
    its nodes and ``ring`` rings of their neighbours, then the search inside
    them, all in one native call (``corridor_search.hpp``). The abstraction's
    move rule is the search's ``diagonal``; ``rep_clearance`` its
    representatives' (the coarse guide's). The result is a
    ``CorridorSearchResult``: the counts of ``CoarseGuide.corridor`` and a
    ``corridor=(labels, allowed)`` search, with ``guide_operations``,
    ``route_nodes``, ``guide_seconds`` and ``search_seconds`` beside them.
    No waypoints; not in ``search_batch``."""

    ring: int = _core.CORRIDOR_RING
    block: int = _core.CORRIDOR_BLOCK
    rep_clearance: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "ring", _whole("ring", self.ring, 0, _core.MAX_CORRIDOR_RING))
        object.__setattr__(self, "block", _whole("block", self.block, 1, _core.MAX_CORRIDOR_BLOCK))
        object.__setattr__(self, "rep_clearance", _whole("rep_clearance", self.rep_clearance, 0, 100))


CorridorOption = Union[Tuple[Labels, Iterable[int]], CorridorSpec]  # what SearchOptions.corridor takes
Costs = Union[np.ndarray, _core.CellCosts]


def _real(v: Any) -> bool:
    return not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, float, np.integer, np.floating))


def _choice(name: str, value: Any, choices: Tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{name} {value!r} is not one of {', '.join(choices)}")
    return value


def _flag(name: str, value: Any, optional: bool = False) -> Optional[bool]:
    if value is None and optional:
        return None
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _corridor(corridor: Any) -> Union[None, CorridorSpec, Tuple[Labels, Tuple[int, ...]]]:
    """(labels, allowed label ids as a tuple of ints), a CorridorSpec, or None."""
    if corridor is None or isinstance(corridor, CorridorSpec):
        return corridor
    if not isinstance(corridor, tuple) or len(corridor) != 2:
        raise InputError(
            f"corridor must be a (labels, allowed_labels) pair or a CorridorSpec, got {type(corridor).__name__}"
        )
    labels, allowed = corridor
    if not isinstance(labels, (np.ndarray, _core.BlockLabels)):
        raise InputError(
            f"corridor labels must be an integer array [y, x] or a BlockLabels, got {type(labels).__name__}"
        )
    try:
        ids = list(allowed)
    except TypeError:
        raise InputError(f"corridor allowed_labels must be label ids, got {type(allowed).__name__}") from None
    for i in ids:
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise InputError(f"corridor allowed label {i!r} is not an integer")
    return labels, tuple(int(i) for i in ids)


def _costs(costs: Any) -> Optional[Costs]:
    """A CellCosts, a 2-D number array, or None; the values and the shape
    are the core's to check against the map (one converter: CellCosts)."""
    if costs is None or isinstance(costs, _core.CellCosts):
        return costs
    try:
        arr = np.asarray(costs)
    except Exception as e:  # a ragged list and the like
        raise InputError(f"costs must be a 2-D number array [y, x] or a CellCosts: {e}") from None
    if arr.ndim != 2 or arr.dtype.kind not in "fiu":
        raise InputError(
            f"costs must be a 2-D number array [y, x] or a CellCosts, got a {arr.ndim}-D {arr.dtype} array"
        )
    return arr


@dataclass(frozen=True)
class SearchOptions:
    """The options of one search (the core's SearchOptions; module docstring).

    ``corridor=(labels, allowed_labels)``: the search enters only cells whose
    block label is in ``allowed_labels`` (start and goal always), then the
    full map if the goal was not reached so (``result.corridor_fallback``);
    labels an integer array [y, x] of the map's shape (negative = in no block)
    or a ``BlockLabels`` built once from one (for many queries on a map);
    or ``corridor=CorridorSpec(ring, block)``: the search finds the coarse
    guide's corridor itself, in the same native call.
    ``compat="llm-astar"``: a waypoint list (even an empty one) makes the query
    the published LLM-A* (or MMP-A*), its waypoints filtered as that code does.
    """

    alpha: float = _core.MMP_ASTAR_ALPHA
    decay: str = _core.MMP_ASTAR_DECAY
    heuristic: str = DEFAULT_HEURISTIC
    diagonal: Optional[str] = None
    weight: float = 1.0
    mode: str = DEFAULT_MODE
    prefer_larger_g: Optional[bool] = None
    skip_stale: Optional[bool] = None
    switch_on_free_only: bool = False
    admissible_finish: bool = False
    record_sets: bool = False
    compat: str = "off"
    corridor: Optional[CorridorOption] = field(default=None, compare=False)
    max_operations: Optional[int] = None
    time_limit: Optional[float] = None
    cancel: Optional[_core.CancelToken] = field(default=None, compare=False)
    costs: Optional[Costs] = field(default=None, compare=False)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        if not _real(self.alpha) or not 0.0 < float(self.alpha) <= 1.0:
            raise InputError(f"alpha {self.alpha!r} is outside (0, 1]")
        put("alpha", float(self.alpha))
        put("decay", _choice("decay schedule", "normalised" if self.decay == "normalized" else self.decay, DECAYS))
        put("heuristic", _choice("heuristic", self.heuristic, HEURISTICS))
        if self.diagonal is not None:
            _choice("diagonal policy", self.diagonal, DIAGONALS)
        if not _real(self.weight) or not (math.isfinite(self.weight) and self.weight >= 1.0):
            raise InputError(f"heuristic weight {self.weight!r} must be a finite number >= 1")
        put("weight", float(self.weight))
        _choice("search mode", self.mode, MODES)
        for name in ("prefer_larger_g", "skip_stale"):
            put(name, _flag(name, getattr(self, name), optional=True))
        for name in ("switch_on_free_only", "admissible_finish", "record_sets"):
            put(name, _flag(name, getattr(self, name)))
        put("compat", _choice("compat mode", "off" if self.compat is None else self.compat, COMPAT_MODES))
        put("corridor", _corridor(self.corridor))
        m = self.max_operations
        if m is not None:
            if isinstance(m, (bool, np.bool_)) or not isinstance(m, (int, np.integer)) or not 1 <= m < 2**63:
                raise InputError(f"max_operations must be a whole number >= 1 (None: no bound), got {m!r}")
            put("max_operations", int(m))
        t = self.time_limit
        if t is not None:
            if not _real(t) or not (math.isfinite(t) and t > 0):
                raise InputError(f"time_limit must be a finite number of seconds > 0 (None: no bound), got {t!r}")
            put("time_limit", float(t))
        if self.cancel is not None and not isinstance(self.cancel, _core.CancelToken):
            raise InputError(f"cancel must be a CancelToken, got {type(self.cancel).__name__}")
        put("costs", _costs(self.costs))
        if self.costs is not None and self.compat != "off":
            raise InputError("compat llm-astar takes no costs (its moves cost their length)")

    @classmethod
    def of(cls, options: Optional["SearchOptions"], keywords: dict, entry: str, others: Tuple[str, ...] = ()):
        """``options`` (or the defaults) with ``keywords`` set: the one way an
        entry point reads its option keywords. An unknown keyword is a
        one-line TypeError naming ``entry`` and the nearest valid name
        (among the options and the entry's own ``others``)."""
        names = [f.name for f in dataclasses.fields(cls)]
        for key in keywords:
            if key not in names:
                near = difflib.get_close_matches(key, names + list(others), n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise TypeError(f"{entry}() got an unexpected keyword argument {key!r}{hint}")
        if options is None:
            return cls(**keywords)
        if not isinstance(options, cls):
            raise InputError(f"options must be a SearchOptions, got {type(options).__name__}")
        return dataclasses.replace(options, **keywords) if keywords else options

    def with_map(self, occupancy) -> "SearchOptions":
        """These options with ``diagonal`` decided: given, else the map's own rule."""
        return self if self.diagonal is not None else dataclasses.replace(self, diagonal=map_diagonal(occupancy))

    def with_costs_for(self, grid: _core.Grid) -> "SearchOptions":
        """These options with an array of costs made into the CellCosts of
        ``grid`` (once, for every query that reads them); InputError for
        costs that do not fit it. A Grid carrying costs refuses compat, and
        costs refuse a CorridorSpec (its coarse route counts steps, not costs,
        so the corridor could leave out the cheap way round)."""
        if isinstance(self.corridor, CorridorSpec) and (self.costs is not None or grid.costs is not None):
            raise InputError(
                "a CorridorSpec corridor takes no travel costs (its coarse route counts steps): "
                "search the costs without it, or give corridor=(labels, allowed)"
            )
        if self.costs is None:
            if grid.costs is not None and self.compat != "off":
                raise InputError("compat llm-astar takes no costs (its moves cost their length): the Grid has costs")
            return self
        if isinstance(self.costs, _core.CellCosts):
            return self
        return dataclasses.replace(self, costs=_core.CellCosts(grid, self.costs))

    def core_keywords(self, *, guided: bool) -> dict:
        """The keywords of the core's search functions (the binding's names).
        ``guided``: a waypoint list was given (compat applies only then: A* is
        A* in either mode). ``diagonal`` must be decided (``with_map``); "auto"
        is resolved here, from the final mode, rule and compat (``resolve_heuristic``)."""
        assert self.diagonal is not None, "with_map() decides the diagonal first"
        mode = _core.mode_options(self.mode)
        out = dict(
            alpha=self.alpha,
            decay=self.decay,
            heuristic=resolve_heuristic(self.heuristic, self.diagonal, self.mode, self.compat),
            diagonal=self.diagonal,
            weight=self.weight,
            prefer_larger_g=mode["prefer_larger_g"] if self.prefer_larger_g is None else self.prefer_larger_g,
            skip_stale=mode["skip_stale"] if self.skip_stale is None else self.skip_stale,
            switch_on_free_only=self.switch_on_free_only,
            admissible_finish=self.admissible_finish,
            record_sets=self.record_sets,
            compat=self.compat if guided else "off",
            max_operations=self.max_operations or 0,
            time_limit=self.time_limit or 0.0,
            cancel=self.cancel,
            costs=self.costs,
        )
        if self.corridor is not None and not isinstance(self.corridor, CorridorSpec):
            out["labels"], out["allowed_labels"] = self.corridor[0], list(self.corridor[1])
        return out


def resolve_heuristic(heuristic: str, diagonal: str, mode: str = DEFAULT_MODE, compat: Optional[str] = "off") -> str:
    """The heuristic a search with these settings uses: ``heuristic`` unless
    it is "auto"; "auto" is Euclidean in reference mode and under compat
    llm-astar (the paper's rules and counts, for A* too), else the move rule's
    tightest admissible heuristic. By the mode's name, not its tie flags: an
    explicit ``skip_stale`` in reference mode keeps Euclidean. The rule is the
    core's (search.hpp resolve_heuristic)."""
    _choice("heuristic", heuristic, HEURISTICS)
    _choice("diagonal policy", diagonal, DIAGONALS)
    paper_rules = mode == "reference" or (compat or "off") != "off"
    return _core.resolve_heuristic(heuristic, diagonal, paper_rules)


def map_diagonal(occupancy) -> str:
    """The move rule a map carries: a Scene's ``diagonal_convention`` (the
    native Scene's by its format), ``always`` for an array or a Grid."""
    rule = getattr(occupancy, "diagonal_convention", None)
    if isinstance(rule, str):
        return rule
    if isinstance(occupancy, _core.Scene):
        from .maps import format_diagonal

        return format_diagonal(occupancy.format)
    return DEFAULT_DIAGONAL
