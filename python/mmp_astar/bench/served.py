"""Which model answered each model stage of a run (docs/design.md section 13).

A stage names a model (``llamacpp:any``), but the server decides what
answers: llama.cpp serves the file it loaded whatever the request's name, a
provider may route a name to a dated snapshot. The run's record therefore
keeps, per stage, the spec as given, what the server lists at
``GET /models`` (one call per stage and run, bounded, a failure only noted)
and the ids the replies themselves named (the response's ``model`` field,
counted over the rows). Offline stand-ins (``coarse``, ``clearance``) are
labelled as what they are: no model.

The record sits in run.json (``models``), in summary.json's Model calls
account and in report.md's header; each sample line has its reply's id.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Sequence

OFFLINE = "offline stand-in (no model)"
NO_STAGE = "none (the stage is empty)"
ORACLE = "oracle (synthetic waypoints, no model)"
STAGES = ("llm", "vlm")
LISTED_KEPT = 20  # the ids of a GET /models listing the record keeps (the first ones)


def stage_record(config) -> Optional[dict]:
    """What a stage (a ``StageConfig``) says before anything is sent:
    ``{"spec", "kind"}`` and, for a model, the model name requested and the
    endpoint (no credentials). None: the run has no such stage."""
    if config is None:
        return None
    kind, text = config.parsed.kind, config.text
    if not config.calls_model:
        return {"spec": text, "kind": {"none": NO_STAGE, "oracle": ORACLE}.get(kind, OFFLINE)}
    from ..guidance.secrets import safe_url

    replay = kind == "replay"
    url = config.endpoint_url
    return {
        "spec": text,
        "kind": "replay (answers from the response cache)" if replay else "model",
        "requested": config.parsed.model or "",
        "endpoint": safe_url(url.rstrip("/")) if url else "",
        "listed": None,
        "listing": "not asked (replay)" if replay else "not asked",
        "served": {},
    }


def run_models(spec) -> Dict[str, dict]:
    """The record of a run's stages (``bench.tasks.PlannerSpec``; None: no stage)."""
    if spec is None:
        return {}
    records = {stage: stage_record(config) for stage, config in spec.stages.items()}
    return {stage: rec for stage, rec in records.items() if rec is not None}


def ask_listings(models: Dict[str, dict], spec) -> None:
    """``GET /models`` once per model stage of ``spec`` (``tasks.PlannerSpec``):
    the ids listed, or why none, into ``models``. Never raises for the
    server's sake (ChatClient.served_models); a key the stage needs and
    lacks is the run's own error, raised where its clients are built."""
    from ..errors import InputError
    from ..guidance.client import ChatClient

    for stage in STAGES:
        rec = models.get(stage)
        if rec is None or rec.get("kind") != "model":
            continue
        try:
            config = spec.stages[stage]
            client = ChatClient.from_spec(
                config.parsed.model_spec,
                base_url=config.base_url,
                api_key_env=config.key_env,
                settings=config.client_settings(),
            )
        except InputError as exc:
            rec["listing"] = f"not asked ({exc})"
            continue
        with client:
            listed, why = client.served_models()
        rec["listing"] = why or "listed"
        if listed is None:
            rec["listed"] = None
            continue
        # A local server lists the one model it loaded; a hosted provider
        # hundreds, of which only whether the requested one is there matters.
        rec["listed"] = listed[:LISTED_KEPT]
        rec["listed_count"] = len(listed)
        rec["lists_requested"] = rec.get("requested") in listed


def served_counts(rows: Sequence[dict]) -> Dict[str, Dict[str, int]]:
    """Per stage, the model ids the replies named and how many queries each
    answered (one call per query and stage: counted once per query)."""
    out: Dict[str, Dict[str, int]] = {}
    seen = set()
    for r in rows:
        for stage in STAGES:
            served = r.get(f"{stage}_served_model")
            if not isinstance(served, str) or not served or (r.get("qid"), stage) in seen:
                continue
            seen.add((r.get("qid"), stage))
            by = out.setdefault(stage, {})
            by[served] = by.get(served, 0) + 1
    return out


def _checked(rec: dict) -> dict:
    """A stage's record as the report reads it: text fields text, ``listed`` a
    list of ids or None, ``served`` ids to counts; anything else (a run.json
    edited by hand) left out rather than trusted."""
    out: Dict[str, Any] = {
        k: v for k, v in rec.items() if k in ("spec", "kind", "requested", "endpoint", "listing") and isinstance(v, str)
    }
    for key, kind in (("listed_count", int), ("lists_requested", bool)):
        if isinstance(rec.get(key), kind):
            out[key] = rec[key]
    listed = rec.get("listed")
    if isinstance(listed, list):
        out["listed"] = [m for m in listed if isinstance(m, str)]
    elif "listed" in rec:
        out["listed"] = None
    served = rec.get("served")
    if isinstance(served, dict):
        out["served"] = {m: n for m, n in served.items() if isinstance(n, int) and not isinstance(n, bool)}
    return out


def with_served(models: Optional[dict], rows: Sequence[dict]) -> Dict[str, dict]:
    """``models`` (run.json's record; a checked copy) with each model stage's
    ``served`` ids counted over ``rows``."""
    given = models if isinstance(models, dict) else {}
    out = {k: _checked(v) for k, v in given.items() if k in STAGES and isinstance(v, dict)}
    for stage, by in served_counts(rows).items():
        out.setdefault(stage, {"spec": "?", "kind": "model"})["served"] = dict(sorted(by.items()))
    return out


def _code(text) -> str:
    """A name as report.md's header shows it: code, one line, no backtick of its own."""
    return "`" + " ".join(str(text).split()).replace("`", "'") + "`"


def header_lines(models: Dict[str, dict]) -> list:
    """report.md's header lines: one per stage, the spec beside what answered."""
    lines = []
    for stage in STAGES:
        rec = models.get(stage)
        if not isinstance(rec, dict):
            continue
        spec = rec.get("spec", "?")
        kind = rec.get("kind") or "model"
        if kind != "model" and not str(kind).startswith("replay"):
            lines.append(f"{stage.upper()} stage: {_code(spec)}: {kind}")
            continue
        served = rec.get("served") or {}
        answered = ", ".join(f"{_code(m)} ({n} queries)" for m, n in served.items()) or "no reply named a model"
        listed = rec.get("listed")
        listing = ""
        if isinstance(listed, list):
            count = rec.get("listed_count", len(listed))
            if count <= 3:
                listing = f"; the server lists {', '.join(_code(m) for m in listed) or 'no model'} at /models"
            else:
                among = "the one requested among them" if rec.get("lists_requested") else "not the one requested"
                listing = f"; the server lists {count} models at /models, {among}"
        elif rec.get("listing") not in (None, "not asked"):
            listing = f"; /models: {' '.join(str(rec['listing']).split())}"
        differs = (
            " (not the model requested)"
            if served and rec.get("requested") and set(served) != {rec.get("requested")}
            else ""
        )
        where = rec.get("endpoint") or "?"
        lines.append(f"{stage.upper()} stage: {_code(spec)} at {where}; answered by {answered}{differs}{listing}")
    return lines
