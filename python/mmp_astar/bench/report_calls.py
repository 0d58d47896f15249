"""report.md's sections on the model calls (docs/design.md section 10): the
account per stage, the first failed calls with their replies, the fallbacks
per method, the cost; and the console's hint on a raw chat-template marker.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

FAILED_CALLS_LISTED = 10


def failed_calls_markdown(rows: Sequence[dict], samples: Sequence[dict], limit: int = FAILED_CALLS_LISTED) -> str:
    """The first ``limit`` failed model calls (in the rows' order): query,
    stage, failure and an excerpt of the raw reply, joined to the row by qid
    from OUT/samples.jsonl (empty when no call failed)."""
    from .samples import samples_by_qid

    by_qid = samples_by_qid(samples)
    failed: List[Tuple[str, str, str]] = []
    seen = set()
    for r in rows:
        for stage in ("llm", "vlm"):
            outcome = r.get(f"{stage}_call") or ""
            if outcome.startswith("failed") and (r["qid"], stage) not in seen:
                seen.add((r["qid"], stage))
                failed.append((r["qid"], stage, outcome))
    if not failed:
        return ""
    lines = [
        "",
        f"First {min(limit, len(failed))} of {len(failed)} failed calls (the reply is in samples.jsonl):",
        "",
        "| query | stage | outcome | reply |",
        "|---|---|---|---|",
    ]
    for qid, stage, outcome in failed[:limit]:
        line = next((s for s in by_qid.get(qid, []) if s.get("stage") == stage), None)
        if line is None:
            reply = "(no sample)"
        elif not line.get("reply"):
            reply = "(no reply)"
        else:
            reply = _cell(line["reply"], 120)
        lines.append(f"| {_cell(qid, 80)} | {stage} | {_cell(outcome, 60)} | {reply} |")
    return "\n".join(lines) + "\n"


def _cell(text: str, limit: int) -> str:
    """One table cell: one line, at most ``limit`` characters, no bar."""
    one = " ".join(str(text).split()).replace("|", "\\|").replace("`", "'")
    return one if len(one) <= limit else one[: limit - 3] + "..."


def model_calls_markdown(calls: dict, failed: str = "") -> str:
    """report.md's Model calls section: one row per model stage, the failed
    calls (``failed_calls_markdown``), then the fallbacks per method (empty
    when no stage called a model: then the fallbacks alone, under their own
    heading, as a corridor search cut short falls back without a model)."""
    if not calls["stages"] and not calls["replay_misses"]:
        return _fallbacks_markdown(calls, ["", "## Fallbacks"]) if calls["fallbacks"] else ""
    lines = [
        "",
        "## Model calls",
        "",
        "One call per query and model stage (offline stages make none).",
        "",
        "| stage | queries | answered | cached | failed | failed by kind | tokens in | tokens out |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for stage, a in calls["stages"].items():
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(a["failed_by"].items())) or "-"
        lines.append(
            f"| {stage} | {a['queries']} | {a['answered']} | {a['cached']} | {a['failed']} | {kinds} | "
            f"{a['tokens_in']} | {a['tokens_out']} |"
        )
    lines += [f"\n{hint}" for hint in template_hints(calls)]
    if failed:
        lines.append(failed.rstrip("\n"))
    if calls["replay_misses"]:
        lines += ["", f"{calls['replay_misses']} queries stopped at a reply the replay cache does not hold."]
    return _fallbacks_markdown(calls, lines)


def _fallbacks_markdown(calls: dict, lines: List[str]) -> str:
    """``lines`` and the fallbacks per method (queries, and by reason), if any."""
    if calls["fallbacks"]:
        lines += ["", "| method | fell back | why |", "|---|---|---|"]
        queries = calls.get("fallback_queries") or {}
        for method, by in calls["fallbacks"].items():
            why = "; ".join(f"{k} {n}" for k, n in sorted(by.items(), key=lambda kv: (-kv[1], kv[0])))
            lines.append(f"| {method} | {queries.get(method, max(by.values(), default=0))} | {why} |")
    return "\n".join(lines) + "\n"


def template_hints(calls: dict) -> List[str]:
    """A line per model stage whose replies began with a raw chat-template
    marker: the likely cause is the server's chat template (the console and
    report.md say the same)."""
    from ..guidance.replies import TEMPLATE_ECHO

    out = []
    for stage, a in calls.get("stages", {}).items():
        n = a["failed_by"].get(TEMPLATE_ECHO, 0)
        if n:
            out.append(
                f"{n} {stage} replies began with a raw chat-template marker ([/INST], <start_of_turn>, "
                "<|im_start|>, ...): the server likely applies no chat template, or the wrong one, to this "
                "model; set it (e.g. llama-cpp-python's --chat_format, llama-server's --jinja or --chat-template)"
            )
    return out


def _usd(v: Optional[float]) -> str:
    return "no price set" if v is None else f"{v:.6f}"


def cost_markdown(calls: dict) -> str:
    """report.md's Cost section: per model stage the tokens of the calls made
    (a cache hit costs none), per query too, and their cost at the prices
    given (``metrics.model_calls``; "no price set" where none is known)."""
    if not calls["stages"]:
        return ""
    lines = [
        "",
        "## Cost",
        "",
        "Tokens as the endpoints reported them, of the calls made in this run (cache hits cost none); "
        "prices in USD per million tokens (`--llm-price` / `--vlm-price`, or `price_in` / `price_out` of "
        "`[providers.NAME]` in the config file).",
        "",
        "| stage | queries | tokens in | tokens out | tokens in per query | tokens out per query "
        "| price in | price out | cost USD | cost per query USD |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for stage, a in calls["stages"].items():
        per_in, per_out = a.get("tokens_in_per_query"), a.get("tokens_out_per_query")
        price_in, price_out = a.get("price_in"), a.get("price_out")
        lines.append(
            f"| {stage} | {a['queries']} | {a['tokens_in']} | {a['tokens_out']} | "
            f"{'-' if per_in is None else f'{per_in:.1f}'} | {'-' if per_out is None else f'{per_out:.1f}'} | "
            f"{'-' if price_in is None else f'{price_in:g}'} | {'-' if price_out is None else f'{price_out:g}'} | "
            f"{_usd(a.get('cost_usd'))} | {_usd(a.get('cost_per_query_usd'))} |"
        )
    total = calls.get("cost_usd")
    lines += ["", f"Total cost: {_usd(total)}{'' if total is None else ' USD'}."]
    return "\n".join(lines) + "\n"
