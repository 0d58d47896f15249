"""The benchmark: run methods on a dataset and report the paper's metrics
(Sec. 4.2; docs/design.md section 10).

Per query, A* is the reference: ratio = method / A* x 100 for operations and
storage; relative path length = method length / A* length x 100 over queries
where both found a valid path; valid path ratio = share of queries with a
collision-free path. A run with a robot adds relative path cost (travel
costs, the same way) and each valid path's least clearance (mean and
least). Reported per group and overall as the geometric mean of per-query
ratios (the paper's text) and as the arithmetic mean of group means (the
authors' code). Failures are counted and shown, never dropped silently.
This module is the one place where those numbers are computed.

Methods: ``astar``, ``llm-astar`` (alpha 1), ``mmp-astar`` (decaying alpha;
``mmp-astar@0.5`` fixes alpha, ``mmp-astar@0.7/progress`` the decay schedule,
``mmp-astar@0.7/normalised/wp4`` also the coarse guide's waypoint count: wpN
or wpall), ``wastar:W`` (weighted A*, no model); a value list sweeps
(``wastar:1.1:1.5:2``, ``mmp-astar@0.5:0.7/progress``; ``--pareto`` is
``PARETO_METHODS``),
``llm-only`` / ``llm-vlm-only`` (the straight polyline start -> waypoints ->
goal, no search: the paper's Table 2 baselines). One LLM call and one VLM
call per query serve every method, so methods see the same waypoints.
"""

from __future__ import annotations

import math
from typing import Dict, Iterable, Optional, Sequence, Tuple

from ..errors import InputError

Point = Tuple[int, int]


# ------------------------------------------------------------------ metrics


def geometric_mean(values: Iterable[float]) -> Optional[float]:
    vals = [v for v in values]
    if not vals:
        return None
    if any(v <= 0 for v in vals):
        raise ValueError("geometric mean needs positive values")
    return math.exp(sum(math.log(v) for v in vals) / len(vals))


def arithmetic_mean(values: Iterable[float]) -> Optional[float]:
    vals = list(values)
    return sum(vals) / len(vals) if vals else None


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def per_query_ratios(rows: Sequence[dict]) -> Dict[str, Dict[Tuple[str, str], dict]]:
    """method -> (group, query) -> {ops, storage, length, valid, failed} with the
    ratios against A* on the same query (None where undefined)."""

    def key_of(r):
        return (r["group"], r.get("qid") or r["query"])

    astar = {key_of(r): r for r in rows if r["method"] == "astar"}
    # Queries of this run on each map, per method: what a guide's one-off map
    # build is shared by in this run (ops_all).
    per_map: Dict[tuple, int] = {}
    for r in rows:
        m = (r["method"], r.get("map") or key_of(r))
        per_map[m] = per_map.get(m, 0) + 1
    out: Dict[str, Dict[Tuple[str, str], dict]] = {}
    for r in rows:
        key = key_of(r)
        base = astar.get(key)
        entry = {
            "valid": bool(r["valid"]),
            "failed": not r["valid"],
            "fell_back": bool(split_fallbacks(r.get("fallbacks"))),
            "ops": None,
            "ops_total": None,
            "ops_all": None,
            "build": None,
            "storage": None,
            "length": None,
            "search_ms": r["search_ms"],
            "model_ms": r["model_ms"],
            "guide_ms": r.get("guide_ms"),
        }
        if base is not None:
            if _is_num(r["operations"]) and base["operations"]:
                entry["ops"] = 100.0 * r["operations"] / base["operations"]
                entry["ops_total"] = 100.0 * (r["operations"] + r["guide_operations"]) / base["operations"]
                # The map's one-off guide build, against one A* search on it (paid once per map).
                build = r.get("guide_build_operations") or 0
                entry["build"] = 100.0 * build / base["operations"]
                # Everything this run spent on the query: the build shared by its queries on the map.
                shared = build / per_map[(r["method"], r.get("map") or key)]
                entry["ops_all"] = 100.0 * (r["operations"] + r["guide_operations"] + shared) / base["operations"]
            if _is_num(r["storage"]) and base["storage"]:
                entry["storage"] = 100.0 * r["storage"] / base["storage"]
            if r["valid"] and base["valid"] and _is_num(r["length"]) and base["length"]:
                entry["length"] = 100.0 * r["length"] / base["length"]
            elif r["valid"] and base["valid"] and base["length"] == 0 and r["length"] == 0:
                entry["length"] = 100.0
        if "cost" in r:  # a run with a robot: the path's travel cost against A*'s, its least clearance
            entry["cost"] = None
            b = base or {}
            both = bool(b) and r["valid"] and b["valid"] and _is_num(r["cost"]) and _is_num(b.get("cost"))
            if both and b["cost"]:
                entry["cost"] = 100.0 * r["cost"] / b["cost"]
            elif both and b["cost"] == 0 and r["cost"] == 0:
                entry["cost"] = 100.0
            entry["clearance"] = r.get("clearance") if r["valid"] and _is_num(r.get("clearance")) else None
        out.setdefault(r["method"], {})[key] = entry
    return out


def summarize(rows: Sequence[dict]) -> dict:
    """{method: {group: stats, "overall": stats}} with both kinds of means."""
    ratios = per_query_ratios(rows)
    groups = list(dict.fromkeys(r["group"] for r in rows))
    summary: dict = {}
    for method, per_query in ratios.items():
        by_group: dict = {}
        for g in groups:
            entries = [e for (gg, _), e in per_query.items() if gg == g]
            if entries:
                by_group[g] = _stats(entries)
        overall = _stats(list(per_query.values()))
        # The authors' code: arithmetic mean over groups of arithmetic group means.
        for metric in ("ops", "storage", "length"):
            means = [s[f"{metric}_mean"] for s in by_group.values() if s[f"{metric}_mean"] is not None]
            overall[f"{metric}_mean_of_groups"] = arithmetic_mean(means)
        # The method's setting as its rows record it, alpha beside its decay schedule
        # ("" for a method without a decaying alpha; None where its rows disagree).
        for key in ("alpha", "decay"):
            values = {r.get(key) for r in rows if r["method"] == method}
            overall[key] = values.pop() if len(values) == 1 else None
        by_group["overall"] = overall
        summary[method] = by_group
    return summary


def _stats(entries: Sequence[dict]) -> dict:
    out = {
        "queries": len(entries),
        "failures": sum(e["failed"] for e in entries),
        # Queries on which the failure policy stepped in (plain A*, all LLM waypoints kept, the full map).
        "fallbacks": sum(e.get("fell_back", False) for e in entries),
        "valid_ratio": 100.0 * sum(e["valid"] for e in entries) / len(entries),
    }
    for metric in ("ops", "ops_total", "ops_all", "storage", "length", "build"):
        vals = [e[metric] for e in entries if e.get(metric) is not None]
        out[f"{metric}_geo"] = geometric_mean(vals) if vals and all(v > 0 for v in vals) else None
        out[f"{metric}_mean"] = arithmetic_mean(vals)
        out[f"{metric}_n"] = len(vals)
    if any("cost" in e for e in entries):  # a run with a robot (bench.robot)
        costs = [e["cost"] for e in entries if e.get("cost") is not None]
        out["cost_geo"] = geometric_mean(costs) if costs and all(v > 0 for v in costs) else None
        out["cost_mean"] = arithmetic_mean(costs)
        out["cost_n"] = len(costs)
        # Least clearance of the valid paths: their mean, the least of them, how many.
        clear = [e["clearance"] for e in entries if e.get("clearance") is not None]
        out["clearance_mean"] = arithmetic_mean(clear)
        out["clearance_min"] = min(clear) if clear else None
        out["clearance_n"] = len(clear)
    out["search_ms"] = arithmetic_mean(e["search_ms"] for e in entries)
    out["model_ms"] = arithmetic_mean(e["model_ms"] for e in entries)
    # Rows of earlier runs lack guide_ms: the mean of the rows that hold it (None: none).
    out["guide_ms"] = arithmetic_mean(e["guide_ms"] for e in entries if e.get("guide_ms") is not None)
    return out


def pct(v: Optional[float]) -> str:
    """A ratio as every report shows it (report.md, report.html): one decimal, or n/a."""
    return "n/a" if v is None else f"{v:.1f}"


# ------------------------------------------------------------------ model calls


# ------------------------------------------------------------------ prices


MODEL_STAGES = ("llm", "vlm")


# The dearest price taken, USD per million tokens: a hundred times the dearest
# model's list price, so a typo (1e308) is refused instead of costing "inf USD".
MAX_PRICE = 100_000.0


def check_price(value, what: str) -> float:
    """A price in USD per million tokens: a number within 0..MAX_PRICE
    (``what`` names it in the one-line error: a flag, or the config file's
    key); -0 is 0 (it would print as "-0")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= MAX_PRICE:  # NaN too
        raise InputError(f"{what} {value!r}: a price is a number within 0..{MAX_PRICE:g} (USD per million tokens)")
    return float(value) + 0.0


def check_prices(prices: Optional[dict]) -> Dict[str, Tuple[float, float]]:
    """``{stage: (price_in, price_out)}`` checked: stages llm / vlm, prices per
    ``check_price``. None or {}: no price is known."""
    out: Dict[str, Tuple[float, float]] = {}
    for stage, pair in (prices or {}).items():
        if stage not in MODEL_STAGES:
            raise InputError(f"prices: unknown stage {stage!r} (known: {', '.join(MODEL_STAGES)})")
        if isinstance(pair, dict):  # run.json's form
            pair = (pair.get("price_in"), pair.get("price_out"))
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise InputError(f"prices: {stage} needs (price_in, price_out), got {pair!r}")
        out[stage] = (
            check_price(pair[0], f"prices: {stage} price_in"),
            check_price(pair[1], f"prices: {stage} price_out"),
        )
    return out


def prices_json(prices: Dict[str, Tuple[float, float]]) -> dict:
    """The prices as run.json keeps them (``check_prices`` reads them back)."""
    return {stage: {"price_in": p_in, "price_out": p_out} for stage, (p_in, p_out) in prices.items()}


def cost_usd(tokens_in: float, tokens_out: float, price: Optional[Tuple[float, float]]) -> Optional[float]:
    """What the tokens cost at ``price`` (USD per million in, out); None without a price."""
    if price is None:
        return None
    return (tokens_in * price[0] + tokens_out * price[1]) / 1e6


def _add_costs(stages: Dict[str, dict], prices: Dict[str, Tuple[float, float]]) -> Optional[float]:
    """Each stage's price, cost (of the calls made: a cache hit costs none)
    and per-query means; the run's total, or None when a stage that used
    tokens has no price."""
    total: Optional[float] = 0.0
    for stage, acc in stages.items():
        price = prices.get(stage)
        n = acc["queries"]
        acc["price_in"], acc["price_out"] = price if price is not None else (None, None)
        acc["cost_usd"] = cost_usd(acc["tokens_in"], acc["tokens_out"], price)
        acc["tokens_in_per_query"] = acc["tokens_in"] / n if n else None
        acc["tokens_out_per_query"] = acc["tokens_out"] / n if n else None
        acc["cost_per_query_usd"] = acc["cost_usd"] / n if n and acc["cost_usd"] is not None else None
        if acc["cost_usd"] is None:
            if acc["tokens_in"] or acc["tokens_out"]:
                total = None
        elif total is not None:
            total += acc["cost_usd"]
    return total


# How each fallback of the failure policy begins (guidance.planner). A row
# joins its fallbacks with "; ", and a fallback's own text (a refused reply's
# error naming several lists) may hold "; " too: a piece that begins with none
# of these continues the fallback before it.
FALLBACK_HEADS = ("llm failed", "no usable LLM waypoints", "vlm failed", "vlm kept no waypoint", "corridor cut")


def split_fallbacks(text) -> list:
    """The fallbacks of a row's ``fallbacks`` text, each whole."""
    out: list = []
    for piece in str(text or "").split("; "):
        if out and not piece.startswith(FALLBACK_HEADS):
            out[-1] += "; " + piece
        elif piece:
            out.append(piece)
    return out


def fallback_reason(fallback: str) -> str:
    """What a fallback is counted under: its head, before the details and the arrow."""
    return fallback.split(" (")[0].split(" ->")[0]


def model_calls(rows: Sequence[dict], prices: Optional[dict] = None, models: Optional[dict] = None) -> dict:
    """The Model calls account of a run, from its rows (bench/query.call_fields).

    ``stages``: per model stage (one call per query; offline stages make none)
    the model, queries, answered, cached, failed and failed by kind, tokens in
    and out, and the first error; with ``prices`` (``check_prices``) known or
    not, each stage's price, cost and per-query means (``cost_usd`` None: no
    price set). ``cost_usd``: the whole run's, None when a stage that used
    tokens has no price. ``fallbacks``: per method, queries that fell back,
    by reason, each query counted once per reason (so no count exceeds the
    method's queries), and ``fallback_queries``: per method, queries that fell
    back at all. ``replay_misses``: queries a replay run could not answer.
    ``models``: run.json's record of the stages (bench.served); each stage's
    ``served_models`` counts the model ids its replies named, and ``models``
    holds the record with those counts.
    """
    from .served import served_counts, with_served

    stages: Dict[str, dict] = {}
    seen: Dict[str, set] = {"llm": set(), "vlm": set()}
    fallbacks: Dict[str, Dict[str, int]] = {}
    fell_back: Dict[str, int] = {}
    for r in rows:
        for stage in ("llm", "vlm"):
            call = r.get(f"{stage}_call") or ""
            if not call or r["qid"] in seen[stage]:
                continue
            seen[stage].add(r["qid"])
            acc = stages.setdefault(
                stage,
                {
                    "queries": 0,
                    "answered": 0,
                    "cached": 0,
                    "failed": 0,
                    "failed_by": {},
                    "tokens_in": 0,
                    "tokens_out": 0,
                    "first_error": None,
                },
            )
            acc["queries"] += 1
            if call != "cached":  # tokens of calls made (and paid) in this run; a cache hit costs none
                acc["tokens_in"] += r.get(f"{stage}_tokens_in") or 0
                acc["tokens_out"] += r.get(f"{stage}_tokens_out") or 0
            if call.startswith("failed"):
                kind = call.partition(": ")[2] or "failed"
                acc["failed"] += 1
                acc["failed_by"][kind] = acc["failed_by"].get(kind, 0) + 1
                if acc["first_error"] is None:
                    acc["first_error"] = next(
                        (f for f in split_fallbacks(r.get("fallbacks")) if f.startswith(f"{stage} failed")), call
                    )
            else:
                acc[call] = acc.get(call, 0) + 1
        reasons = []
        for f in split_fallbacks(r.get("fallbacks")):
            reason = fallback_reason(f)
            call = r.get("llm_call" if reason.startswith("llm") else "vlm_call") or ""
            if reason.endswith("failed") and call.startswith("failed: "):
                reason += f" ({call[len('failed: ') :]})"
            reasons.append(reason)
        if reasons:
            fell_back[r["method"]] = fell_back.get(r["method"], 0) + 1
        by = fallbacks.setdefault(r["method"], {}) if reasons else {}
        for reason in dict.fromkeys(reasons):  # a row is one query: once per reason
            by[reason] = by.get(reason, 0) + 1
    for stage, by in served_counts(rows).items():
        if stage in stages:
            stages[stage]["served_models"] = dict(sorted(by.items()))
    for acc in stages.values():
        acc.setdefault("served_models", {})
    misses = sum(1 for r in rows if r.get("error") and r.get("reason") == "replay cache miss")
    total = _add_costs(stages, check_prices(prices))
    return {
        "stages": stages,
        "fallbacks": fallbacks,
        "fallback_queries": fell_back,
        "replay_misses": misses,
        "cost_usd": total,
        "models": with_served(models, rows),
    }


def model_failure(calls: dict, threshold: float) -> Optional[str]:
    """One line naming the first model stage that failed on more than
    ``threshold`` of its queries (its share and first error), else None."""
    for stage, acc in calls["stages"].items():
        if acc["queries"] and acc["failed"] / acc["queries"] > threshold:
            share = 100.0 * acc["failed"] / acc["queries"]
            return (
                f"the {stage} stage failed on {acc['failed']} of {acc['queries']} queries ({share:.1f} %, over "
                f"--max-failed-calls {threshold:g}); first: {acc['first_error']}"
            )
    return None
