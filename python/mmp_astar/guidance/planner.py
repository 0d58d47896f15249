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

import math
import time
from dataclasses import dataclass, field
from typing import Any, List, Optional, Sequence, Tuple, cast

from .. import _core
from ..errors import InputError, ModelError
from .factories import make_llm_stage, make_vlm_stage
from .llm import NoLLM
from .stages import Proposal, Selection  # noqa: F401  (the slots' return types; re-exported)
from .vlm import NoVLM

Point = Tuple[int, int]

METHODS = ("astar", "llm-astar", "mmp-astar")
# The method mmp-astar's defaults (design.md section 5.7): the paper's alpha 0.7
# (Sec. 4.1) and its per-switch decay alpha^k (Algorithm 1), spelled once in
# cpp/include/mmp/method_defaults.hpp (mmp_plan reads the same constants).
# The setting measured better with the offline guides, alpha 0.9 with the
# normalised schedule alpha^(k/n) (docs/benchmarks.md), is the named method
# ``mmp-astar@0.9/normalised``.
DEFAULT_ALPHA: float = _core.MMP_ASTAR_ALPHA
DEFAULT_DECAY: str = _core.MMP_ASTAR_DECAY


@dataclass
class PlanResult:
    """One planned query: the search result plus what every stage did."""

    method: str
    search: Any  # mmp_astar.SearchResult
    alpha: float
    llm: str
    vlm: str
    # The decay schedule the search used beside alpha (design.md section 5.7);
    # methods without a decaying alpha search with the core's per-switch.
    decay: str = "per-switch"
    llm_waypoints: List[Point] = field(default_factory=list)  # validated LLM candidates
    vlm_selected: Optional[List[Point]] = None  # None when no VLM ran
    fallbacks: List[str] = field(default_factory=list)
    timings: dict = field(default_factory=dict)  # seconds per stage
    guide_operations: int = 0
    guide_build_operations: int = 0  # the guide's per-map build, paid once
    replies: dict = field(default_factory=dict)
    usage: dict = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)
    dropped: list = field(default_factory=list)  # (point, reason) from validation
    start: Optional[Point] = None
    goal: Optional[Point] = None
    search_waypoints: List[Point] = field(default_factory=list)  # what the stages handed the search
    compat: str = "off"  # docs/design.md section 5
    # Model stages only (those with an endpoint): stage -> what the call gave
    # (model, outcome answered|cached|failed, kind of failure, tokens; endpoint
    # without credentials, prompt variant and SHA-256, finish reason, latency;
    # for the VLM the ids it kept).
    calls: dict = field(default_factory=dict)
    # Model stages only, not in to_dict: stage -> {"prompt": text, "images":
    # {"clean": PNG, "marked": PNG}} as sent (OUT/samples.jsonl's full mode).
    exchanges: dict = field(default_factory=dict)
    # Corridor methods only, not in to_dict: the offline.coarse.BlockCorridor the
    # search read (design.md section 5.8), for a picture of its cells.
    corridor: Any = None

    @property
    def waypoints(self) -> List[Point]:
        """The target list the search used: start, waypoints, goal."""
        return self.search.waypoints

    def to_dict(self) -> dict:
        s = self.search
        return {
            "method": self.method,
            "found": s.found,
            "stopped": s.stopped,  # a bound stopped the search: "operations" | "time" | "cancelled"; None
            "path": [list(p) for p in s.path],
            "length": s.length,
            "cost": s.cost,  # == length on a map without costs
            "operations": s.operations,
            "storage": s.storage,
            "expansions": s.expansions,
            "peak_open": s.peak_open,
            "target_switches": s.target_switches,
            "waypoints": [list(p) for p in s.waypoints],
            "llm_waypoints": [list(p) for p in self.llm_waypoints],
            "vlm_selected": None if self.vlm_selected is None else [list(p) for p in self.vlm_selected],
            "dropped_waypoints": [[list(p), why] for p, why in self.dropped]
            + [[list(p), "blocked"] for p in s.dropped_waypoints],
            "fallbacks": list(self.fallbacks),
            "guide_operations": self.guide_operations,
            "guide_build_operations": self.guide_build_operations,
            "alpha": self.alpha,
            "decay": self.decay,
            "compat": self.compat,
            "heuristic": s.heuristic,  # the one searched with ("auto" resolved: design.md 5.7)
            "llm": self.llm,
            "vlm": self.vlm,
            "timings": dict(self.timings),
            "usage": dict(self.usage),
            "replies": dict(self.replies),
            "notes": list(self.notes),
            "calls": {k: dict(v) for k, v in self.calls.items()},
        }


# ----------------------------------------------------------------- planner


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
        self.llm = (
            NoLLM()
            if method == "astar"
            else (
                llm
                if llm is not None and not isinstance(llm, str)
                else make_llm_stage(llm, diagonal=diagonal, route_table=route_table)
            )
        )
        self.vlm = (
            NoVLM()
            if method != "mmp-astar"
            else (vlm if vlm is not None and not isinstance(vlm, str) else make_vlm_stage(vlm, diagonal=diagonal))
        )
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

    def plan(self, scene, start, goal) -> PlanResult:
        """Model stages, then the search with the waypoints they left."""
        return self.finish(scene, self.guide(scene, start, goal))

    def finish(self, scene, res: PlanResult) -> PlanResult:
        """The search on a guidance from ``guide`` (or ``for_method``)."""
        return _search(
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
                _keep_failed_reply(res, "llm", exc)
                _record_call(res, "llm", self.llm, exc=exc, call=exc.call)
            res.timings["llm_s"] = time.perf_counter() - t0
            if prop is not None:
                _record_call(res, "llm", self.llm, usage=prop.usage, call=prop.call)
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
                _record_call(res, "vlm", self.vlm, usage=sel.usage, call=sel.call)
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
                _keep_failed_reply(res, "vlm", exc)
                _record_call(res, "vlm", self.vlm, exc=exc, call=exc.call)
                res.vlm_selected = list(waypoints)
            res.timings["vlm_s"] = time.perf_counter() - t0
        res.search_waypoints = waypoints
        return res


def failure_kind(exc: Exception) -> str:
    """A model stage's failure as the Model calls account counts it."""
    from ..errors import AuthError, EndpointError, EndpointTimeout, ModelOutputError, PromptTooLarge

    if isinstance(exc, EndpointTimeout):
        return "timeout"
    if isinstance(exc, AuthError):
        return "key refused"
    if isinstance(exc, EndpointError):
        return f"HTTP {exc.status}" if exc.status else "no usable response"
    if isinstance(exc, ModelOutputError):
        # What the reply was (parsing.REPLY_KINDS), when the stage's parser said.
        return exc.kind or "refused reply"
    if isinstance(exc, PromptTooLarge):
        return "prompt too large"
    return exc.__class__.__name__


# What a stage's Proposal.call / Selection.call holds that records keep (the
# prompt text and images go to PlanResult.exchanges instead).
CALL_FIELDS = ("endpoint", "prompt_variant", "prompt_sha256", "finish_reason", "latency_s", "served_model")


def _record_call(
    res: PlanResult,
    stage: str,
    slot,
    *,
    usage: Optional[dict] = None,
    exc: Optional[ModelError] = None,
    call: Optional[dict] = None,
) -> None:
    """What a model stage's call gave, for the account; offline stages make no call."""
    if getattr(slot, "client", None) is None:
        return
    call = call or {}
    usage = usage if usage is not None else (getattr(exc, "usage", None) or {})
    record = {
        "model": slot.name,
        "prompt_tokens": int(usage.get("prompt_tokens") or 0),
        "completion_tokens": int(usage.get("completion_tokens") or 0),
        "cached": bool(usage.get("cached")),
        **{k: call.get(k) for k in CALL_FIELDS},
    }
    if exc is None:
        record["outcome"] = "cached" if usage.get("cached") else "answered"
    else:
        record.update(outcome="failed", kind=failure_kind(exc), error=" ".join(str(exc).split())[:300])
    res.calls[stage] = record
    exchange = {k: call[k] for k in ("prompt", "images") if k in call}
    if exchange:
        res.exchanges[stage] = exchange


def _keep_failed_reply(res: PlanResult, stage: str, exc: ModelError) -> None:
    """A refused or failed stage's reply and token usage stay in the record
    (the reply explains the fallback; the tokens were paid for)."""
    if exc.reply is not None:
        res.replies[stage] = exc.reply
    if exc.usage:
        res.usage[stage] = exc.usage


def for_method(guidance: PlanResult, method: str, alpha: Optional[float] = None) -> PlanResult:
    """One guidance (from an mmp-astar or llm-astar planner's ``guide``) as
    another method sees it, so that comparing methods on one query costs one
    LLM call and one VLM call, as in the benchmark: llm-astar keeps the LLM
    waypoints and drops what the VLM did; astar keeps nothing. ``alpha``:
    mmp-astar's (the guidance's own when None); the others are alpha 1."""
    from dataclasses import replace

    if method not in METHODS:
        raise InputError(f"method {method!r} is not one of {', '.join(METHODS)}")
    if method == "astar":
        return PlanResult(
            method="astar",
            search=None,
            alpha=1.0,
            llm="none",
            vlm="none",
            start=guidance.start,
            goal=guidance.goal,
            compat=guidance.compat,
        )
    if method == "mmp-astar":
        if guidance.method != "mmp-astar":
            raise InputError("an mmp-astar result needs the guidance of an mmp-astar planner")
        return replace(
            guidance,
            alpha=guidance.alpha if alpha is None else alpha,
            fallbacks=list(guidance.fallbacks),
            timings=dict(guidance.timings),
            replies=dict(guidance.replies),
            usage=dict(guidance.usage),
            notes=list(guidance.notes),
            search_waypoints=list(guidance.search_waypoints),
            calls=dict(guidance.calls),
            exchanges=dict(guidance.exchanges),
        )
    timings = {k: v for k, v in guidance.timings.items() if k == "llm_s"}
    return replace(
        guidance,
        method="llm-astar",
        alpha=1.0,
        decay="per-switch",
        vlm="none",
        vlm_selected=None,
        fallbacks=[f for f in guidance.fallbacks if not f.startswith("vlm")],
        timings=timings,
        replies={k: v for k, v in guidance.replies.items() if k != "vlm"},
        usage={k: v for k, v in guidance.usage.items() if k != "vlm"},
        notes=[n for n in guidance.notes if not n.startswith("vlm:")],
        calls={k: v for k, v in guidance.calls.items() if k != "vlm"},
        exchanges={k: v for k, v in guidance.exchanges.items() if k != "vlm"},
        search_waypoints=list(guidance.llm_waypoints),
    )


def _search(scene, res: PlanResult, *, guided: bool, options: dict) -> PlanResult:
    """The one search call of a plan: a guided search gets the guidance's
    waypoints (and the compat mode), A* and weighted A* none (A* is A* in
    either mode; search.search decides that from ``waypoints=None``)."""
    from ..search import search

    assert res.start is not None and res.goal is not None  # every caller's result holds its query
    t0 = time.perf_counter()
    res.search = search(
        scene, res.start, res.goal, waypoints=res.search_waypoints if guided else None, alpha=res.alpha, **options
    )
    res.timings["search_s"] = time.perf_counter() - t0
    res.timings["total_s"] = sum(res.timings.get(k, 0.0) for k in ("llm_s", "vlm_s", "search_s"))
    return res


# ----------------------------------------------------------------- several methods on one query

# Methods that draw the straight polyline through the waypoints instead of searching
# (the paper's Table 2 baselines LLM-only and LLM+VLM-only).
POLYLINE_METHODS = ("llm-only", "llm-vlm-only")
UNGUIDED = ("astar", "wastar")
# A* restricted to the coarse guide's block corridor (design.md section 5.8):
# it reads the guide's map abstraction, not its waypoints.
CORRIDOR = "corridor"
# The corridor's defaults, measured (docs/benchmarks.md, "Corridor block
# side"): the route's own nodes (ring 0) of an abstraction in 3 x 3 blocks,
# on the front on all four generated and published sets.
# Spelled once, in the core (cpp/include/mmp/method_defaults.hpp), which mmp_plan --corridor reads.
CORRIDOR_RING: int = _core.CORRIDOR_RING
CORRIDOR_BLOCK: int = _core.CORRIDOR_BLOCK


@dataclass(frozen=True)
class Method:
    """One planner of a comparison (bench/methods.py parses ``--methods`` into these)."""

    name: str  # as reported
    kind: str  # astar | llm-astar | mmp-astar | wastar | corridor | llm-only | llm-vlm-only
    alpha: float = math.nan  # nan: the kind's default, DEFAULT_ALPHA for mmp-astar, 1 for the others
    weight: float = 1.0
    decay: str = DEFAULT_DECAY  # mmp-astar's decay schedule
    guide_waypoint_count: Optional[int] = None  # coarse guide's waypoint count; None = its default
    ring: Optional[int] = None  # corridor: rings of neighbouring nodes around the route (None: CORRIDOR_RING)
    block: Optional[int] = None  # corridor: the abstraction's block side (None: CORRIDOR_BLOCK)

    def __post_init__(self):
        if math.isnan(self.alpha):  # Method("mmp-astar", "mmp-astar") is the paper's (design.md section 5.7)
            object.__setattr__(self, "alpha", DEFAULT_ALPHA if self.kind == "mmp-astar" else 1.0)


def guide_waypoint_counts(methods: Sequence[Method]) -> List[Optional[int]]:
    """The distinct coarse-guide waypoint counts the methods need (None = the
    guide's default): one guidance per count and query. The corridor asks the
    guide for its corridor, not for waypoints: it needs no guidance."""
    return list(dict.fromkeys(m.guide_waypoint_count for m in methods if m.kind not in (*UNGUIDED, CORRIDOR)))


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
    if native and guide.native_corridor(options.get("diagonal") or "always"):
        return _native_corridor_search(scene, res, m, guide, ring, block, options)
    t0 = time.perf_counter()
    corridor = guide.corridor(scene, start, goal, ring=ring, block=block)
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
    _search(scene, res, guided=False, options={**options, "weight": m.weight, "corridor": corridor.search_option})
    if res.search.corridor_fallback:
        res.fallbacks.append("corridor cut (goal not reached inside it) -> full map")
    return res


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
    planner=None,
    search_options: Optional[dict] = None,
    native_corridor: bool = False,
) -> List[PlanResult]:
    """Every method on one query, one PlanResult each, in ``methods``' order.

    One guidance per guide setting serves every guided method (one LLM and
    one VLM call, whatever the number of methods), so all of them see the same
    waypoints: LLM-A* the LLM's, MMP-A* what the VLM kept. ``planner``: the
    Planner whose stages guide (an mmp-astar one when a method needs the VLM),
    or a dict {guide_waypoint_count: Planner}; None when no method is guided.
    ``search_options``: heuristic, diagonal, compat, record_sets, ... for every
    search (a method adds its decay or weight). Polyline methods get no search
    (``search`` None); their points are ``search_waypoints``.
    ``native_corridor``: a corridor method runs as one native call where the
    guide allows it (``CoarseGuide.native_corridor``; same counts, the core's
    clocks, no ``PlanResult.corridor`` cells to draw).
    """
    options = {"mode": "reference", **(search_options or {})}  # the paper's counts unless asked (as Planner)
    planners = planner if isinstance(planner, dict) else {None: planner}
    from ..search import check_free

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
            results.append(_search(scene, res, guided=False, options={**method_options, "compat": compat}))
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
        results.append(_search(scene, res, guided=True, options={**method_options, "compat": compat}))
    return results
