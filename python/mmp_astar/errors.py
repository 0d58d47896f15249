"""One exception tree for the whole package.

``MMPError`` is the root. Input mistakes are also ``ValueError`` so that code
catching the builtin keeps working; the CLI maps ``InputError`` to exit
status 2 and every other ``MMPError`` to 1.
"""

from __future__ import annotations

import contextlib
import contextvars
from typing import Any, Iterator

# How a message names an option: the CLI's flag (``--force``, ``--limit 0``)
# while a command line runs (``flag_names``), else the Python keyword
# (``force=True``, ``limit=0``): the caller reads the name it typed.
_FLAG_NAMES: contextvars.ContextVar[bool] = contextvars.ContextVar("mmp_flag_names", default=False)
_UNSET: Any = object()
# Options whose flag is not their keyword with "-" for "_".
FLAG_OF = {"llm_key_env": "--api-key-env", "vlm_key_env": "--api-key-env"}


@contextlib.contextmanager
def flag_names() -> Iterator[None]:
    """Within: ``option`` names the CLI's flags (the CLI runs each command in it)."""
    token = _FLAG_NAMES.set(True)
    try:
        yield
    finally:
        _FLAG_NAMES.reset(token)


def option(name: str, value: Any = _UNSET, shown: Any = _UNSET) -> str:
    """Option ``name`` (a keyword: ``max_failed_calls``) given ``value``, as a
    message names it: ``--max-failed-calls 2`` (``shown`` is the value as the
    flag's text; default ``value``; a set switch is the flag alone) or
    ``max_failed_calls=2.0`` (the value's repr)."""
    if _FLAG_NAMES.get():
        flag = FLAG_OF.get(name, "--" + name.replace("_", "-"))
        if value is _UNSET or value is True:
            return flag
        return f"{flag} {value if shown is _UNSET else shown}"
    return name if value is _UNSET else f"{name}={value!r}"


class MMPError(Exception):
    """Root of every error this package raises on purpose."""


class InputError(MMPError, ValueError):
    """Bad user input: a malformed map file, a point outside the map, a bad flag value."""


class ModelError(MMPError):
    """A model stage (LLM or VLM) failed. The pipeline's failure policy catches these.

    ``reply`` and ``usage`` are the model's reply and token usage when it
    answered (a stage sets them before re-raising), None otherwise; ``call``
    what the stage knew of the call (endpoint, prompt hash, ...; see
    ``stages.Proposal.call``) when it had built its prompt; ``dropped`` the
    (point, reason) of the reply's refused lists (the LLM stage's), which the
    record keeps though the query fell back.
    """

    reply: str | None = None
    usage: dict[str, Any] | None = None
    call: dict[str, Any] | None = None
    dropped: list | None = None


class EndpointError(ModelError):
    """The HTTP endpoint could not be used: connection refused, bad status, bad body.

    ``status`` is the HTTP status when there was a response (None otherwise);
    ``retryable`` says whether repeating the same request may succeed.
    The message never contains the API key.
    """

    def __init__(self, message: str, *, status: int | None = None, retryable: bool = False):
        super().__init__(message)
        self.status = status
        self.retryable = retryable


class EndpointTimeout(EndpointError):
    """Connect or read timeout. Safe to retry: chat completions have no side effects."""


class AuthError(EndpointError):
    """401/403: the key is missing or refused. Names the key's variable, never the key."""


class ModelOutputError(ModelError):
    """The model answered, but nothing usable could be parsed from the answer.

    ``rejected``: the (cells, reason) of every waypoint list the parser
    refused, when it was the LLM parser that raised (None otherwise);
    ``rejected_lists``: beside each, its number among the reply's lists.
    """

    rejected: list | None = None
    rejected_lists: list | None = None
    # What the reply was (parsing.REPLY_KINDS: "no list", "echo refused",
    # "template echo", "refused", ...); None when no parser classified it.
    kind: str | None = None


class PromptTooLarge(ModelError):
    """The prompt would be over the token budget: the model is not called
    (a paid endpoint would bill it). The failure policy then plans with A*."""


class CacheError(MMPError):
    """The response cache cannot be used (corrupt or locked file)."""


class CacheMiss(CacheError):
    """Replay-only mode and the request is not in the cache."""


class EndpointBusy(EndpointError):
    """HTTP 429 or 5xx: worth retrying. ``retry_after_s`` is the server's Retry-After, if it sent one."""

    def __init__(self, message: str, *, status: int, retry_after_s: float | None = None):
        super().__init__(message, status=status, retryable=True)
        self.retry_after_s = retry_after_s


class TemplateError(MMPError):
    """A prompt template is missing or malformed (an installation problem, not user input)."""
