"""Reading the VLM's verdict from its reply (paper, Sec. 3.4):
``{"selected_waypoints": [ids], "final_reasoning": "..."}``, the ids then
applied to the candidates by ``guiding.guide_query``. Re-exported by ``parsing``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any, Optional

from ..errors import InputError, ModelOutputError


@dataclass(frozen=True)
class VLMSelection:
    """The VLM's verdict: waypoint ids to keep (1-based, model's order, no duplicates).

    ``ignored`` lists the entries that were dropped (not an integer, outside
    1..N, or repeated); ``reasoning`` is the model's ``final_reasoning`` text.
    """

    ids: list
    reasoning: Optional[str] = None
    ignored: list = field(default_factory=list)


def _key_norm(key: str) -> str:
    return re.sub(r"[\s_-]+", "_", key.strip().lower())


def _json_objects(text: str) -> list:
    """Every JSON object that can be decoded starting at some '{' in ``text``."""
    decoder = json.JSONDecoder()
    found = []
    i = text.find("{")
    while i >= 0:
        try:
            obj, end = decoder.raw_decode(text, i)
        except (ValueError, RecursionError):  # RecursionError: "{"a": [[[[..." nested 100 000 deep
            i = text.find("{", i + 1)
            continue
        if isinstance(obj, dict):
            found.append(obj)
        i = text.find("{", end)
    return found


def _find_selection(obj: Any) -> Optional[tuple[Any, Any]]:
    if not isinstance(obj, dict):
        return None
    keys = {_key_norm(k): k for k in obj if isinstance(k, str)}
    if "selected_waypoints" in keys:
        reasoning = obj.get(keys["final_reasoning"]) if "final_reasoning" in keys else None
        return obj[keys["selected_waypoints"]], reasoning
    for value in obj.values():  # one level of nesting, e.g. {"result": {...}}
        if isinstance(value, dict):
            inner = _find_selection(value)
            if inner is not None:
                return inner
    return None


_LOOSE = re.compile(r"""["']?selected[\s_-]*waypoints["']?\s*:\s*\[([^\]]*)\]""", re.IGNORECASE)


def parse_vlm_selection(text: str, num_waypoints: int) -> VLMSelection:
    """Read the VLM's selected waypoint ids from its reply.

    Accepts a JSON object alone, in a code fence, or wrapped in prose; the keys
    ``selected_waypoints`` and ``selected-waypoints`` (any case). When no JSON
    object decodes (e.g. a truncated reply) the id list after the key is
    still read. Ids must be integers in 1..num_waypoints; others are ignored
    and reported. Raises ModelOutputError when no selection is present.
    """
    if num_waypoints < 0:
        raise InputError(f"num_waypoints must be >= 0, got {num_waypoints}")
    if not isinstance(text, str) or not text.strip():
        raise ModelOutputError("the VLM reply is empty")
    # Code fences need no stripping: the JSON decoder starts at each '{' and
    # the loose reading looks only at the key and its brackets.
    reasoning: Any = None
    for obj in reversed(_json_objects(text)):
        hit = _find_selection(obj)
        if hit is not None:
            raw_ids, reasoning = hit
            break
    else:
        m = None
        for m in _LOOSE.finditer(text):
            pass
        if m is None:
            raise ModelOutputError("no selected_waypoints found in the VLM reply")
        raw_ids = [tok.strip() for tok in m.group(1).split(",") if tok.strip()]
        # At most 18 digits: int() refuses strings over 4300 digits with a
        # plain ValueError (found by tests/test_properties.py); longer ones
        # are kept as text and reported as ignored like any other non-id.
        raw_ids = [int(t) if re.fullmatch(r"[-+]?\d{1,18}", t) else t for t in raw_ids]

    if isinstance(raw_ids, int) and not isinstance(raw_ids, bool):
        raw_ids = [raw_ids]
    if not isinstance(raw_ids, list):
        raise ModelOutputError(f"selected_waypoints must be a list of integers, got {type(raw_ids).__name__}")

    ids: list = []
    ignored: list = []
    for item in raw_ids:
        # bool is an int subclass; true/false are not ids.
        if isinstance(item, int) and not isinstance(item, bool) and 1 <= item <= num_waypoints:
            if item in ids:
                ignored.append(item)
            else:
                ids.append(item)
        else:
            ignored.append(item)
    return VLMSelection(ids, reasoning if isinstance(reasoning, str) else None, ignored)
