"""Planning queries (paper Fig. 1, Algorithm 1): ``plan_query`` runs
methods on one query from one guidance (``guiding``: the model stages,
run there once per query and guide setting), each method searched with its
own alpha and decay (``Method``: where they are set); ``Planner`` is one
method with its stages built once, ``plan`` being ``plan_query`` with them.
The corridor methods search the coarse guide's block corridor instead
(design.md section 5.8).
"""

from __future__ import annotations

import time
from typing import List, Optional, Sequence, Tuple

from .. import _core
from ..errors import InputError
from .factories import STAGE_SETTINGS, refuse_stage_settings
from .guiding import VLM_KINDS, built_stages, count_guides, guide_query, stage_of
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
    guide_waypoint_counts,
    keep_failed_reply,
    record_call,
    run_search,
    seen_by,
)
from .stages import Proposal, Selection  # noqa: F401  (the slots' return types; re-exported)
from .vlm import NoVLM

Point = Tuple[int, int]

# Where alpha and decay moved, for the keyword that still names them elsewhere.
METHOD_SETTINGS = {
    "alpha": "alpha is set on the Method (Method(name, 'mmp-astar', alpha=A), or the name mmp-astar@A)",
    "decay": "decay is set on the Method (Method(name, 'mmp-astar', decay=D), or the name mmp-astar/D)",
}


def refuse_method_settings(keywords, where: str, error=TypeError) -> None:
    """One line for alpha / decay given to ``where``: they are each Method's."""
    for name in METHOD_SETTINGS:
        if name in keywords:
            raise error(f"{METHOD_SETTINGS[name]}, not on {where}")


class Planner:
    """One method and its stages, built once (a guide's per-map abstraction
    and a model client serve every query): ``plan`` is ``plan_query`` with
    them, this planner's search options and snap radius.

    >>> planner = Planner(method="mmp-astar")            # offline: coarse + clearance
    >>> result = planner.plan(scene, (5, 5), (90, 50))   # doctest: +SKIP
    >>> Planner(method=Method("mmp-astar@0.9", "mmp-astar", alpha=0.9, decay="normalised"))  # doctest: +SKIP
    """

    def __init__(
        self,
        *,
        method="mmp-astar",
        llm=None,
        vlm=None,
        snap_radius: int = 0,
        compat: Optional[str] = None,
        **search_options,
    ):
        """``method``: a name of METHODS (its paper's defaults: DEFAULT_ALPHA,
        DEFAULT_DECAY for mmp-astar, design.md section 5.7) or a ``Method``,
        which carries its alpha and decay. ``llm`` / ``vlm``: a spec text, a
        ``StageConfig``, a stage object or None (the slot's default); only
        the stages the method uses are built (a model stage may need a key),
        offline ones following the search's move rule."""
        refuse_method_settings(search_options, "the Planner")
        refuse_stage_settings({k: v for k, v in search_options.items() if k in STAGE_SETTINGS}, "the Planner")
        if not isinstance(method, Method):
            if method not in METHODS:
                raise InputError(f"method {method!r} is not one of {', '.join(METHODS)}")
            method = Method(method, method)
        self.method = method
        diagonal = search_options.get("diagonal", "always")
        guided = method.kind not in UNGUIDED
        self.llm = stage_of(llm, "llm", diagonal) if guided else NoLLM()
        self.vlm = stage_of(vlm, "vlm", diagonal) if method.kind in VLM_KINDS else NoVLM()
        check_snap_radius(snap_radius, compat)
        self.snap_radius = snap_radius
        self.compat = _core.parse_compat(compat or "off")
        self.search_options = {**search_options, "compat": self.compat}

    def plan(self, scene, start, goal) -> PlanResult:
        """The model stages, then the search with the waypoints they left."""
        (res,) = plan_query(
            scene, start, goal, [self.method], (self.llm, self.vlm), self.search_options, snap_radius=self.snap_radius
        )
        return res


def check_snap_radius(snap_radius: int, compat: Optional[str]) -> None:
    """A snap radius (cells a blocked LLM waypoint may move to a free one) the compat mode allows."""
    if snap_radius < 0:
        raise InputError("snap radius must be >= 0")
    if snap_radius and _core.parse_compat(compat or "off") != "off":
        raise InputError("snapping waypoints is not part of compat mode llm-astar")


CORRIDOR_GUIDE = "the corridor methods need the offline coarse guide in the LLM slot (--llm coarse)"


def corridor_guide(llm):
    """The coarse guide whose corridor the corridor methods search; InputError
    when the LLM slot holds anything else (a model has no block abstraction)."""
    from .offline.coarse import CoarseGuide

    if not isinstance(llm, CoarseGuide):
        raise InputError(CORRIDOR_GUIDE)
    return llm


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


def plan_query(
    scene,
    start,
    goal,
    methods: Sequence[Method],
    stages=None,
    search_options: Optional[dict] = None,
    *,
    snap_radius: int = 0,
    native_corridor: bool = False,
) -> List[PlanResult]:
    """Every method on one query, one PlanResult each, in ``methods``' order.

    One guidance per guide setting serves every guided method (one LLM and
    one VLM call, whatever the number of methods), so all of them see the same
    waypoints: LLM-A* the LLM's, MMP-A* what the VLM kept. Each method's
    alpha and decay are its ``Method``'s (nowhere else). ``stages``: None
    (the offline stand-ins, coarse and clearance) or a pair ``(llm, vlm)``
    of spec texts, ``StageConfig``s or stage objects (None: the slot's
    default); what the methods need is derived from it (a VLM only when one
    sees it, the coarse guide once per waypoint count). Stage objects, built
    once, serve many queries (the guide's per-map abstraction, a client).
    ``search_options``: heuristic, diagonal, compat, mode (default
    reference: the paper's counts), record_sets, ... for every search (a
    method adds its decay or weight). ``snap_radius``: a blocked LLM
    waypoint moves to a free cell within it (0: dropped). Polyline methods
    get no search (``search`` None); their points are ``search_waypoints``.
    ``native_corridor``: a corridor method runs as one native call where the
    guide allows it (``CoarseGuide.native_corridor``; same counts, the
    core's clocks, no ``PlanResult.corridor`` cells to draw).
    """
    from ..search import check_free

    options = {"mode": "reference", **(search_options or {})}  # the paper's counts unless asked
    refuse_method_settings(options, "plan_query's search_options", InputError)
    compat = options.pop("compat", None) or "off"
    llm, vlm = built_stages(stages, methods, options.get("diagonal") or "always")
    if llm is not None:  # a method is guided: its waypoints may be snapped
        check_snap_radius(snap_radius, compat)
    guides = count_guides(llm, guide_waypoint_counts(methods))
    start, goal = check_free(scene, start, "start"), check_free(scene, goal, "goal")
    guidances = {
        count: guide_query(scene, start, goal, stage, vlm, compat=compat, snap_radius=snap_radius)
        for count, stage in guides.items()
    }
    corridor = corridor_guide(llm) if any(m.kind == CORRIDOR for m in methods) else None
    results = []
    for m in methods:
        method_options = {**options, "compat": compat}
        if m.kind == CORRIDOR:
            results.append(_corridor_search(scene, start, goal, m, corridor, method_options, native_corridor))
            continue
        if m.kind in UNGUIDED:
            res = PlanResult(
                method=m.name, search=None, alpha=1.0, llm="none", vlm="none", start=start, goal=goal, compat=compat
            )
            if m.kind == "wastar":
                method_options["weight"] = m.weight
            results.append(run_search(scene, res, guided=False, options=method_options))
            continue
        res = seen_by(guidances[m.guide_waypoint_count], m)
        res.start, res.goal = start, goal
        if m.kind in POLYLINE_METHODS:
            results.append(res)
            continue
        if m.kind == "mmp-astar":
            method_options["decay"] = m.decay
        results.append(run_search(scene, res, guided=True, options=method_options))
    return results
