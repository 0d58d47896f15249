"""`mmp gen`, `mmp bench` and `mmp report`: the flags to one call of the
bench layer (``bench.generate.generate``, ``bench.evaluate``,
``bench.estimate.estimate``, ``bench.robustness.run``,
``bench.reports.rebuild``), then the console lines (docs/design.md
sections 10, 13)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any, Dict, Optional

from ..errors import InputError, option
from ..robot import FIELDS as ROBOT_FIELDS
from .parser import one_line


def cmd_gen(args) -> int:
    from ..bench.generate import generate

    summary = generate(args.kind, args.per_level, args.seed, args.out, force=args.force)
    if args.json:
        print(json.dumps(summary))
    else:
        files = summary["files"]
        per_group = ", ".join(f"{g} {n}" for g, n in files.items())
        print(
            f"wrote {sum(files.values())} query files to {one_line(args.out)} ({args.kind}, seed {args.seed}): "
            f"{per_group}"
        )
    return 0


def bench_command(args) -> str:
    """The command line as run.json and the reports record it."""
    words = getattr(args, "words", None) or []
    return "mmp bench " + " ".join(words[1:]) if words[:1] == ["bench"] else "mmp bench ..."


def _print_overall(summary: dict) -> None:
    from ..bench.metrics import pct as _pct
    from ..bench.reports import fallback_flags

    # A run with a robot: the path cost against A*'s and the least clearance (mean) beside length.
    costed = any("cost_geo" in by["overall"] for by in summary.values())
    print(
        f"{'method':<16} {'ops %':>7} {'ops+guide %':>11} {'all work %':>10} {'storage %':>9} {'length %':>8} "
        + (f"{'cost %':>7} {'clearance':>9} " if costed else "")
        + f"{'valid %':>7} {'fail':>5} {'fell back':>9}"
    )
    for m, by in summary.items():
        s = by["overall"]
        clearance = s.get("clearance_mean")
        robot = f"{_pct(s.get('cost_geo')):>7} {'n/a' if clearance is None else f'{clearance:.2f}':>9} "
        print(
            f"{m:<16} {_pct(s['ops_geo']):>7} {_pct(s['ops_total_geo']):>11} "
            f"{_pct(s.get('ops_all_geo')):>10} "
            f"{_pct(s['storage_geo']):>9} {_pct(s['length_geo']):>8} {robot if costed else ''}{s['valid_ratio']:>7.1f} "
            f"{s['failures']:>5} {s.get('fallbacks', 0):>9}"
        )
    for flag in fallback_flags(summary):
        print(f"mmp: flag: {one_line(flag)}", file=sys.stderr)


def _bench_prices(args) -> dict:
    """Per model stage (USD per million tokens in, out): the flag, else the config file's provider."""
    from .config import provider_price

    prices = {}
    for stage in ("llm", "vlm"):
        price = getattr(args, f"{stage}_price") or provider_price(args.config_table, getattr(args, stage))
        if price is not None:
            prices[stage] = price
    return prices


def run_inputs(args):
    """The flags as the methods (``bench.methods.MethodNames``: ``--methods``
    with ``--alpha`` / ``--decay``, which each Method carries) and one
    ``bench.RunOptions``: every field is the flag of its name, but for the
    stages (``config.stage_configs``: their flags, the config file's
    provider table) and those that are no flag."""
    from ..bench.methods import MethodNames
    from ..bench.options import RunOptions
    from .config import stage_configs

    llm, vlm = stage_configs(args)
    # These fields are the stages' flags, or no flag; every other field is the flag of its name.
    derived: Dict[str, Any] = dict(llm=llm, vlm=vlm, prices=_bench_prices(args), command=bench_command(args))
    methods = MethodNames(args.methods, alpha=args.alpha, decay=args.decay)
    flags = {f.name: getattr(args, f.name) for f in dataclasses.fields(RunOptions) if f.name not in derived}
    return methods, RunOptions(**flags, **derived)


def cmd_bench(args) -> int:
    """Flags to the methods and one ``bench.RunOptions`` for ``bench.evaluate`` (``--robustness``:
    ``bench.robustness.run``; ``--dry-run``: ``bench.estimate.estimate``), then the console lines."""
    from ..bench.run import evaluate

    if args.robustness:
        if args.dry_run:
            raise InputError("--dry-run estimates model calls; --robustness makes none (its waypoints are oracles)")
        robot = [n for n in ROBOT_FIELDS if getattr(args, n) is not None]
        if robot:
            raise InputError(f"--robustness plans on the maps' occupancy: drop {option(robot[0])}")
        return _bench_robustness(args)
    if args.out is None and not args.dry_run:
        raise InputError("the following arguments are required: --out (or --dry-run, which writes nothing)")
    methods, options = run_inputs(args)
    if args.dry_run:
        from ..bench.estimate import estimate

        _print_estimate(estimate(args.dataset, methods, options=options))
        return 0
    ev = evaluate(args.dataset, methods, options=options)
    _print_evaluation(ev)
    if ev.model_failure:
        # Every row and report is written; the run as a whole did not measure the models.
        print(
            f"mmp bench: error: {one_line(ev.model_failure, 600)}; every row is in {one_line(str(ev.out))}",
            file=sys.stderr,
        )
        return 1
    return 0


def _tokens(n: Optional[float]) -> str:
    return "unknown" if n is None else f"{n:.0f}"


def _usd_or_none(v: Optional[float]) -> str:
    return "no price set" if v is None else f"{v:.4f} USD"


def _print_estimate(est) -> None:
    """``mmp bench --dry-run``'s lines: the queries, then per model stage what it would send."""
    skipped = "".join(f", {r} {n}" for r, n in sorted(est.skipped.items()))
    print(
        f"dry run: nothing sent, nothing written; {est.queries} queries x {len(est.methods)} methods, "
        f"{est.to_run} to run"
        + (f", {est.done} done in the earlier session" if est.done else "")
        + (f", {sum(est.skipped.values())} skipped (no call){skipped}" if est.skipped else "")
    )
    if not est.stages:
        print("model calls: none (no method uses a model stage)")
    for s in est.stages:
        if s.offline:
            print(f"{s.stage} {s.spec}: offline, no call, no cost")
            continue
        where = f"{s.spec} at {s.endpoint}" + (" (replay: answers only from the cache)" if s.replay else "")
        uncertain = (
            f" ({s.uncertain} of them after an LLM reply not known yet: the run skips those whose reply "
            "leaves no waypoint)"
            if s.uncertain
            else ""
        )
        print(
            f"{s.stage} {where}: {s.calls} calls, {s.cached} of {s.calls} answered by the cache, "
            f"{s.to_send} to send{uncertain}"
            + (f"; {s.not_sent} prompts over the token budget, never sent" if s.not_sent else "")
            + (f"; {s.replay_misses} queries the replay cache cannot answer" if s.replay_misses else "")
        )
        sizes = ", ".join(f"{w} x {h} px" for w, h in s.image_sizes)
        if not s.images:
            images = ""
        elif s.image_rule:
            images = f"; {s.images} images ({sizes}), at most {s.image_tokens} tokens ({s.image_rule})"
        else:
            images = (
                f"; {s.images} images ({sizes}), their tokens not counted (no documented rule for "
                f"{s.spec}: the provider counts images its own way)"
            )
        print(f"  prompt: {s.prompt_chars} characters, about {s.prompt_tokens} tokens ({s.token_source}){images}")
        typical = (
            f", typically {s.completion_tokens_typical:.0f} ({s.typical_completion:.0f} a call, {s.typical_source})"
            if s.typical_completion is not None
            else ", no earlier run's figure (none in OUT/samples.jsonl)"
        )
        print(
            f"  completion: at most {_tokens(s.completion_tokens_max)} tokens "
            f"(max_tokens {s.max_tokens if s.max_tokens is not None else 'unset'} a call){typical}"
        )
        if s.price_in is None:
            print("  cost: no price set (--" + s.stage + "-price IN,OUT or price_in/price_out in the config file)")
        else:
            typical_cost = f", typically {s.cost_typical_usd:.4f} USD" if s.cost_typical_usd is not None else ""
            # A figure that leaves the images out is no bound: it says what it counts instead.
            bound = "text tokens only:" if s.text_only else "at most"
            print(
                f"  cost: {bound} {_usd_or_none(s.cost_max_usd)}{typical_cost} "
                f"(price {s.price_in:g} in, {s.price_out:g} out per million tokens"
                + ("; images not included" if s.text_only else "; images included" if s.images else "")
                + ")"
            )
    models = [s for s in est.stages if not s.offline]
    if models:
        unpriced = [s.stage for s in models if s.to_send and s.cost_max_usd is None]
        total = sum(s.cost_max_usd or 0.0 for s in models if s.to_send)
        partial = any(s.text_only for s in models if s.to_send)
        cost = (
            f"cost unknown (no price for {', '.join(unpriced)})"
            if unpriced
            else f"cost {total:.4f} USD, text tokens only (images not counted)"
            if partial
            else f"cost at most {total:.4f} USD"
        )
        cache = f"cache: {one_line(est.cache)}" if est.cache else "no cache file yet"
        print(f"total: {est.to_send} calls to send ({cache}); {cost}")


def _print_evaluation(ev) -> None:
    """The console lines of a finished run: the summary table on stdout, the counts on stderr."""
    from ..bench.results import left_out_note

    if ev.started:
        where = one_line(str(ev.out))
        print(f"mmp bench: --resume: {where} held no run yet; this was its first session", file=sys.stderr)
    if ev.dropped:
        print(f"mmp bench: {left_out_note(ev.dropped, 'the earlier session' + chr(39) + 's rows')}", file=sys.stderr)
    for note in ev.notes:
        print(f"mmp bench: note: {one_line(note)}", file=sys.stderr)
    print(
        f"{ev.total} queries x {len(ev.methods)} methods in {ev.seconds:.1f} s -> {one_line(str(ev.out))}"
        + (f" ({ev.carried} from the earlier session)" if ev.carried else "")
    )
    if ev.summary:
        _print_overall(ev.summary)
    if ev.reference_mismatches:
        print(
            f"mmp bench: {len(ev.reference_mismatches)} A* lengths differ from the scenario's optimal length "
            f"(listed in report.md)",
            file=sys.stderr,
        )
    from ..bench.report_calls import template_hints

    for stage, a in ev.model_calls.get("stages", {}).items():
        kinds = "".join(f", {k} {n}" for k, n in sorted(a["failed_by"].items()))
        served = ", ".join(f"{one_line(m, 80)} {n}" for m, n in (a.get("served_models") or {}).items())
        print(
            f"model calls, {stage}: {a['queries']} queries, {a['answered']} answered, {a['cached']} cached, "
            f"{a['failed']} failed{kinds}" + (f"; served by {served}" if served else "")
        )
    for hint in template_hints(ev.model_calls):
        print(f"mmp bench: {hint}", file=sys.stderr)
    print(
        f"mmp bench: {ev.total - ev.failed} of {ev.total} queries ran, {ev.failed} skipped"
        + (" (reasons in report.md)" if ev.failed else ""),
        file=sys.stderr,
    )


def _bench_robustness(args) -> int:
    from ..bench import robustness
    from ..bench.methods import MethodNames
    from .plan import check_model_options

    check_model_options(args)
    rob = robustness.run(
        args.dataset,
        MethodNames(args.methods, alpha=args.alpha, decay=args.decay),
        out=args.out,
        force=args.force,
        alpha_sweep=args.alpha_sweep,
        pareto=args.pareto,
        workers=args.workers,
        limit=args.limit,
        compat=args.compat,
        heuristic=args.heuristic,
        diagonal=args.diagonal,
        mode=args.mode,
        command=bench_command(args),
    )
    for note in rob.notes:
        print(f"mmp bench: note: {one_line(note)}", file=sys.stderr)
    print(f"{rob.queries} queries, {len(rob.table)} rows in {rob.seconds:.1f} s -> {rob.report}")
    return 0


def cmd_report(args) -> int:
    """Rebuild report.md, results.csv, summary.json and the plots from OUT/results.jsonl."""
    from ..bench.reports import rebuild
    from ..bench.results import RESULTS_FILE

    out = Path(args.out).expanduser()
    if not out.is_dir():
        raise InputError(f"{args.out}: no such folder")
    rebuilt = rebuild(out)
    for note in rebuilt.notes:
        print(f"mmp report: {one_line(note)}", file=sys.stderr)
    print(
        f"{rebuilt.done} of {rebuilt.total} queries in {one_line(str(out / RESULTS_FILE))} -> "
        f"{one_line(str(out / 'report.md'))}"
    )
    if rebuilt.summary:
        _print_overall(rebuilt.summary)
    return 0
