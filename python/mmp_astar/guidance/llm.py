"""The LLM slot's stages: ``propose(scene, start, goal) -> Proposal``.

``NoLLM`` (nothing), ``GivenWaypoints`` (the user's ``--waypoints``) and
``ModelLLM`` (an OpenAI-compatible endpoint: prompt, call, parse). The
offline guide ``coarse`` is ``offline.coarse.CoarseGuide`` itself.
"""

from __future__ import annotations

from typing import Optional, Sequence, cast

from ..errors import InputError, ModelError
from ..search import Point
from .stages import Proposal, Selection, call_record, timed_call, usage_of  # noqa: F401  (the slots' return types; re-exported)

# ----------------------------------------------------------------- LLM slot


class NoLLM:
    name = "none"

    def propose(self, scene, start, goal) -> Proposal:
        return Proposal([], note="no LLM")


class GivenWaypoints:
    """Waypoints given by the user (``--waypoints``) in the LLM slot."""

    name = "given"

    def __init__(self, waypoints: Sequence[Point]):
        self.points = [cast(Point, tuple(p)) for p in waypoints]  # [x, y] lists (JSON) become tuples

    def propose(self, scene, start, goal) -> Proposal:
        # A user's coordinates outside the map are a mistake to report, not
        # model noise to drop (blocked ones are still dropped, as the search does).
        for i, (x, y) in enumerate(self.points, 1):
            if not (0 <= x < scene.width and 0 <= y < scene.height):
                raise InputError(f"waypoint {i} ({x}, {y}) is outside the {scene.width} x {scene.height} map")
        return Proposal(list(self.points), note="waypoints given by the user")


# The most prompt tokens (prompts.estimate_tokens, which errs high) sent to an
# LLM: the barrier text of a 1000 x 1000 random map is about a million, which a
# paid endpoint would bill before refusing it. The paper's largest maps (240 x
# 400) need a few thousand.
MAX_PROMPT_TOKENS = 32000

# The most candidate waypoints taken from one LLM reply: every later stage
# (validation, the VLM's numbered stars and its prompt, the search's target
# list) grows with them, and a 200,000-point reply kept the VLM stage drawing
# for 177 s, past --timeout. The paper's replies hold a handful; the coarse
# guide finds a few dozen turning points on the largest maps. The first ones
# are kept (the path's start), with a note, rather than failing the reply:
# they are what the model proposed first and still guide the search.
MAX_LLM_WAYPOINTS = 64


class ModelLLM:
    """An LLM behind an OpenAI-compatible endpoint."""

    def __init__(
        self,
        client,
        *,
        prompt: str = "standard",
        include_size: bool = False,
        name: Optional[str] = None,
        max_prompt_tokens: int = MAX_PROMPT_TOKENS,
    ):
        self.client = client
        self.prompt = prompt
        self.include_size = include_size
        self.max_prompt_tokens = max_prompt_tokens
        self.name = name or f"{client.provider}:{client.model}"

    def propose(self, scene, start, goal) -> Proposal:
        from ..errors import PromptTooLarge
        from .parsing import parse_llm_waypoints
        from .prompts import estimate_tokens, render_llm_prompt
        from .replies import template_marker
        from .stages import declined

        prompt = render_llm_prompt(self.prompt, scene, start, goal, include_size=self.include_size)
        call = call_record(self.client, self.prompt, prompt.text)
        tokens = estimate_tokens(prompt.text)
        if tokens > self.max_prompt_tokens:
            exc = PromptTooLarge(
                f"the prompt is about {tokens} tokens, over the budget of "
                f"{self.max_prompt_tokens}; the LLM was not called"
            )
            exc.call = call
            raise exc
        res = timed_call(call, lambda: self.client.complete(prompt.text))
        usage = {**usage_of(res), "finish_reason": res.finish_reason}
        try:
            refusal = declined(res, "LLM")
            if refusal is not None:
                raise refusal
            # What the prompt showed (worked examples, barrier lists) is never the answer.
            parsed = parse_llm_waypoints(
                res.text,
                start=start,
                goal=goal,
                prompt_lists=prompt.prompt_lists,
                other_queries=prompt.other_queries,
                finish_reason=res.finish_reason,
            )
        except ModelError as exc:
            exc.reply = res.text  # keep the reply for the record
            exc.usage = usage
            exc.call = call
            # The refused lists go to the record (dropped_waypoints) even when
            # none was left: they say why the query fell back.
            exc.dropped = _refused_points(getattr(exc, "rejected", None) or [], getattr(exc, "rejected_lists", None))
            raise
        notes = list(prompt.barriers.notes)
        if res.finish_reason == "length":
            notes.append("reply cut at the token limit")
        if parsed.truncated:
            notes.append("the path list was cut off; its complete points were kept")
        if parsed.rounded:
            notes.append("non-integer coordinates rounded to cells")
        points = [tuple(p) for p in parsed.points[:MAX_LLM_WAYPOINTS]]
        if len(parsed.points) > MAX_LLM_WAYPOINTS:
            notes.append(f"LLM proposed {len(parsed.points)} points; the first {MAX_LLM_WAYPOINTS} kept")
        refused = _refused_points(parsed.rejected, parsed.rejected_lists)
        total = sum(len(cells) for cells, _ in parsed.rejected)
        if total > MAX_LLM_WAYPOINTS:
            notes.append(f"{total} points of refused lists; the first {MAX_LLM_WAYPOINTS} recorded")
        marker = template_marker(res.text)
        if marker:
            notes.append(f"the reply starts with the chat-template marker {marker} (check the server's chat template)")
        return Proposal(
            points,
            reply=res.text,
            usage=usage,
            note="; ".join(notes),
            rejected=refused,
            call=call,
        )


def _refused_points(rejected, numbers=None) -> list:
    """The refused lists of a reply point by point, ``(point, "reply list N
    refused: WHY")`` with N the list's number among the reply's lists (the
    parser's ``rejected_lists``), as the record keeps them
    (``dropped_waypoints``; report.html groups them by list): the first
    MAX_LLM_WAYPOINTS."""
    numbers = list(numbers or []) or list(range(1, len(rejected) + 1))
    out = [(tuple(p), f"reply list {n} refused: {why}") for (cells, why), n in zip(rejected, numbers) for p in cells]
    return out[:MAX_LLM_WAYPOINTS]
