"""Guiding one query (paper Fig. 1, Algorithm 1): map -> LLM waypoints ->
validation -> VLM selection -> the waypoints the search gets. The one place
the model stages run: ``planner.plan_query`` calls it for every guided
method (and so ``Planner``, ``mmp plan`` and every benchmark query); the
benchmark's prefetch and dry run call ``guide_query`` alone (they need the stages'
calls, not the searches).

Stages are objects with one method each, so that a model endpoint, an
offline stand-in or nothing at all can fill either slot:

- LLM slot: ``propose(scene, start, goal) -> Proposal``
- VLM slot: ``select(scene, start, goal, candidates) -> Selection``

Failure policy (recorded in ``PlanResult.fallbacks``, never silent): an LLM
failure or no usable waypoint -> plain A* (compat llm-astar: the goal stays the
target, f = g + 2h, as in the published code); a VLM failure -> keep every LLM
waypoint. A replay-cache miss is an error, not a fallback.

Compat ``llm-astar`` filters LLM waypoints as the published LLM-A* code does
(``search.llm_astar_waypoints``) instead of ``validate_waypoints``; the
scene must be loaded in the same mode (docs/design.md section 5).
"""

from __future__ import annotations

import time
from typing import Any, Dict, List, Optional, Sequence, Tuple, cast

from ..errors import InputError, ModelError
from .plan_result import UNGUIDED, Method, PlanResult, keep_failed_reply, record_call
from .stage_config import StageConfig

Point = Tuple[int, int]

# The kinds that read the VLM slot's selection (the others see only the LLM's waypoints).
VLM_KINDS = ("mmp-astar", "llm-vlm-only")
WAYPOINT_COUNTS = "methods with /wpN or /wpall set the coarse guide's waypoint count: they need --llm coarse"


def stage_of(value: Any, slot: str, diagonal: str = "always"):
    """A slot's stage: ``value`` itself when it is one (an object with
    ``propose`` / ``select``), else the stage its spec text, ``StageConfig``
    or None (the slot's default) describes, following the search's move rule."""
    from .factories import make_llm_stage, make_vlm_stage

    if value is not None and not isinstance(value, (str, StageConfig)):
        return value
    make = make_llm_stage if slot == "llm" else make_vlm_stage
    return make(value, diagonal=diagonal)


def built_stages(stages: Any, methods: Sequence[Method], diagonal: str = "always") -> Tuple[Any, Any]:
    """(llm, vlm): the stages ``methods`` need, built from ``stages`` (None:
    the offline stand-ins; a pair of spec texts, ``StageConfig``s or stage
    objects, each None for its slot's default). A slot no method reads is
    None and is not built (a model stage may need a key): the LLM slot for
    A* and weighted A* alone, the VLM slot unless a method sees it."""
    if stages is None:
        llm, vlm = None, None
    elif isinstance(stages, (tuple, list)) and len(stages) == 2:
        llm, vlm = stages
    else:
        raise InputError(
            f"stages: a pair (llm, vlm) of spec texts, StageConfigs or stage objects, or None, "
            f"not {type(stages).__name__}"
        )
    kinds = {m.kind for m in methods}
    if not kinds - set(UNGUIDED):
        return None, None
    return stage_of(llm, "llm", diagonal), stage_of(vlm, "vlm", diagonal) if kinds & set(VLM_KINDS) else None


def count_guides(llm: Any, counts: Sequence[Optional[int]]) -> Dict[Optional[int], Any]:
    """{waypoint count: the LLM slot's stage for it}: ``llm`` itself for the
    guide's default (None), else the coarse guide emitting that many (one
    guide: its per-map build is shared); InputError for another stage."""
    from .offline.coarse import CoarseGuide

    guides: Dict[Optional[int], Any] = {}
    for count in counts:
        if count is None:
            guides[count] = llm
        elif isinstance(llm, CoarseGuide):
            guides[count] = llm.with_max_waypoints(count)
        else:
            raise InputError(WAYPOINT_COUNTS)
    return guides


def guide_query(scene, start, goal, llm, vlm=None, *, compat: str = "off", snap_radius: int = 0) -> PlanResult:
    """The model stages on one query: a PlanResult whose ``search`` is None
    and whose ``search_waypoints`` are what the search will get (its method
    ``mmp-astar`` with a VLM stage, ``llm-astar`` without; ``plan_result.seen_by``
    gives each method its view). ``start`` / ``goal`` are checked free cells."""
    from ..search import check_compat, llm_astar_waypoints
    from .parsing import validate_waypoints

    compat = check_compat(scene, compat)
    res = PlanResult(
        method="mmp-astar" if vlm is not None else "llm-astar",
        search=None,
        alpha=1.0,  # each method's view sets its own (seen_by)
        llm=llm.name,
        vlm=vlm.name if vlm is not None else "none",
        start=start,
        goal=goal,
        compat=compat,
    )
    without = "A*" if compat == "off" else "goal as target (compat llm-astar)"
    t0 = time.perf_counter()
    try:
        prop = llm.propose(scene, start, goal)
    except ModelError as exc:
        prop = None
        res.fallbacks.append(f"llm failed ({exc.__class__.__name__}: {exc}) -> {without}")
        res.dropped = list(getattr(exc, "dropped", None) or [])  # the reply's refused lists
        keep_failed_reply(res, "llm", exc)
        record_call(res, "llm", llm, exc=exc, call=exc.call)
    res.timings["llm_s"] = time.perf_counter() - t0
    if prop is not None:
        record_call(res, "llm", llm, usage=prop.usage, call=prop.call)
        if prop.reply is not None:
            res.replies["llm"] = prop.reply
        res.usage["llm"] = prop.usage
        res.guide_operations = prop.guide_operations
        res.guide_build_operations = prop.guide_build_operations
        if prop.note:
            res.notes.append(f"llm: {prop.note}")
        if compat == "off":
            v = validate_waypoints(prop.waypoints, scene.occupancy, start, goal, snap_radius=snap_radius)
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
    if vlm is not None and waypoints:
        waypoints = _select(res, scene, start, goal, vlm, waypoints, without)
    res.search_waypoints = waypoints
    return res


def _select(res: PlanResult, scene, start, goal, vlm, waypoints: List[Point], without: str) -> List[Point]:
    """The VLM stage on the LLM's waypoints, recorded in ``res``: the ones it kept (all of them when it failed)."""
    t0 = time.perf_counter()
    try:
        sel = vlm.select(scene, start, goal, waypoints)
        record_call(res, "vlm", vlm, usage=sel.usage, call=sel.call)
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
    except ModelError as exc:
        res.fallbacks.append(f"vlm failed ({exc.__class__.__name__}: {exc}) -> all LLM waypoints kept")
        keep_failed_reply(res, "vlm", exc)
        record_call(res, "vlm", vlm, exc=exc, call=exc.call)
        res.vlm_selected = kept = list(waypoints)
    res.timings["vlm_s"] = time.perf_counter() - t0
    return kept
