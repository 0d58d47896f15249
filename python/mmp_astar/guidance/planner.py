"""The MMP-A* pipeline (paper Fig. 1, Algorithm 1): map -> barrier text ->
LLM waypoints -> validation -> the two VLM images -> VLM selection -> search.

Stages are small objects with one method each, so that a model endpoint, an
offline stand-in or nothing at all can fill either slot:

- LLM slot: ``propose(scene, start, goal) -> Proposal``
- VLM slot: ``select(scene, start, goal, candidates) -> Selection``

``make_llm_stage`` / ``make_vlm_stage`` build them from a spec string:
``coarse`` / ``clearance`` (offline, deterministic), ``none``,
``oracle:KIND:RATE`` (synthetic waypoints with controlled error, LLM slot only),
``replay:PROVIDER:MODEL`` (answers only from the response cache) or
``PROVIDER:MODEL`` (any OpenAI-compatible endpoint).

Failure policy (recorded in ``PlanResult.fallbacks``, never silent): an LLM
failure or no usable waypoint -> plain A* (compat llm-astar: the goal stays the
target, f = g + 2h, as in the published code); a VLM failure -> keep every LLM
waypoint. A replay-cache miss is an error, not a fallback.

``Planner(compat="llm-astar")`` filters LLM waypoints as the published LLM-A*
code does (``search.llm_astar_waypoints``) instead of ``validate_waypoints``;
the scene must be loaded in the same mode (docs/design.md section 5).
"""

from __future__ import annotations

import time
from typing import List, Optional, Sequence, Tuple, cast

from .. import _core
from ..errors import InputError, ModelError
from .factories import make_llm_stage, make_vlm_stage
from .llm import NoLLM
from .plan_result import (  # noqa: F401  (re-exported: the planner's API)
    CALL_FIELDS,
    CORRIDOR,
    CORRIDOR_BLOCK,
    CORRIDOR_RING,
    DEFAULT_ALPHA,
    DEFAULT_DECAY,
    METHODS,
    POLYLINE_METHODS,
    UNGUIDED,
    Method,
    PlanResult,
    failure_kind,
    for_method,
    guide_waypoint_counts,
    keep_failed_reply,
    record_call,
    run_search,
)
from .stage_config import StageConfig
from .stages import Proposal, Selection  # noqa: F401  (the slots' return types; re-exported)
from .vlm import NoVLM

Point = Tuple[int, int]

# ----------------------------------------------------------------- planner


def stage_of(value, slot: str, diagonal: str = "always", **given):
    """A slot's stage: ``value`` itself when it is one (an object with
    ``propose`` / ``select``), else the stage its spec text, ``StageConfig``
    or None (the slot's default) describes, following the search's move rule."""
    if value is not None and not isinstance(value, (str, StageConfig)):
        return value
    make = make_llm_stage if slot == "llm" else make_vlm_stage
    return make(value, diagonal=diagonal, **given)


class Planner:
    """Plans queries with one method and one pair of stages.

    >>> planner = Planner(method="mmp-astar")            # offline: coarse + clearance
    >>> result = planner.plan(scene, (5, 5), (90, 50))   # doctest: +SKIP
    """

    def __init__(
        self,
        *,
        method: str = "mmp-astar",
        llm=None,
        vlm=None,
        alpha: Optional[float] = None,
        snap_radius: int = 0,
        compat: Optional[str] = None,
        route_table: bool = False,
        **search_options,
    ):
        """``alpha`` / ``decay`` (a search option) of mmp-astar default to the
        paper's (DEFAULT_ALPHA, DEFAULT_DECAY: design.md section 5.7).
        ``route_table``: an ``llm`` given by name ``coarse`` builds its all-pairs
        route table per map (off by default)."""
        if method not in METHODS:
            raise InputError(f"method {method!r} is not one of {', '.join(METHODS)}")
        self.method = method
        # Only the stages the method uses are built (a model stage may need a key);
        # offline stages made here follow the search's move rule.
        diagonal = search_options.get("diagonal", "always")
        self.llm = NoLLM() if method == "astar" else stage_of(llm, "llm", diagonal, route_table=route_table or None)
        self.vlm = NoVLM() if method != "mmp-astar" else stage_of(vlm, "vlm", diagonal)
        if method == "llm-astar":
            alpha = 1.0 if alpha is None else alpha
            if alpha != 1.0:
                raise InputError("llm-astar is alpha = 1; use mmp-astar for a decaying alpha")
        self.alpha = DEFAULT_ALPHA if alpha is None else float(alpha)
        if not 0.0 < self.alpha <= 1.0:
            raise InputError(f"alpha {self.alpha} is outside (0, 1]")
        if snap_radius < 0:
            raise InputError("snap radius must be >= 0")
        self.snap_radius = snap_radius
        self.compat = _core.parse_compat(compat or "off")
        if self.compat != "off" and snap_radius:
            raise InputError("snapping waypoints is not part of compat mode llm-astar")
        if search_options.get("decay") is None:
            search_options["decay"] = DEFAULT_DECAY if method == "mmp-astar" else "per-switch"
        # The paper's rules and counts unless asked: a Planner's figures compare
        # methods as the paper does (the library's search defaults to fast).
        search_options.setdefault("mode", "reference")
        self.search_options = search_options

    @property
    def as_method(self) -> "Method":
        """The planner's method with its alpha and decay (``Method``: where they live)."""
        return Method(self.method, self.method, alpha=self.alpha, decay=self.search_options["decay"])

    def plan(self, scene, start, goal) -> PlanResult:
        """Model stages, then the search with the waypoints they left: ``plan_query``
        with this planner's method, stages and search options."""
        return plan_query(scene, start, goal, [self.as_method], self)[0]

    def finish(self, scene, res: PlanResult) -> PlanResult:
        """The search on a guidance from ``guide`` (or ``for_method``)."""
        return run_search(
            scene, res, guided=self.method != "astar", options={**self.search_options, "compat": self.compat}
        )

    def guide(self, scene, start, goal) -> PlanResult:
        """The model stages only: a PlanResult whose ``search`` is still None and
        whose ``search_waypoints`` are what the search will get (the benchmark
        runs several searches on one guidance)."""
        from ..search import check_compat, check_free, llm_astar_waypoints
        from .parsing import validate_waypoints

        check_compat(scene, self.compat)
        start = check_free(scene, start, "start")
        goal = check_free(scene, goal, "goal")
        uses_llm = self.method != "astar"
        uses_vlm = self.method == "mmp-astar"
        # The stages a method does not use are NoLLM / NoVLM (named "none").
        res = PlanResult(
            method=self.method,
            search=None,
            alpha=self.alpha if uses_llm else 1.0,
            decay=self.search_options["decay"],
            llm=self.llm.name,
            vlm=self.vlm.name,
            start=start,
            goal=goal,
            compat=self.compat,
        )
        waypoints: List[Point] = []
        without = "A*" if self.compat == "off" else "goal as target (compat llm-astar)"

        if uses_llm:
            t0 = time.perf_counter()
            try:
                prop = self.llm.propose(scene, start, goal)
            except ModelError as exc:
                prop = None
                res.fallbacks.append(f"llm failed ({exc.__class__.__name__}: {exc}) -> {without}")
                res.dropped = list(getattr(exc, "dropped", None) or [])  # the reply's refused lists
                keep_failed_reply(res, "llm", exc)
                record_call(res, "llm", self.llm, exc=exc, call=exc.call)
            res.timings["llm_s"] = time.perf_counter() - t0
            if prop is not None:
                record_call(res, "llm", self.llm, usage=prop.usage, call=prop.call)
                if prop.reply is not None:
                    res.replies["llm"] = prop.reply
                res.usage["llm"] = prop.usage
                res.guide_operations = prop.guide_operations
                res.guide_build_operations = prop.guide_build_operations
                if prop.note:
                    res.notes.append(f"llm: {prop.note}")
                if self.compat == "off":
                    v = validate_waypoints(prop.waypoints, scene.occupancy, start, goal, snap_radius=self.snap_radius)
                    res.dropped = list(prop.rejected) + [(tuple(p), why) for p, why in v.dropped]
                    res.llm_waypoints = [tuple(p) for p in v.waypoints]
                    if v.snapped:
                        res.notes.append(f"snapped {len(v.snapped)} waypoint(s) to free cells")
                else:
                    kept, dropped = llm_astar_waypoints(scene, start, goal, prop.waypoints)
                    res.dropped = list(prop.rejected) + [(tuple(p), "llm-astar filter") for p in dropped]
                    res.llm_waypoints = [cast(Point, tuple(p)) for p in kept]
                if not res.llm_waypoints:
                    res.fallbacks.append(f"no usable LLM waypoints -> {without}")
            waypoints = list(res.llm_waypoints)

        if uses_vlm and waypoints:
            t0 = time.perf_counter()
            try:
                sel = self.vlm.select(scene, start, goal, waypoints)
                record_call(res, "vlm", self.vlm, usage=sel.usage, call=sel.call)
                if "vlm" in res.calls:
                    res.calls["vlm"]["ids"] = [i for i in sel.ids if 1 <= i <= len(waypoints)]
                kept = [waypoints[i - 1] for i in sel.ids if 1 <= i <= len(waypoints)]
                if sel.reply is not None:
                    res.replies["vlm"] = sel.reply
                res.usage["vlm"] = sel.usage
                if sel.note:
                    res.notes.append(f"vlm: {sel.note}")
                res.vlm_selected = kept
                if not kept:
                    res.fallbacks.append(f"vlm kept no waypoint -> {without}")
                waypoints = kept
            except ModelError as exc:
                res.fallbacks.append(f"vlm failed ({exc.__class__.__name__}: {exc}) -> all LLM waypoints kept")
                keep_failed_reply(res, "vlm", exc)
                record_call(res, "vlm", self.vlm, exc=exc, call=exc.call)
                res.vlm_selected = list(waypoints)
            res.timings["vlm_s"] = time.perf_counter() - t0
        res.search_waypoints = waypoints
        return res


CORRIDOR_GUIDE = "the corridor methods need the offline coarse guide in the LLM slot (--llm coarse)"


def corridor_guide(planners: dict):
    """The coarse guide of the planners (they share one: ``with_max_waypoints``),
    whose corridor the corridor methods search; InputError when the LLM slot
    holds anything else (a model has no block abstraction)."""
    from .offline.coarse import CoarseGuide

    guide = next((p.llm for p in planners.values() if p is not None), None)
    if not isinstance(guide, CoarseGuide):
        raise InputError(CORRIDOR_GUIDE)
    return guide


def _corridor_note(res: PlanResult, allowed: int, nodes: int, block: int, route: int, ring: int, work: int) -> None:
    res.notes.append(
        f"corridor: {allowed} of {nodes} (block, component) nodes, "
        f"block {block}, route {route} nodes + ring {ring}; work: {work}"
    )


def _native_corridor_search(scene, res: PlanResult, m: Method, guide, ring: int, block: int, options: dict):
    """``_corridor_search`` in one native call (``search(..., corridor=CorridorSpec)``,
    design.md 5.8): the same counts; the guide's and the search's wall time
    are the core's own clocks (``guide_seconds``, ``search_seconds``). The
    guide's cache holds the map's abstraction (its memory guard and bound on
    the maps kept); the core reads it from the Grid."""
    from ..options import CorridorSpec
    from ..search import search

    guide.corridor_abstraction(scene, block)
    spec = CorridorSpec(ring=ring, block=block, rep_clearance=guide.rep_clearance)
    assert res.start is not None and res.goal is not None  # set by _corridor_search
    r = search(scene, res.start, res.goal, **{**options, "weight": m.weight, "corridor": spec})
    assert isinstance(r, _core.CorridorSearchResult)  # a CorridorSpec's answer
    res.search = r
    res.guide_operations = r.guide_operations
    res.guide_build_operations = r.guide_build_operations
    res.timings["llm_s"] = r.guide_seconds
    res.timings["search_s"] = r.search_seconds
    res.timings["total_s"] = r.guide_seconds + r.search_seconds
    _corridor_note(res, r.corridor_nodes, r.node_count, block, r.route_nodes, ring, r.guide_operations)
    if r.route_nodes == 0:
        res.notes.append("no coarse route: start and goal are in different components -> not found, not searched")
    elif r.corridor_fallback:
        res.fallbacks.append("corridor cut (goal not reached inside it) -> full map")
    return res


def _corridor_search(scene, start, goal, m: Method, guide, options: dict, native: bool = False) -> PlanResult:
    """A* (heuristic weight ``m.weight``) inside the guide's block corridor
    with ``m.ring`` rings of ``m.block``-sided blocks, then the full map if the goal is not reached there
    (design.md section 5.8). Counted as the bench counts guide work (section
    10.3): guide_operations = the corridor's (route + adjacency entries read),
    guide_build_operations = the map's abstraction build, operations = every
    search's pops (the core sums the fallback's)."""
    res = PlanResult(
        method=m.name,
        search=None,
        alpha=1.0,
        llm=guide.name,
        vlm="none",
        start=start,
        goal=goal,
        compat=options.get("compat") or "off",
    )
    ring = CORRIDOR_RING if m.ring is None else m.ring
    block = CORRIDOR_BLOCK if m.block is None else m.block
    costs = _search_costs(scene, options)
    if costs is not None:  # one CellCosts for the guide's abstraction and the search
        options = {**options, "costs": costs}
    # A CorridorSpec takes no travel costs (corridor_search.hpp): on costs the two calls.
    if native and costs is None and guide.native_corridor(options.get("diagonal") or "always"):
        return _native_corridor_search(scene, res, m, guide, ring, block, options)
    t0 = time.perf_counter()
    corridor = guide.corridor(scene, start, goal, ring=ring, block=block, costs=costs)
    res.timings["llm_s"] = time.perf_counter() - t0
    res.guide_operations = corridor.guide_operations
    res.guide_build_operations = corridor.guide_build_operations
    res.corridor = corridor
    _corridor_note(
        res,
        len(corridor.allowed),
        corridor.nodes,
        corridor.block,
        corridor.route_nodes,
        corridor.ring,
        corridor.guide_operations,
    )
    if corridor.route_nodes == 0 and _covers(guide.diagonal, options.get("diagonal") or "always"):
        # No coarse route: no path (coarse_route.hpp unreachable_result), answered without a search.
        from ..options import map_diagonal, resolve_heuristic
        from ..search import as_grid

        # The heuristic the search would have used, recorded as for a searched query.
        h = resolve_heuristic(
            options.get("heuristic") or "auto",
            options.get("diagonal") or map_diagonal(scene),
            options.get("mode") or "reference",
            options.get("compat"),
        )
        res.search = _core.unreachable_result(as_grid(scene), start, goal, heuristic=h)
        res.timings["search_s"] = 0.0
        res.timings["total_s"] = res.timings["llm_s"]
        res.notes.append("no coarse route: start and goal are in different components -> not found, not searched")
        return res
    run_search(scene, res, guided=False, options={**options, "weight": m.weight, "corridor": corridor.search_option})
    if res.search.corridor_fallback:
        res.fallbacks.append("corridor cut (goal not reached inside it) -> full map")
    return res


def _search_costs(scene, options: dict):
    """The travel costs a search of ``options`` on ``scene`` reads, as one
    CellCosts (the options' own, an array made one for the map's Grid, else
    the Grid's), or None: the corridor's abstraction leaves out the cells
    they block (design.md section 5.8)."""
    from ..search import as_grid

    costs = options.get("costs")
    grid = as_grid(scene)
    if costs is None:
        return grid.costs
    return costs if isinstance(costs, _core.CellCosts) else _core.CellCosts(grid, costs)


# The move rules from the most to the fewest moves: an abstraction built for one
# rule joins at least the cells a rule after it joins.
_MOVE_RULES = ("always", "no-corner-cut", "never")


def _covers(guide_rule: str, search_rule: str) -> bool:
    """Whether no route under ``guide_rule`` means no path under ``search_rule``."""
    return _MOVE_RULES.index(guide_rule) <= _MOVE_RULES.index(search_rule)


def stage_planners(llm, vlm, counts: Sequence[Optional[int]] = (None,), *, compat: Optional[str] = None, **planner):
    """The Planner(s) whose stages guide the methods: one for the guide's
    default waypoint count, or {count: Planner} when the methods ask the
    coarse guide for counts (``guide_waypoint_counts``; one guide, whose
    per-map build they share). ``vlm`` None: an llm-astar planner."""
    from .offline.coarse import CoarseGuide

    method = "mmp-astar" if vlm is not None else "llm-astar"
    # () when the corridor is the only guided kind: it reads the planner's guide, asks it for no waypoints.
    if tuple(counts) in ((None,), ()):
        return Planner(method=method, llm=llm, vlm=vlm, compat=compat, **planner)
    planners = {}
    for count in counts:
        stage = llm
        if count is not None:
            if not isinstance(llm, CoarseGuide):
                raise InputError(
                    "methods with /wpN or /wpall set the coarse guide's waypoint count: they need --llm coarse"
                )
            stage = llm.with_max_waypoints(count)  # one guide: its per-map build is shared
        planners[count] = Planner(method=method, llm=stage, vlm=vlm, compat=compat, **planner)
    return planners


def _planners(stages, methods: Sequence[Method], options: dict) -> dict:
    """{guide_waypoint_count: Planner} from what ``plan_query`` was given."""
    if hasattr(stages, "guide"):  # a Planner, or any object that guides as one
        return {None: stages}
    if isinstance(stages, dict):
        return stages
    kinds = {m.kind for m in methods}
    if not kinds - set(UNGUIDED):
        return {None: None}
    llm, vlm = (None, None) if stages is None else stages
    diagonal = options.get("diagonal") or "always"
    needs_vlm = bool(kinds & {"mmp-astar", "llm-vlm-only"})
    llm_stage = stage_of(llm, "llm", diagonal)
    vlm_stage = stage_of(vlm, "vlm", diagonal) if needs_vlm else None
    built = stage_planners(llm_stage, vlm_stage, guide_waypoint_counts(methods), compat=options.get("compat"))
    return built if isinstance(built, dict) else {None: built}


def plan_query(
    scene,
    start,
    goal,
    methods: Sequence[Method],
    stages=None,
    search_options: Optional[dict] = None,
    native_corridor: bool = False,
) -> List[PlanResult]:
    """Every method on one query, one PlanResult each, in ``methods``' order.

    One guidance per guide setting serves every guided method (one LLM and
    one VLM call, whatever the number of methods), so all of them see the same
    waypoints: LLM-A* the LLM's, MMP-A* what the VLM kept. Each method's
    alpha and decay are its ``Method``'s. ``stages``: what guides, derived
    from the methods (a VLM only when one needs it, a guide per waypoint
    count): None (the offline stand-ins, coarse and clearance), a pair
    ``(llm, vlm)`` of spec texts, ``StageConfig``s or stage objects, or a
    Planner (its stages, compat and search options; a guide built once
    serves many queries) or a dict {guide_waypoint_count: Planner}.
    ``search_options``: heuristic, diagonal, compat, record_sets, ... for every
    search, over the Planner's own (a method adds its decay or weight).
    Polyline methods get no search (``search`` None); their points are
    ``search_waypoints``. ``native_corridor``: a corridor method runs as one
    native call where the guide allows it (``CoarseGuide.native_corridor``;
    same counts, the core's clocks, no ``PlanResult.corridor`` cells to draw).
    """
    from ..search import check_free

    first = next((p for p in stages.values() if p is not None), None) if isinstance(stages, dict) else stages
    # The planner's own options under those given; alpha and decay are each method's.
    own = {k: v for k, v in (getattr(first, "search_options", None) or {}).items() if k not in ("alpha", "decay")}
    own_compat = getattr(first, "compat", None)
    if own_compat:
        own["compat"] = own_compat
    options = {"mode": "reference", **own, **(search_options or {})}  # the paper's counts unless asked (as Planner)
    planners = _planners(stages, methods, options)
    start, goal = check_free(scene, start, "start"), check_free(scene, goal, "goal")
    guidances = {key: planners[key].guide(scene, start, goal) for key in guide_waypoint_counts(methods)}
    guide = corridor_guide(planners) if any(m.kind == CORRIDOR for m in methods) else None
    compat = options.pop("compat", None) or "off"
    results = []
    for m in methods:
        method_options = dict(options)
        if m.kind == CORRIDOR:
            results.append(
                _corridor_search(scene, start, goal, m, guide, {**method_options, "compat": compat}, native_corridor)
            )
            continue
        if m.kind in UNGUIDED:
            res = PlanResult(
                method=m.name, search=None, alpha=1.0, llm="none", vlm="none", start=start, goal=goal, compat=compat
            )
            if m.kind == "wastar":
                method_options["weight"] = m.weight
            results.append(run_search(scene, res, guided=False, options={**method_options, "compat": compat}))
            continue
        guidance = guidances[m.guide_waypoint_count]
        # Without a VLM stage (an llm-astar planner) the VLM slot kept every LLM waypoint.
        sees_vlm = m.kind in ("mmp-astar", "llm-vlm-only") and guidance.method == "mmp-astar"
        res = for_method(guidance, "mmp-astar" if sees_vlm else "llm-astar")
        res.alpha = m.alpha if m.kind == "mmp-astar" else 1.0
        res.decay = m.decay if m.kind == "mmp-astar" else "per-switch"
        res.method, res.start, res.goal = m.name, start, goal
        if m.kind in POLYLINE_METHODS:
            results.append(res)
            continue
        if m.kind == "mmp-astar":
            method_options["decay"] = m.decay
        results.append(run_search(scene, res, guided=True, options={**method_options, "compat": compat}))
    return results
