"""The method grammar of ``--methods``: ``astar``, ``llm-astar[/wpN|/wpall]``,
``mmp-astar[@A][/DECAY][/wpN|/wpall]``, ``wastar:W``, ``corridor[:W][/ringN][/blockB]``,
``llm-only``, ``llm-vlm-only``; ``A:B:C`` sweeps a value. Names carry every value in full,
so two methods never share a name; two names of one setting (``mmp-astar`` and
``mmp-astar@0.7/per-switch`` under the paper's defaults) run once, under the
first (``canonical_methods``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Dict, List, Optional, Sequence, Union

from ..errors import InputError, option
from ..guidance.offline.coarse import MAX_CORRIDOR_BLOCK, MAX_CORRIDOR_RING
from ..guidance.planner import (  # noqa: F401 (the grammar's types)
    CORRIDOR,
    CORRIDOR_BLOCK,
    CORRIDOR_RING,
    DEFAULT_ALPHA,
    DEFAULT_DECAY,
    POLYLINE_METHODS,
    Method,
    guide_waypoint_counts,
)
from ..search import DECAYS

METHOD_NAMES = (
    "astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only"
)
ALPHA_SWEEP = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
ALL_WAYPOINTS = 1_000_000  # "wpall": every turning point the coarse guide finds (its default)
# The Pareto benchmark (--pareto): weighted A* over w, MMP-A* over alpha, decay
# schedule and the coarse guide's waypoint count, LLM-A*, A*. Each setting once:
# ``mmp-astar`` is the paper's 0.7 / per-switch (so the per-switch sweep skips
# 0.7) and 0.9 / normalised, the setting measured better, is in the normalised sweep.
PARETO_METHODS = (
    "astar,llm-astar,llm-astar/wp1,wastar:1.1:1.2:1.25:1.3:1.35:1.4:1.5:1.55:1.6:1.65:1.7:1.8:2:3,"
    "mmp-astar,mmp-astar@0.5:0.9/per-switch,mmp-astar@0.5:0.7:0.9:1/normalised,mmp-astar@0.5:0.7:0.9/progress,"
    "mmp-astar@0.9/normalised/wp1,mmp-astar@0.9/normalised/wp2,"
    "mmp-astar@0.9/normalised/wp4,mmp-astar@0.9/per-switch/wp1,mmp-astar@0.9/per-switch/wp2,"
    "mmp-astar@0.9/per-switch/wp4,"
    # A* in the coarse guide's block corridor (design.md section 5.8), measured
    # in docs/benchmarks.md ("Corridor block side"): the default 3 x 3 blocks,
    # the route's nodes alone at weights 1, 1.2 and 1.35 (on the front of all
    # four sets) and with one ring at 1.1 and 1.2 (the nearly optimal end of
    # the scale and complexity fronts); the 6 x 6 rows of the first
    # measurement beside them.
    "corridor:1:1.2:1.35/ring0,corridor:1.1:1.2/ring1,corridor:1.35/ring0/block6,corridor:1.1:1.35/ring1/block6"
)


# ------------------------------------------------------------------ methods


def _sweep_values(raw: str, text: str, what: str) -> List[float]:
    try:
        values = [float(v) for v in text.split(":")]
    except ValueError:
        raise InputError(f"method {raw!r}: {what} must be numbers (a sweep: A:B:C)") from None
    # inf (or 1e309, which float() reads as inf) and nan would pass the parser
    # and then fail every row; refuse them here, for a weight and an alpha alike.
    for v in values:
        if not math.isfinite(v):
            raise InputError(f"method {raw!r}: {what} {v!r} is not a finite number")
    return values


def number_name(v: float) -> str:
    """``v`` in a method name: the shortest text that reads back as the same
    float (repr), so two different values never share a name (``{:g}`` gave
    0.1 and 0.10000001 both "0.1"); a whole number without ".0", as before."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _waypoint_count(mod: str) -> Optional[int]:
    """``wpN`` (N >= 1) or ``wpall`` as the coarse guide's waypoint count, else None."""
    if mod == "wpall":
        return ALL_WAYPOINTS
    if mod.startswith("wp") and mod[2:].isdigit() and int(mod[2:]) >= 1:
        return int(mod[2:])
    return None


def _mmp_methods(raw: str, alpha: float, decay: str, sweep: bool = False) -> List[Method]:
    """``mmp-astar[@A[:A2..]][/DECAY][/wpN|/wpall]``; ``decay`` where no DECAY
    is named; ``sweep``: ALPHA_SWEEP where no alpha is named."""
    head, *mods = raw.split("/")
    base, at, alpha_text = head.partition("@")
    if base != "mmp-astar":
        raise InputError(f"unknown method {raw!r}")
    if at:
        alphas = _sweep_values(raw, alpha_text, "alpha")
    else:
        alphas = list(ALPHA_SWEEP) if sweep else [alpha]
    if decay not in DECAYS:
        raise InputError(f"decay schedule {decay!r} is not one of {', '.join(DECAYS)}")
    wps = None
    if decay != DEFAULT_DECAY and not any(m in DECAYS or m == "normalized" for m in mods):
        mods.insert(0, decay)  # the name says which schedule ran
    named_decay = named_count = None
    for mod in mods:
        count = _waypoint_count(mod)
        if mod in DECAYS or mod == "normalized":
            # Two schedules (or two counts) used to mean "the last one": a typo
            # ran a method other than the one its name also lists.
            if named_decay is not None:
                raise InputError(f"method {raw!r}: two decay schedules ({named_decay!r}, {mod!r}); name one")
            named_decay = mod
            decay = "normalised" if mod == "normalized" else mod
        elif count is not None:
            if named_count is not None:
                raise InputError(f"method {raw!r}: two waypoint counts ({named_count!r}, {mod!r}); name one")
            named_count = mod
            wps = count
        else:
            raise InputError(
                f"method {raw!r}: {mod!r} is neither a decay schedule ({', '.join(DECAYS)}) "
                "nor a waypoint count (wpN, wpall)"
            )
    out = []
    for a in alphas:
        if not 0 < a <= 1:
            raise InputError(f"method {raw!r}: alpha {number_name(a)} is outside (0, 1]")
        plain = not at and not mods and not sweep
        name = "mmp-astar" if plain else "/".join([f"mmp-astar@{number_name(a)}", *mods])
        out.append(Method(name, "mmp-astar", a, decay=decay, guide_waypoint_count=wps))
    return out


def _corridor_methods(raw: str) -> List[Method]:
    """``corridor[:W[:W2..]][/ringN][/blockB]``: A* with heuristic weight W
    (default 1, W >= 1) in the coarse guide's corridor of N rings (default
    CORRIDOR_RING, 0..MAX_CORRIDOR_RING) of B x B blocks (default
    CORRIDOR_BLOCK, 1..MAX_CORRIDOR_BLOCK), the two modifiers in either order;
    the name carries all three, ``corridor:W/ringN/blockB``."""
    head, *mods = raw.split("/")
    base, colon, weights = head.partition(":")
    if base != CORRIDOR:  # "corridorX" is not corridor
        raise InputError(f"unknown method {raw!r} ({METHOD_NAMES})")
    values = _sweep_values(raw, weights, "the weight") if colon else [1.0]
    given: Dict[str, int] = {}
    limits = {"ring": (0, MAX_CORRIDOR_RING), "block": (1, MAX_CORRIDOR_BLOCK)}
    for mod in mods:
        word = "ring" if mod.startswith("ring") else "block" if mod.startswith("block") else None
        digits = mod[len(word) :] if word else ""
        if word is None or not (digits.isdigit() and digits.isascii()):
            raise InputError(
                f"method {raw!r}: {mod!r} is neither a ring (ringN, N in 0..{MAX_CORRIDOR_RING}) "
                f"nor a block side (blockB, B in 1..{MAX_CORRIDOR_BLOCK})"
            )
        if word in given:
            raise InputError(f"method {raw!r}: corridor takes one {word} (corridor[:W][/ringN][/blockB])")
        lo, hi = limits[word]
        value = int(digits)
        if not lo <= value <= hi:
            raise InputError(f"method {raw!r}: {word} {value} is outside {lo}..{hi}")
        given[word] = value
    ring = given.get("ring", CORRIDOR_RING)
    block = given.get("block", CORRIDOR_BLOCK)
    out = []
    for w in values:
        if not w >= 1:
            raise InputError(f"method {raw!r}: the weight must be >= 1")
        name = f"corridor:{number_name(w)}/ring{ring}/block{block}"
        out.append(Method(name, CORRIDOR, 1.0, w, ring=ring, block=block))
    return out


@dataclass(frozen=True)
class MethodNames:
    """The grammar's text with what fills in the mmp-astar names that name
    none: ``alpha`` and ``decay`` (``--alpha`` / ``--decay``; None: the
    paper's, design.md section 5.7). Each Method parsed from it carries its
    alpha and decay (``mmp-astar`` alone keeps its name at another alpha, as
    on the command line); a run records the two in run.json's settings as
    given. ``MethodNames("mmp-astar,mmp-astar/wp2", alpha=0.9)``."""

    text: str
    alpha: Optional[float] = None
    decay: Optional[str] = None

    def __post_init__(self) -> None:
        from ..guidance.plan_result import check_alpha
        from ..guidance.stage_config import checked

        checked("methods", self.text, "text")
        if self.alpha is not None:
            object.__setattr__(self, "alpha", checked("alpha", self.alpha, "number"))
        if self.decay is not None and checked("decay", self.decay, "text") not in DECAYS:
            raise InputError(f"{option('decay', self.decay)} is not one of {', '.join(DECAYS)}")
        check_alpha(self.alpha)


# What the Python API takes as methods: the grammar's text (alone or with
# its defaults, MethodNames), or names and Methods.
Methods = Union[str, MethodNames, Sequence[Union[str, Method]]]


def parse_methods(
    methods: Methods,
    *,
    alpha: Optional[float] = None,
    sweep: bool = False,
    pareto: bool = False,
    decay: Optional[str] = None,
    notes: Optional[List[str]] = None,
) -> List[Method]:
    """``--methods`` (with the ``--pareto`` preset first) as Methods, each
    setting once (``canonical_methods``; ``notes`` gets what was merged).
    ``alpha`` / ``decay``: those of mmp-astar names that name none (None:
    the defaults, design.md section 5.7; a ``MethodNames``' own replace
    them). From the Python API ``methods`` may also be a list of method
    names and ``Method`` objects; a Method must be what its name says (a
    name carries its setting in full: the rows, run.json and --resume know a
    method by its name alone)."""
    if isinstance(methods, MethodNames):
        alpha = methods.alpha if methods.alpha is not None else alpha
        decay = methods.decay if methods.decay is not None else decay
        methods = methods.text
    alpha = DEFAULT_ALPHA if alpha is None else alpha
    decay = DEFAULT_DECAY if decay is None else decay
    if isinstance(methods, str):
        text = ",".join(t for t in (PARETO_METHODS, methods) if t) if pareto else methods
        return _one_each(_parse(text, alpha, sweep, decay), notes)
    what = "the method grammar's text, or a list of method names and Method objects"
    if not isinstance(methods, (list, tuple)):
        raise InputError(f"{option('methods', methods)}: {what}, not {type(methods).__name__}")
    out = _parse(PARETO_METHODS, alpha, sweep, decay) if pareto else []
    for m in methods:
        if isinstance(m, str):
            out.extend(_parse(m, alpha, sweep, decay))
        elif isinstance(m, Method):
            try:
                named = _parse(m.name, alpha, False, decay)
            except InputError:  # a name outside the grammar names no setting
                named = []
            if named != [m]:
                said = ", ".join(f"{n!r}" for n in named) or "no method"
                raise InputError(
                    f"{option('methods')}: {m!r} is not what its name says ({m.name!r} is {said}); "
                    "give the method by its name"
                )
            out.append(m)
        else:
            raise InputError(f"{option('methods')}: {m!r}: {what}, not {type(m).__name__}")
    return _one_each(out, notes)


def _one_each(methods: List[Method], notes: Optional[List[str]]) -> List[Method]:
    if not methods:
        raise InputError(f"{option('methods')} lists no method")
    methods = canonical_methods(methods, notes)
    refuse_name_clashes(methods)
    return methods


def _parse(text: str, alpha: float, sweep: bool, decay: str) -> List[Method]:
    """The methods ``text`` (the grammar, comma-separated) names, in order."""
    methods: List[Method] = []
    for raw in [m.strip() for m in text.split(",") if m.strip()]:
        if raw == "astar":
            methods.append(Method("astar", "astar"))
        elif raw == "llm-astar":
            methods.append(Method("llm-astar", "llm-astar"))
        elif raw.startswith("llm-astar/"):
            counts = [_waypoint_count(mod) for mod in raw.split("/")[1:]]
            if len(counts) != 1 or counts[0] is None:
                raise InputError(
                    f"method {raw!r}: llm-astar takes one waypoint count (llm-astar/wpN, "
                    "llm-astar/wpall) and no decay schedule (it is alpha 1)"
                )
            methods.append(Method(raw, "llm-astar", guide_waypoint_count=counts[0]))
        elif raw.startswith("mmp-astar"):
            # --alpha-sweep sweeps every mmp-astar name that names no alpha
            # (mmp-astar/wp2 too), as --alpha is the alpha of those names.
            methods.extend(_mmp_methods(raw, alpha, decay, sweep=sweep))
        elif raw.startswith("wastar"):
            head, colon, weights = raw.partition(":")
            if head != "wastar":  # "wastarXYZ:2" is not wastar:2
                raise InputError(f"unknown method {raw!r} ({METHOD_NAMES})")
            if not colon:
                raise InputError(f"method {raw!r}: use wastar:W with a number W >= 1")
            for w in _sweep_values(raw, weights, "the weight"):
                if not w >= 1:
                    raise InputError(f"method {raw!r}: the weight must be >= 1")
                methods.append(Method(f"wastar:{number_name(w)}", "wastar", 1.0, w))
        elif raw.startswith(CORRIDOR):
            methods.extend(_corridor_methods(raw))
        elif raw in POLYLINE_METHODS:
            methods.append(Method(raw, raw))
        else:
            raise InputError(f"unknown method {raw!r} ({METHOD_NAMES})")
    return methods


def canonical_methods(methods: Sequence[Method], notes: Optional[List[str]] = None) -> List[Method]:
    """Each setting once: a method whose setting (kind, alpha, weight, decay,
    waypoint count, ring, block) an earlier one already has is left out, the first
    spelling kept (rows are per name: one setting under two names would run
    twice and show as two methods); ``notes`` gets one line per name left out."""
    kept: Dict[Method, Method] = {}
    for m in methods:
        first = kept.setdefault(replace(m, name=""), m)
        if first is not m and first.name != m.name and notes is not None:
            note = f"{m.name} is {first.name} ({describe(first)}): run once, as {first.name}"
            if note not in notes:
                notes.append(note)
    return list(kept.values())


def recorded_decay(m: Method) -> str:
    """The decay schedule a row records beside alpha: mmp-astar's, "" for the
    methods without a decaying alpha (design.md section 10.2)."""
    return m.decay if m.kind == "mmp-astar" else ""


def method_setting(m: Method) -> dict:
    """A method's setting in full, as run.json records it (``method_settings``)."""
    setting = {
        "kind": m.kind,
        "alpha": m.alpha,
        "decay": recorded_decay(m),
        "weight": m.weight,
        "guide_waypoint_count": m.guide_waypoint_count,
    }
    if m.kind == CORRIDOR:  # added for the corridor only: the other kinds' records stay as they were
        setting["ring"] = m.ring
        setting["block"] = m.block
    return setting


def describe(m: Method) -> str:
    """A method's setting in words, for notes and reports (alpha beside its decay schedule)."""
    if m.kind == "mmp-astar":
        text = f"alpha {number_name(m.alpha)}, {m.decay}"
        if m.guide_waypoint_count is not None:
            text += ", all waypoints" if m.guide_waypoint_count == ALL_WAYPOINTS else f", {m.guide_waypoint_count} wp"
        return text
    if m.kind == "wastar":
        return f"weight {number_name(m.weight)}"
    if m.kind == CORRIDOR:
        return f"weight {number_name(m.weight)}, ring {m.ring}, block {m.block}"
    if m.kind == "llm-astar":
        return "alpha 1" + ("" if m.guide_waypoint_count is None else f", {m.guide_waypoint_count} wp")
    return m.kind


def refuse_name_clashes(methods: Sequence[Method]) -> None:
    """Rows are grouped by method name in the summary: two different methods
    under one name would be merged into one line, so that is refused."""
    seen: Dict[str, Method] = {}
    for m in methods:
        other = seen.setdefault(m.name, m)
        if other != m:
            raise InputError(f"two different methods are both named {m.name!r}; drop one of them")
