"""The searches behind report.html's pictures, done again at report time.

A results row keeps what a search cost (operations, storage, length), not the
cells it explored, its path or its target list: that would be kilobytes to
megabytes per row on a 10^4-query run. The few queries report.html draws
(``report_html.MAX_PICTURES``) are searched again instead, from the dataset
named in run.json (``dataset_path``) with the run's settings, methods,
search options and robot (docs/design.md section 13.2), plus ``record_sets`` for the
explored cells. The search is deterministic; the model stages are not called
again: a stage that called a model is replayed from the query's lines in
OUT/samples.jsonl (the waypoints it handed on, the ids the VLM kept, or its
failure), an offline stage (``coarse``, ``clearance``) is simply run again.

A redrawn query is kept only when every method's row made again equals the
row in the results stream (found, operations, storage, length): a dataset
changed since the run, or samples that no longer match, give a reason
instead of a picture of something else.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from ..errors import InputError, MMPError, ModelError
from ..guidance.llm import GivenWaypoints
from ..guidance.stages import Selection

Point = Tuple[int, int]

# The row fields a redrawn search must reproduce before it is drawn.
CHECKED_FIELDS = ("found", "operations", "storage", "length", "cost")  # cost: a run with a robot


@dataclass
class Redrawn:
    """One query searched again: its Item and one PlanResult per method of the run."""

    item: object  # datasets.Item
    methods: list  # guidance.planner.Method, the run's order
    results: list  # guidance.planner.PlanResult, one per method


class RecordedFailure(ModelError):
    """A model stage whose call failed in the run (its sample line says so):
    the failure policy of ``guiding`` takes over as it did then."""


class RecordedLLM(GivenWaypoints):
    """The LLM slot replayed from a sample line: the waypoints the stage handed
    on (already validated: validating them again keeps them), or its failure."""

    def __init__(self, line: dict):
        super().__init__(line.get("waypoints") or [])
        self.name = str(line.get("model") or "recorded")
        self.failed = str(line.get("outcome") or "").startswith("failed")
        self.error = str(line.get("error") or line.get("outcome"))

    def propose(self, scene, start, goal):
        if self.failed:
            raise RecordedFailure(self.error)
        return super().propose(scene, start, goal)


class RecordedVLM:
    """The VLM slot replayed from a sample line: the ids it kept, or its failure."""

    def __init__(self, line: dict):
        self.name = str(line.get("model") or "recorded")
        self.ids = line.get("ids_kept")
        self.error = str(line.get("error") or line.get("outcome"))

    def select(self, scene, start, goal, candidates) -> Selection:
        if self.ids is None:  # the call failed: every candidate was kept
            raise RecordedFailure(self.error)
        return Selection([int(i) for i in self.ids])


class NotCalled:
    """A model stage the run made no call to on this query: a call now would
    differ from the run, so it fails (and the rows made again say so)."""

    name = "not called"

    def propose(self, scene, start, goal):
        raise RecordedFailure("the run made no call to this stage on this query")

    def select(self, scene, start, goal, candidates):
        raise RecordedFailure("the run made no call to this stage on this query")


def _methods(run: dict, rows: Sequence[dict]):
    """The run's methods: as run.json's ``method_settings`` records each one in
    full (kind, alpha, decay, weight, waypoint count), or, for a run.json made
    before it did, as its names parse with each one's alpha and decay as its
    rows record them (a default changed since the run changes nothing)."""
    from ..guidance.planner import DEFAULT_ALPHA, DEFAULT_DECAY, Method
    from .methods import parse_methods

    settings = run["settings"]
    recorded_settings = run.get("method_settings")
    if isinstance(recorded_settings, dict) and all(n in recorded_settings for n in settings["methods"]):
        out = []
        for name in settings["methods"]:
            s = recorded_settings[name]
            out.append(
                Method(
                    name,
                    s["kind"],
                    float(s["alpha"]),
                    float(s.get("weight", 1.0)),
                    s.get("decay") or DEFAULT_DECAY,
                    s.get("guide_waypoint_count"),
                )
            )
        return out
    alpha = settings.get("alpha")
    methods = parse_methods(
        ",".join(settings["methods"]),
        alpha=DEFAULT_ALPHA if alpha is None else alpha,
        sweep=False,
        decay=settings.get("decay"),
    )
    recorded = {r["method"]: r for r in rows if r.get("method")}
    out = []
    for m in methods:
        r = recorded.get(m.name)
        if r is not None and m.kind == "mmp-astar":
            m = replace(m, alpha=float(r.get("alpha", m.alpha)), decay=r.get("decay") or m.decay)
        out.append(m)
    return out


def _recorded_stages(spec, lines: Dict[str, dict], rows: Sequence[dict]):
    """The stages (llm, vlm) of one query of a run whose stages called models:
    each model stage replayed from its sample line, each offline stage made again."""
    from ..guidance.factories import make_llm_stage, make_vlm_stage

    def called(stage: str) -> bool:  # by a method that sees the stage (A*'s row never does)
        return any(r.get(f"{stage}_call") for r in rows)

    for stage in ("llm", "vlm"):
        if called(stage) and stage not in lines:
            raise InputError(f"its {stage} sample line is missing (run with --log-samples on to keep them)")
    llm: Any
    vlm: Any = None
    if called("llm"):
        llm = RecordedLLM(lines["llm"])
    else:
        llm = NotCalled() if spec.llm.calls_model else make_llm_stage(spec.llm, diagonal=spec.diagonal)
    if spec.vlm is not None:
        if called("vlm"):
            vlm = RecordedVLM(lines["vlm"])
        else:  # a model VLM the run did not call (no LLM waypoint was left): not called now either
            vlm = NotCalled() if spec.vlm.calls_model else make_vlm_stage(spec.vlm, diagonal=spec.diagonal)
    return llm, vlm


def _differs(old: dict, new: dict) -> Optional[str]:
    for name in CHECKED_FIELDS:
        if old.get(name) != new.get(name):
            return f"{new['method']} {name} {new.get(name)!r}, the row says {old.get(name)!r}"
    return None


def redraw(
    run: dict,
    rows_by_qid: Dict[str, List[dict]],
    samples_by_qid: Dict[str, List[dict]],
    qids: Sequence[str],
    names: Optional[Sequence[str]] = None,
) -> Dict[str, Union[Redrawn, str]]:
    """qid -> the query searched again (``Redrawn``), or one line saying why it
    could not be. ``run``: run.json; ``rows_by_qid``: the results rows of each
    query; ``samples_by_qid``: its sample lines (``samples.samples_by_qid``);
    ``names``: only these methods are searched (those drawn; one guidance
    serves them as it served all), in the run's order."""
    from ..guidance.stage_config import StageConfig
    from ..robot import FIELDS, Robot
    from .datasets import load_dataset
    from .query import plan_item
    from .robot import recorded_robot
    from .tasks import build_stages, planner_spec

    out: Dict[str, Union[Redrawn, str]] = {}
    if not qids:
        return out
    settings = run.get("settings", {})
    dataset = run.get("dataset_path")
    if not isinstance(dataset, str) or not isinstance(settings.get("methods"), list):
        return {q: "run.json names no dataset to search again" for q in qids}
    try:
        items = {it.qid: it for it in load_dataset(dataset, compat=settings.get("compat"), only=qids)}
        methods = _methods(run, [r for q in qids for r in rows_by_qid.get(q, [])])
        if names is not None:
            methods = [m for m in methods if m.name in set(names)]
        diagonal = settings.get("diagonal") or "always"
        llm = StageConfig(
            settings.get("llm"), "llm", prompt=settings.get("prompt"), route_table=bool(settings.get("route_table"))
        )
        spec = planner_spec(methods, llm=llm, vlm=settings.get("vlm"), compat=settings.get("compat"), diagonal=diagonal)
        offline = build_stages(spec) if spec is not None and not spec.uses_models else None
        recorded = recorded_robot(settings.get("robot"))
        robot = None if recorded is None else Robot(**{n: float(recorded[n]) for n in FIELDS})
    except MMPError as exc:
        return {q: f"the dataset cannot be searched again ({' '.join(str(exc).split())[:200]})" for q in qids}
    options = dict(
        heuristic=settings.get("heuristic") or "euclidean",
        diagonal=diagonal,
        compat=settings.get("compat"),
        mode=settings.get("mode") or "reference",
        record_sets=True,
    )
    for qid in qids:
        item = items.get(qid)
        rows = {r["method"]: r for r in rows_by_qid.get(qid, []) if r.get("method")}
        if item is None or item.problem is not None or not rows:
            out[qid] = f"{Path(dataset).name} has no query {qid} to search again"
            continue
        try:
            stages = offline
            if spec is not None and spec.uses_models:
                lines = {s["stage"]: s for s in samples_by_qid.get(qid, [])}
                stages = _recorded_stages(spec, lines, list(rows.values()))
            new_rows, results = plan_item(item, methods, stages, options, robot)
        except MMPError as exc:
            out[qid] = f"not searched again: {' '.join(str(exc).split())[:200]}"
            continue
        diff = next((d for r in new_rows if (d := _differs(rows.get(r["method"], {}), r))), None)
        if diff is not None:
            out[qid] = f"searched again, it differs from the run ({diff}): has the dataset changed since?"
            continue
        out[qid] = Redrawn(item, methods, results)
    return out
