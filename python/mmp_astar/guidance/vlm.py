"""The VLM slot's stages: ``select(scene, start, goal, candidates) -> Selection``.

``NoVLM`` (keeps all) and ``ModelVLM`` (an OpenAI-compatible endpoint shown
the two pictures). The offline filter ``clearance`` is
``offline.clearance.ClearanceFilter`` itself.
"""

from __future__ import annotations

from typing import Optional

from ..errors import ModelError, ModelOutputError
from .stages import Proposal, Selection, call_record, timed_call, usage_of  # noqa: F401  (the slots' return types; re-exported)

# ----------------------------------------------------------------- VLM slot


class NoVLM:
    name = "none"

    def select(self, scene, start, goal, candidates) -> Selection:
        return Selection(list(range(1, len(candidates) + 1)), note="no VLM: all kept")


class ModelVLM:
    """A vision-language model behind an OpenAI-compatible endpoint."""

    def __init__(self, client, *, size: int = 768, name: Optional[str] = None):
        self.client = client
        self.size = size
        self.name = name or f"{client.provider}:{client.model}"

    def select(self, scene, start, goal, candidates) -> Selection:
        from ..render import robot_zone, to_png_bytes, vlm_images
        from .prompts import render_vlm_prompt
        from .replies import failure_kind_of_reply
        from .selection import parse_vlm_selection
        from .stages import declined

        clean, marked = vlm_images(scene, start, goal, candidates, size=self.size)
        # A robot's inflated zone (the scene's travel costs) is in the pictures: the prompt says so.
        prompt = render_vlm_prompt(len(candidates), robot_zone=robot_zone(scene) is not None)
        clean_png, marked_png = to_png_bytes(clean), to_png_bytes(marked)
        call = {**call_record(self.client, "vlm_filter", prompt), "images": {"clean": clean_png, "marked": marked_png}}
        res = timed_call(call, lambda: self.client.vlm_select(prompt, clean_png, marked_png))
        usage = usage_of(res)
        try:
            refusal = declined(res, "VLM")
            if refusal is not None:
                raise refusal
            sel = parse_vlm_selection(res.text, len(candidates))
        except ModelError as exc:
            if isinstance(exc, ModelOutputError) and exc.kind is None:
                exc.kind = failure_kind_of_reply(res.text, res.finish_reason)
            exc.reply = res.text
            exc.usage = usage  # a refused reply was still paid for
            exc.call = call
            raise
        note = f"ignored ids {sel.ignored}" if sel.ignored else ""
        return Selection(list(sel.ids), reply=res.text, usage=usage, note=note, call=call)
