"""What a plan is: the methods (``Method``: a kind with its alpha, decay,
weight and the guide's settings: the one place a method's alpha and decay
are set), the record of one planned query (``PlanResult``: the search
beside what every stage did), one guidance as another method sees it
(``seen_by``) and the one search call of a plan. ``guiding`` and
``planner`` build these; they sit below both so that the record needs
nothing of the pipeline.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, List, Optional, Sequence, Tuple

from .. import _core
from ..errors import InputError, ModelError, option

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


def record_call(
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


def keep_failed_reply(res: PlanResult, stage: str, exc: ModelError) -> None:
    """A refused or failed stage's reply and token usage stay in the record
    (the reply explains the fallback; the tokens were paid for)."""
    if exc.reply is not None:
        res.replies[stage] = exc.reply
    if exc.usage:
        res.usage[stage] = exc.usage


def seen_by(guidance: PlanResult, m: "Method") -> PlanResult:
    """One guidance as method ``m`` sees it, so that comparing methods on one
    query costs one LLM call and one VLM call: mmp-astar and llm-vlm-only
    keep what the VLM kept (where the guidance ran a VLM), the others the LLM
    waypoints and nothing the VLM did. Alpha and decay are ``m``'s
    (mmp-astar's; the others are alpha 1, per-switch); the record is named ``m.name``."""
    from dataclasses import replace

    if m.kind in ("mmp-astar", "llm-vlm-only") and guidance.method == "mmp-astar":
        res = replace(
            guidance,
            fallbacks=list(guidance.fallbacks),
            timings=dict(guidance.timings),
            replies=dict(guidance.replies),
            usage=dict(guidance.usage),
            notes=list(guidance.notes),
            search_waypoints=list(guidance.search_waypoints),
            calls=dict(guidance.calls),
            exchanges=dict(guidance.exchanges),
        )
    else:  # without a VLM stage (llm-astar's guidance) the search gets every LLM waypoint
        res = replace(
            guidance,
            method="llm-astar",
            vlm="none",
            vlm_selected=None,
            fallbacks=[f for f in guidance.fallbacks if not f.startswith("vlm")],
            timings={k: v for k, v in guidance.timings.items() if k == "llm_s"},
            replies={k: v for k, v in guidance.replies.items() if k != "vlm"},
            usage={k: v for k, v in guidance.usage.items() if k != "vlm"},
            notes=[n for n in guidance.notes if not n.startswith("vlm:")],
            calls={k: v for k, v in guidance.calls.items() if k != "vlm"},
            exchanges={k: v for k, v in guidance.exchanges.items() if k != "vlm"},
            search_waypoints=list(guidance.llm_waypoints),
        )
    res.method = m.name
    res.alpha = m.alpha if m.kind == "mmp-astar" else 1.0
    res.decay = m.decay if m.kind == "mmp-astar" else "per-switch"
    return res


def run_search(scene, res: PlanResult, *, guided: bool, options: dict) -> PlanResult:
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
        if self.kind != "mmp-astar" and self.alpha != 1.0:
            raise InputError(f"{self.kind} is alpha = 1; use mmp-astar for a decaying alpha")
        check_alpha(self.alpha)


def check_alpha(alpha: Optional[float]) -> None:
    """An alpha (None: the default) within (0, 1], or one line naming the
    option (``errors.option``: ``--alpha`` while the CLI runs)."""
    if alpha is not None and not 0 < alpha <= 1:  # NaN fails this too
        raise InputError(f"{option('alpha', alpha, f'{alpha:g}')} must be within (0, 1]")


def guide_waypoint_counts(methods: Sequence[Method]) -> List[Optional[int]]:
    """The distinct coarse-guide waypoint counts the methods need (None = the
    guide's default): one guidance per count and query. The corridor asks the
    guide for its corridor, not for waypoints: it needs no guidance."""
    return list(dict.fromkeys(m.guide_waypoint_count for m in methods if m.kind not in (*UNGUIDED, CORRIDOR)))
