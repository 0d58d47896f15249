"""What a run's rows become: report.md, results.csv, summary.json (strict
JSON), the plots and report.html, all from the rows of the one results stream.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from ..errors import InputError
from ..search import DECAYS
from .metrics import model_calls, summarize
from .metrics import pct as _pct
from .report_calls import cost_markdown, failed_calls_markdown, model_calls_markdown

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


def robot_line(robot: Optional[dict]) -> str:
    """report.md's line on the run's robot (run.json's settings ``robot``); "" without one."""
    if not isinstance(robot, dict):
        return ""
    return (
        f"Robot: radius {robot.get('robot_radius'):g}, inflation radius {robot.get('inflation_radius'):g}, "
        f"cost scaling factor {robot.get('cost_scaling_factor'):g}, cost travel multiplier "
        f"{robot.get('cost_travel_multiplier'):g} (cells, metres on maps with a world frame; every map inflated "
        "as Nav2 does, docs/design.md section 14). `path cost` is the path's travel cost against A*'s (x 100, "
        "geo); `least clearance` the least distance of a path cell to an obstacle, the mean over the valid "
        "paths and the least of them."
    )


def _robot_cells(s: dict) -> str:
    """The Overall table's robot columns of one method's stats."""
    mean, least = s.get("clearance_mean"), s.get("clearance_min")
    clearance = "n/a" if mean is None else f"{mean:.2f} / {least:.2f}"
    return f" {_pct(s.get('cost_geo'))} | {clearance} |"


def report_markdown(
    summary: dict,
    *,
    title: str,
    command: str,
    machine: str,
    compat: str = "off",
    models: Sequence[str] = (),
    version: Optional[str] = None,
    robot: Optional[dict] = None,
) -> str:
    """report.md's header, Overall table and per-group tables. ``models``:
    the header's lines on each stage (``served.header_lines``); ``version``:
    the package version that ran (run.json's ``package_version``; None, no
    line: a run file from before it was recorded); ``robot``: the run's
    robot (run.json's settings), which adds its header line and the Overall
    table's path cost and least clearance columns."""
    methods = list(summary)
    groups = [g for g in next(iter(summary.values())) if g != "overall"] if summary else []
    stages = [line for m in models for line in (m, "")]
    costed = isinstance(robot, dict) or any("cost_geo" in by["overall"] for by in summary.values())
    robot_text = robot_line(robot)
    lines = [
        f"# {title}",
        "",
        f"Command: `{command}`",
        "",
        *stages,
        *([f"Package: mmp-astar {version}", ""] if version else []),
        f"Machine: {machine}",
        "",
        f"Compat mode: {compat} (docs/design.md section 5; off = our one cell model)",
        "",
        *([robot_text, ""] if robot_text else []),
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
        + ("| path cost (geo) | least clearance (mean / least) " if costed else "")
        + "| valid path ratio | failures | fallbacks | operation ratio (mean of groups) "
        "| storage ratio (mean of groups) | search ms | model ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if costed else ""),
    ]
    for m in methods:
        s = summary[m]["overall"]
        build = s.get("build_mean")
        lines.append(
            f"| {m} | {_pct(s['ops_geo'])} | {_pct(s['ops_total_geo'])} | "
            f"{'-' if not build else _pct(build)} | {_pct(s.get('ops_all_geo'))} | {_pct(s['storage_geo'])} | "
            f"{_pct(s['length_geo'])} |{_robot_cells(s) if costed else ''} {s['valid_ratio']:.1f} | "
            f"{s['failures']}/{s['queries']} | "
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


# A run with a robot: beside length (bench.query.robot_fields).
ROBOT_COLUMNS = ["cost", "clearance"]


def csv_columns(rows: Sequence[dict]) -> List[str]:
    """CSV_COLUMNS, and ROBOT_COLUMNS after length when a row has them."""
    if not any("cost" in r for r in rows):
        return CSV_COLUMNS
    at = CSV_COLUMNS.index("length") + 1
    return CSV_COLUMNS[:at] + ROBOT_COLUMNS + CSV_COLUMNS[at:]


def write_csv(rows: Sequence[dict], path: Path) -> None:
    import io

    from ..files import atomic_write_text

    columns = csv_columns(rows)
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=columns)
    w.writeheader()
    for r in rows:
        w.writerow(
            {
                k: (f"{v:.6f}" if isinstance(v, float) else ("" if v is None else v))
                for k, v in r.items()
                if k in columns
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


def finite_json(value):
    """``value`` with every float that is not finite made None: strict JSON (never a bare NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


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
    version: Optional[str] = None,
    robot: Optional[dict] = None,
) -> dict:
    """report.md, results.csv, summary.json, the plots and report.html, all from the rows of
    the results stream (``error`` rows are the skipped queries); ``samples``:
    the lines of OUT/samples.jsonl (the failed calls' replies); ``prices``:
    per model stage (``metrics.check_prices``), for the Cost section;
    ``models``: run.json's record of the stages (``bench.served``), for the
    header and the Model calls account; ``version``: run.json's package version;
    ``robot``: run.json's settings ``robot`` (the report's robot line and columns)."""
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
    atomic_write_text(out / "summary.json", json.dumps(finite_json(doc), indent=1, sort_keys=True, allow_nan=False))
    queries = len({r["qid"] for r in rows}) if rows and "qid" in rows[0] else len(rows)
    compat = ", ".join(sorted({r.get("compat") or "off" for r in results})) or "off"
    md = report_markdown(
        summary,
        title=title,
        command=command,
        machine=machine_note(),
        compat=compat,
        models=header_lines(calls["models"]),
        version=version,
        robot=robot,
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


# ------------------------------------------------------------------ mmp report OUT


@dataclass
class Rebuilt:
    done: int  # queries in the reports
    total: Optional[int]  # queries of the run (run.json), None when it does not say
    summary: dict  # the methods' summary (reports.write_outputs)
    notes: List[str] = field(default_factory=list)  # what was left out, for the console


def rebuild(out) -> Rebuilt:
    """report.md, report.html, results.csv, summary.json and the plots of the
    run in ``out``, from its run.json, results.jsonl and samples.jsonl: what
    ``mmp report OUT`` does, whole since the run ended or, while a bench still
    writes the run, of the queries finished so far (docs/design.md section 13.2)."""
    from .metrics import check_prices
    from .results import (
        RESULTS_FILE,
        RUN_FILE,
        OutLock,
        left_out_note,
        lock_holder,
        read_run,
        read_stream,
        reports_lock,
    )
    from .robot import recorded_robot
    from .samples import SAMPLES_FILE, read_samples, skipped_note

    out = Path(out).expanduser()
    if not out.is_dir():
        raise InputError(f"{out}: no such folder")
    if not os.path.lexists(out / RUN_FILE):
        if os.path.lexists(out / "robustness.md"):
            raise InputError(
                f"{out}: a --robustness run: robustness.md is its report, whole since the run ended; "
                "mmp report rebuilds a benchmark run's reports from its run.json and results.jsonl"
            )
        read_run(out)  # says there is no run here, before a lock file is made
    if not os.path.lexists(out / RESULTS_FILE):
        # Nothing ran: rebuilding would overwrite results.csv and summary.json with nothing.
        raise InputError(f"{out}: no {RESULTS_FILE} here: no query of this run has finished; nothing to report")
    # A report may be made while a bench writes the run (it reads the queries
    # finished so far); otherwise it holds the run's lock, so that no bench
    # starts over the folder meanwhile. Beside another report, or a program
    # that is not mmp, it is refused as before: "in use".
    lock = OutLock.unless_held(out, "report")
    holder = lock_holder(out) if lock is None else None
    running = holder is not None and "mmp bench" in holder
    if lock is None and not running:
        lock = OutLock(out, "report")  # "in use" naming the holder, or the lock freed meanwhile
    try:
        with reports_lock(out):
            run = read_run(out)
            qids = run.get("qids")
            state = read_stream(out / RESULTS_FILE, methods=run["settings"].get("methods"), qids=qids)
            order = {q: i for i, q in enumerate(qids)} if qids is not None else None
            rows = sorted(state.rows, key=lambda r: order[r["qid"]] if order is not None else r["index"])
            total = run["settings"].get("queries")
            done = len(state.done)
            if running and not done:
                raise InputError(f"{out}: a run is in progress ({holder}); no query has finished yet to report")
            if running:
                notes = [f"Run in progress: {done} of {total} queries had finished when this report was made."]
            elif total is None or done >= total:
                notes = []
            else:
                notes = [f"Partial run: {done} of {total} queries finished (continue it with --resume)."]
            skipped: List[str] = []
            samples = read_samples(out / SAMPLES_FILE, qids=state.done, skipped=skipped)  # none: no file, or offline
            console = [n for n in (left_out_note(state.notes(), RESULTS_FILE), skipped_note(skipped)) if n]
            try:
                prices = check_prices(run.get("prices"))  # the run's (bench --llm-price, the config file)
            except InputError as exc:
                raise InputError(f"{out / RUN_FILE}: {exc}") from None
            written = write_outputs(
                rows,
                out,
                title=run.get("title", "Benchmark"),
                command=run.get("command", ""),
                note=" ".join(notes + console),
                samples=samples,
                prices=prices,
                models=run.get("models"),
                version=run.get("package_version") if isinstance(run.get("package_version"), str) else None,
                robot=recorded_robot(run["settings"].get("robot")),
            )
    finally:
        if lock is not None:
            lock.release()
    return Rebuilt(done, total, written["summary"], console)
