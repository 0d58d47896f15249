"""What a run's rows become: report.md, results.csv, summary.json (strict
JSON), the plots and report.html, all from the rows of the one results stream.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from ..search import DECAYS
from .metrics import model_calls, summarize
from .metrics import pct as _pct

CSV_COLUMNS = [
    "qid",
    "group",
    "query",
    "map",
    "method",
    "alpha",
    "decay",
    "compat",
    "mode",
    "found",
    "valid",
    "length",
    "operations",
    "storage",
    "expansions",
    "guide_operations",
    "guide_build_operations",
    "rekeys",
    "corridor_fallback",
    "waypoints",
    "search_ms",
    "model_ms",
    "guide_ms",
    "fallbacks",
    "llm_call",
    "vlm_call",
    "llm_tokens_in",
    "llm_tokens_out",
    "vlm_tokens_in",
    "vlm_tokens_out",
    "llm_served_model",
    "vlm_served_model",
    "reference_length",
    "reference_check",
    "error",
    "reason",
]


# ------------------------------------------------------------------ report


# A guided method that fell back on more than this share of its queries is
# flagged under the Overall table: its figures are then mostly plain A*'s.
FALLBACK_FLAG_SHARE = 0.5


def fallback_flags(summary: dict) -> List[str]:
    """One line per method that fell back on more than half its queries."""
    out = []
    for m, by in summary.items():
        s = by["overall"]
        n, q = s.get("fallbacks") or 0, s["queries"]
        if q and n / q > FALLBACK_FLAG_SHARE:
            out.append(
                f"{m} fell back on {n} of its {q} queries ({100.0 * n / q:.1f} %): its figures are mostly "
                "the fallback's (plain A* when the LLM stage gave nothing), not the guidance's"
            )
    return out


def report_markdown(
    summary: dict, *, title: str, command: str, machine: str, compat: str = "off", models: Sequence[str] = ()
) -> str:
    """report.md's header, Overall table and per-group tables. ``models``:
    the header's lines on each stage (``served.header_lines``)."""
    methods = list(summary)
    groups = [g for g in next(iter(summary.values())) if g != "overall"] if summary else []
    stages = [line for m in models for line in (m, "")]
    lines = [
        f"# {title}",
        "",
        f"Command: `{command}`",
        "",
        *stages,
        f"Machine: {machine}",
        "",
        f"Compat mode: {compat} (docs/design.md section 5; off = our one cell model)",
        "",
        "Ratios are method / A* x 100 per query (lower is better for operations and storage); "
        "`geo` is the geometric mean of per-query ratios (the paper's text), `mean of groups` the "
        "arithmetic mean of group means (the authors' code). `ops + guide` adds the per-query search work "
        "of offline guide providers (`coarse`); `guide build per map` is the one-off work of building "
        "the guide's map abstraction (reused by every query on that map), as % of one A* search on "
        "the map (column `guide_build_operations` of results.csv); `all work` adds to ops + guide that build "
        "shared by this run's queries on the map (what this run really spent per query). "
        "Relative path length counts queries where both A* and "
        "the method found a valid path. Polyline baselines do no search: their operation and "
        "storage ratios are n/a.",
        "",
        "## Overall",
        "",
        "| method | operation ratio (geo) | ops + guide (geo) | guide build per map (mean) | all work (geo) "
        "| storage ratio (geo) | relative path length (geo) "
        "| valid path ratio | failures | fallbacks | operation ratio (mean of groups) "
        "| storage ratio (mean of groups) | search ms | model ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        s = summary[m]["overall"]
        build = s.get("build_mean")
        lines.append(
            f"| {m} | {_pct(s['ops_geo'])} | {_pct(s['ops_total_geo'])} | "
            f"{'-' if not build else _pct(build)} | {_pct(s.get('ops_all_geo'))} | {_pct(s['storage_geo'])} | "
            f"{_pct(s['length_geo'])} | {s['valid_ratio']:.1f} | {s['failures']}/{s['queries']} | "
            f"{s.get('fallbacks', 0)}/{s['queries']} | "
            f"{_pct(s['ops_mean_of_groups'])} | {_pct(s['storage_mean_of_groups'])} | "
            f"{s['search_ms']:.2f} | {s['model_ms']:.1f} |"
        )
    lines += [
        "",
        "`fallbacks`: queries on which the failure policy stepped in (reasons under Model calls or Fallbacks).",
    ]
    lines += [line for flag in fallback_flags(summary) for line in ("", f"**Flag: {flag}.**")]
    lines += [
        "",
        "## Method settings",
        "",
        "alpha and its decay schedule as the rows ran them (design.md section 5.7: `mmp-astar` "
        "alone is the paper's setting unless `--alpha` / `--decay` say otherwise).",
        "",
        "| method | alpha | decay schedule |",
        "|---|---|---|",
    ]
    for m in methods:
        s = summary[m]["overall"]
        alpha = s.get("alpha")
        shown = "mixed" if alpha is None else f"{alpha:g}"
        decay = s.get("decay")
        lines.append(f"| {m} | {shown} | {'mixed' if decay is None else decay or '-'} |")
    for metric, label in (
        ("ops_geo", "Operation ratio (geo)"),
        ("storage_geo", "Storage ratio (geo)"),
        ("length_geo", "Relative path length (geo)"),
        ("valid_ratio", "Valid path ratio"),
    ):
        lines += [
            "",
            f"## {label} by group",
            "",
            "| method | " + " | ".join(groups) + " |",
            "|---|" + "---|" * len(groups),
        ]
        for m in methods:
            cells = [_pct(summary[m][g][metric]) if g in summary[m] else "n/a" for g in groups]
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    from .pareto import markdown as pareto_markdown

    lines += ["", pareto_markdown(summary).rstrip("\n")]
    return "\n".join(lines) + "\n"


def write_csv(rows: Sequence[dict], path: Path) -> None:
    import io

    from ..files import atomic_write_text

    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow(
            {
                k: (f"{v:.6f}" if isinstance(v, float) else ("" if v is None else v))
                for k, v in r.items()
                if k in CSV_COLUMNS
            }
        )
    atomic_write_text(path, buf.getvalue())


def write_plots(summary: dict, out: Path) -> List[str]:
    """Operation/storage ratio by group and the alpha sweep (bench/plots.py)."""
    from .plots import pyplot, save_figure

    plt = pyplot()
    written = []
    groups = [g for g in next(iter(summary.values())) if g != "overall"]
    for metric, fname in (("ops_geo", "operation_ratio_by_group.png"), ("storage_geo", "storage_ratio_by_group.png")):
        fig, ax = plt.subplots(figsize=(7, 4))
        for m, by in summary.items():
            ys = [by[g][metric] if g in by and by[g][metric] is not None else float("nan") for g in groups]
            ax.plot(groups, ys, marker="o", label=m)
        ax.axhline(100, color="gray", lw=0.8)
        ax.set_ylabel(metric.replace("_geo", " ratio (%) vs A*"))
        ax.legend(fontsize=7)
        fig.tight_layout()
        save_figure(fig, out / fname)
        plt.close(fig)
        written.append(fname)
    # The sweep is the mmp-astar@A rows of one schedule (mmp-astar@A/SCHEDULE under a
    # --decay other than the default); mmp-astar@A/wp2 and the like are other series.
    series: Dict[str, list] = {}
    for m, by in summary.items():
        head, _, schedule = m.partition("/")
        if head.startswith("mmp-astar@") and ":" not in head and (not schedule or schedule in DECAYS):
            series.setdefault(schedule, []).append((float(head.split("@")[1]), by["overall"]))
    sweep = sorted(next(iter(series.values()), []))
    if sweep:
        fig, ax = plt.subplots(figsize=(7, 4))
        xs = [a for a, _ in sweep]
        ax.bar(xs, [s["ops_geo"] or 0 for _, s in sweep], width=0.06, label="operation ratio")
        ax2 = ax.twinx()
        ax2.plot(
            xs,
            [s["length_geo"] or float("nan") for _, s in sweep],
            color="C1",
            marker="o",
            label="relative path length",
        )
        ax.set_xlabel("alpha")
        ax.set_ylabel("operation ratio (%)")
        ax2.set_ylabel("relative path length (%)")
        fig.tight_layout()
        save_figure(fig, out / "alpha_sweep.png")
        plt.close(fig)
        written.append("alpha_sweep.png")
    return written


def machine_note() -> str:
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}"


def skipped_markdown(error_rows: Sequence[dict], total: int, limit: int = 50) -> str:
    """The report's section on queries that gave no result: a count per reason, then each one."""
    if not error_rows:
        return ""
    counts: Dict[str, int] = {}
    for r in error_rows:
        counts[r["reason"]] = counts.get(r["reason"], 0) + 1
    lines = [
        "",
        "## Skipped queries",
        "",
        f"{len(error_rows)} of {total} queries gave no result and are left out of every table above.",
        "",
        "| reason | queries |",
        "|---|---|",
    ]
    lines += [f"| {reason} | {n} |" for reason, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]
    lines += ["", "| query | reason | error |", "|---|---|---|"]
    for r in error_rows[:limit]:
        lines.append(f"| {r['qid']} | {r['reason']} | {str(r['error']).replace('|', '/')} |")
    if len(error_rows) > limit:
        lines.append(f"| ... | | {len(error_rows) - limit} more in results.jsonl |")
    return "\n".join(lines) + "\n"


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v) -> str:
    return f"{v:.6f}" if _is_number(v) else "-"


def reference_markdown(rows: Sequence[dict], limit: int = 50) -> str:
    """report.md's section on a .scen's optimal lengths: how many A* rows were
    compared with them, then every mismatch (empty when none was compared)."""
    from ..maps import REFERENCE_TOLERANCE

    checked = [r for r in rows if r.get("reference_check") in ("match", "mismatch")]
    if not checked:
        return ""
    bad = [r for r in checked if r["reference_check"] == "mismatch"]
    lines = [
        "",
        "## Reference lengths",
        "",
        f"{len(checked)} A* rows compared with the scenario's optimal length (tolerance {REFERENCE_TOLERANCE:g}; "
        f"no-corner-cut, steps 1 and sqrt 2): {len(bad)} mismatch{'es' if len(bad) != 1 else ''}.",
    ]
    if bad:
        lines += ["", "| query | reference length | A* length | difference |", "|---|---|---|---|"]
        for r in bad[:limit]:
            length, ref = r.get("length"), r.get("reference_length")
            if isinstance(length, (int, float)) and isinstance(ref, (int, float)):  # check_row: never a bool
                diff = f"{length - ref:+.6f}"
            else:
                diff = "no path" if not r.get("found") else "-"
            lines.append(f"| {r['qid']} | {_number(ref)} | {_number(length)} | {diff} |")
        if len(bad) > limit:
            lines.append(f"| ... | | | {len(bad) - limit} more in results.jsonl |")
    return "\n".join(lines) + "\n"


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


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


def write_outputs(
    rows: List[dict],
    out: Path,
    *,
    title: str,
    command: str,
    note: str = "",
    samples: Sequence[dict] = (),
    prices: Optional[dict] = None,
    models: Optional[dict] = None,
) -> dict:
    """report.md, results.csv, summary.json, the plots and report.html, all from the rows of
    the results stream (``error`` rows are the skipped queries); ``samples``:
    the lines of OUT/samples.jsonl (the failed calls' replies); ``prices``:
    per model stage (``metrics.check_prices``), for the Cost section;
    ``models``: run.json's record of the stages (``bench.served``), for the
    header and the Model calls account."""
    from ..files import atomic_write_text
    from .served import header_lines

    results = [r for r in rows if not r.get("error")]
    errors = [r for r in rows if r.get("error")]
    summary = summarize(results) if results else {}
    write_csv(rows, out / "results.csv")
    calls = model_calls(rows, prices, models=models if isinstance(models, dict) else None)
    # Strict JSON: a value no row can make finite is null, never a bare NaN. The
    # model calls account sits beside the methods under its own key.
    doc = {**summary, "model_calls": calls} if calls["stages"] or calls["replay_misses"] else summary
    atomic_write_text(out / "summary.json", json.dumps(_finite(doc), indent=1, sort_keys=True, allow_nan=False))
    queries = len({r["qid"] for r in rows}) if rows and "qid" in rows[0] else len(rows)
    compat = ", ".join(sorted({r.get("compat") or "off" for r in results})) or "off"
    md = report_markdown(
        summary,
        title=title,
        command=command,
        machine=machine_note(),
        compat=compat,
        models=header_lines(calls["models"]),
    )
    if note:
        md = md.replace("\n\nMachine:", f"\n\n{note}\n\nMachine:", 1)
    report = (
        md
        + reference_markdown(results)
        + model_calls_markdown(calls, failed_calls_markdown(results, samples))
        + cost_markdown(calls)
        + skipped_markdown(errors, queries)
    )
    atomic_write_text(out / "report.md", report)
    plots = []
    if summary:
        from .pareto import write_plots as pareto_plots

        plots = write_plots(summary, out) + pareto_plots(summary, out)
    from .report_html import write_html

    # The same report, the plots and a look inside the queries, in one page (report_html.py).
    write_html(out, report, rows, samples=samples, plots=plots)
    return {"summary": summary, "plots": plots, "model_calls": calls}


# ------------------------------------------------------------------ robustness (Proposition 3)


def robustness_markdown(table: Sequence[dict], *, command: str, machine: str) -> str:
    lines = [
        "# Robustness to waypoint errors (Proposition 3)",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {machine}",
        "",
        "Oracle waypoints are the corners of a taut optimal path, each corrupted with probability "
        "`rate` (see `python/mmp_astar/oracles.py`). Ratios vs A* x 100, geometric means over queries.",
        "",
        "| error | rate | method | operation ratio | storage ratio | relative path length | valid |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in table:
        if t["method"] == "astar":
            continue
        lines.append(
            f"| {t['kind']} | {t['rate']:g} | {t['method']} | {_pct(t['ops_geo'])} | "
            f"{_pct(t['storage_geo'])} | {_pct(t['length_geo'])} | {t['valid_ratio']:.1f} |"
        )
    return "\n".join(lines) + "\n"
