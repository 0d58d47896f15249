"""The offline stand-ins for the two model slots: ``coarse`` (LLM,
``coarse.CoarseGuide``) and ``clearance`` (VLM, ``clearance.ClearanceFilter``).

Both accept a Scene-like object (anything with an ``occupancy`` bool array
[y, x], True = blocked, and optionally a ``grid``) or a bare bool array, and
raise ``InputError`` for a start or goal outside the map or on a blocked cell.
"""

from .clearance import ClearanceFilter
from .coarse import CoarseGuide

__all__ = ["ClearanceFilter", "CoarseGuide"]
