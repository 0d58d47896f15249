"""When a failed model request is tried again, and how long to wait first.

Retryable: a failure the transport marks ``retryable`` (connection errors,
timeouts) and the statuses :func:`retryable_status` names (429, 5xx). The
wait before retry k is the server's ``Retry-After`` when it sent one, else
exponential backoff with "equal jitter" (half the cap, plus a uniform draw
up to the other half). Every try and every wait fits in one budget for the
whole call; a wait that would pass it gives up before sleeping.
"""

from __future__ import annotations

import email.utils
import random
import time
from dataclasses import dataclass
from typing import Callable, Optional, Tuple, TypeVar

from ..errors import EndpointError, EndpointTimeout

__all__ = ["RetryPolicy", "retry_after_s", "retryable_status"]

T = TypeVar("T")


def retryable_status(status: int) -> bool:
    """Whether an HTTP status says "busy, try later": 429 and every 5xx."""
    return status == 429 or status >= 500


def retry_after_s(value: Optional[str], now: Optional[float] = None) -> Optional[float]:
    """Seconds to wait from a Retry-After header: delta-seconds or an HTTP date."""
    if not value:
        return None
    value = value.strip()
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError):
        return None
    if when is None:
        return None
    now = time.time() if now is None else now
    return max(0.0, when.timestamp() - now)


@dataclass(frozen=True)
class RetryPolicy:
    """``max_retries`` repeats after the first try, backoff from ``backoff_base_s``
    doubling up to ``backoff_max_s``, all within ``max_retry_time_s`` (seconds)."""

    max_retries: int
    backoff_base_s: float
    backoff_max_s: float
    max_retry_time_s: float

    def backoff_s(self, attempt: int) -> float:
        """The wait after failed try ``attempt`` (1, 2, ...) when the server named none."""
        cap = min(self.backoff_max_s, self.backoff_base_s * (2 ** (attempt - 1)))
        return cap / 2 + random.uniform(0, cap / 2)  # "equal jitter"

    def run(
        self,
        attempt_once: Callable[[float], T],
        *,
        sleep: Callable[[float], None],
        on_retry: Callable[[EndpointError, int, float], None],
    ) -> Tuple[T, int]:
        """``attempt_once(deadline)`` until it succeeds or may not be retried;
        its result and the number of tries. ``deadline`` (``time.monotonic``)
        ends the whole call; ``on_retry(error, attempt, wait)`` is told of each
        retry before its wait."""
        deadline = time.monotonic() + self.max_retry_time_s
        attempt = 0
        while True:
            attempt += 1
            try:
                return attempt_once(deadline), attempt
            except EndpointError as exc:
                if not exc.retryable or attempt > self.max_retries:
                    raise
                if time.monotonic() >= deadline:
                    raise EndpointTimeout(
                        f"{exc} (giving up: the {self.max_retry_time_s:g} s budget of the whole call is spent)",
                        status=exc.status,
                    ) from None
                wait = getattr(exc, "retry_after_s", None)
                if wait is None:
                    wait = self.backoff_s(attempt)
                if time.monotonic() + wait > deadline:
                    raise EndpointError(
                        f"{exc} (giving up: waiting {wait:.1f} s more would pass the "
                        f"{self.max_retry_time_s:g} s retry budget)",
                        status=exc.status,
                        retryable=True,
                    ) from None
                on_retry(exc, attempt, wait)
                sleep(wait)
