"""The exact cell of a world point in a map's world frame (``world_floor``;
docs/design.md section 4): the rule of the native MapFrame::to_cell
(cpp/include/mmp/map_frame.hpp) for ``Scene.to_cell``."""

from __future__ import annotations

import math
from decimal import Decimal
from typing import Tuple

# The exact cell of a world point: each double is taken as the shortest
# decimal that reads back as it (repr), and floor((w - o) / r) is computed on
# those decimals scaled to one exponent, when each scaled value has at most
# this many digits (the native reader computes it in int64); else the double
# quotient is floored.
_EXACT_DIGITS = 18


def _shortest_decimal(v: float) -> Tuple[int, int, int]:
    """(mantissa, exponent, digits): v's shortest decimal, trailing zeros stripped."""
    sign, digits, exponent = Decimal(repr(v)).as_tuple()
    mantissa = int("".join(map(str, digits)))
    if mantissa == 0:
        return 0, 0, 0
    assert isinstance(exponent, int)  # finite
    while mantissa % 10 == 0:
        mantissa //= 10
        exponent += 1
    return (-mantissa if sign else mantissa), exponent, len(str(mantissa))


def world_floor(w: float, o: float, r: float) -> float:
    """floor((w - o) / r) for a resolution r > 0: exact on the numbers' decimals
    (so -1.85 m from origin -2.0 at 0.05 m is 3, where the double quotient
    2.9999999999999996 floors to 2); a float, -1 for a non-finite quotient."""
    if math.isfinite(w):
        parts = [_shortest_decimal(v) for v in (w, o, r)]
        used = [e for _, e, n in parts if n]
        scale = min(used) if used else 0
        if all(n == 0 or n + e - scale <= _EXACT_DIGITS for _, e, n in parts):
            mw, mo, mr = (m * 10 ** (e - scale) if n else 0 for m, e, n in parts)
            return float((mw - mo) // mr)
    q = (w - o) / r
    return float(math.floor(q)) if math.isfinite(q) else -1.0
