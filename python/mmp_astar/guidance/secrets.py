"""The API key of a model client and the scrubbing that keeps it out of sight.

The key is read from the environment once (:func:`read_key`) into a
:class:`Secret`, whose printed forms never show it. A :class:`Scrubber`
removes it, and fragments of it, from every text the client shows or stores:
error messages and excerpts (:meth:`Scrubber.text`) and decoded replies
(:meth:`Scrubber.reply`), whatever a server echoes back. :func:`safe_url` is
a URL as messages show it, without the parts where a key may hide.
"""

from __future__ import annotations

import os
import re
from typing import Any, Iterable, Optional, Tuple
from urllib.parse import urlsplit

from ..errors import AuthError, InputError

__all__ = ["Secret", "Scrubber", "read_key", "safe_url"]

# A key fragment this long or longer is scrubbed wherever it appears: a body
# cut short (by the server or by us) may hold only the key's start.
_MIN_KEY_FRAGMENT = 8


def _key_pattern(key: str) -> "re.Pattern[str]":
    """Every prefix of ``key`` of at least _MIN_KEY_FRAGMENT characters (the whole
    key when it is shorter), with any whitespace between its characters (a
    server may wrap or split an echoed key)."""
    chars = [re.escape(c) for c in key]
    head = min(len(chars), _MIN_KEY_FRAGMENT)
    pattern = r"\s*".join(chars[:head])
    tail = ""
    for c in reversed(chars[head:]):  # nested optional groups: longest prefix wins
        tail = f"(?:\\s*{c}{tail})?"
    return re.compile(pattern + tail)


class Secret:
    """Holds the API key (and the pattern that scrubs it) so that printing the
    holder never shows it."""

    __slots__ = ("_value", "_pattern")

    def __init__(self, value: str) -> None:
        self._value = value
        self._pattern = _key_pattern(value)

    def reveal(self) -> str:
        return self._value

    def scrub(self, text: str) -> str:
        return self._pattern.sub("<redacted>", text)

    def __repr__(self) -> str:
        return "<secret>"

    __str__ = __repr__


def read_key(api_key_env: Optional[str], *, provider: str, required: bool) -> Optional[Secret]:
    """The key in the environment variable ``api_key_env`` (None when unset or
    empty); AuthError when ``required`` and there is none."""
    key = os.environ.get(api_key_env, "").strip() if api_key_env else ""
    if key and not all(" " < c <= "~" for c in key):
        # The key travels in an HTTP header: printable ASCII only (requests
        # would fail mid-call with UnicodeEncodeError). The key is not quoted.
        raise InputError(f"the API key in {api_key_env} has characters other than printable ASCII")
    if required and not key:
        raise AuthError(
            f"provider {provider!r} needs an API key: set the environment variable {api_key_env or '(none given)'}"
        )
    return Secret(key) if key else None


class Scrubber:
    """Makes texts and replies safe to show and store: the key of ``secret``
    (None: no key, nothing to scrub) and its fragments replaced."""

    __slots__ = ("_secret",)

    def __init__(self, secret: Optional[Secret]) -> None:
        self._secret = secret

    def __repr__(self) -> str:
        return "<scrubber>"

    def text(self, text: str) -> str:
        if self._secret is not None and self._secret.reveal():
            text = self._secret.scrub(text)
        return text

    def reply(self, response: Any) -> Any:
        """The decoded response with every string made safe to show and store:
        the key (and fragments of it) scrubbed, lone surrogates (a JSON
        ``"\\ud800"``, which UTF-8 cannot encode) replaced. Iterative: the
        depth is whatever the server sent."""

        def fix(text: str) -> str:
            try:
                text.encode()
            except UnicodeEncodeError:
                text = text.encode(errors="surrogatepass").decode(errors="replace")
            return self.text(text)

        if isinstance(response, str):
            return fix(response)
        if not isinstance(response, (dict, list)):
            return response
        root: Any = {} if isinstance(response, dict) else []
        todo = [(response, root)]
        while todo:
            src, dst = todo.pop()
            items: Iterable[Tuple[Any, Any]] = src.items() if isinstance(src, dict) else enumerate(src)
            for k, v in items:
                if isinstance(v, (dict, list)):
                    new: Any = {} if isinstance(v, dict) else []
                    todo.append((v, new))
                elif isinstance(v, str):
                    new = fix(v)
                else:
                    new = v
                if isinstance(dst, dict):
                    dst[fix(k)] = new  # JSON object keys are strings
                else:
                    dst.append(new)
        return root


def safe_url(url: str) -> str:
    """The URL without user info, query or fragment, for messages (a key may hide there)."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    if ":" in host:  # an IPv6 address keeps its brackets
        host = f"[{host}]"
    try:
        port = f":{parts.port}" if parts.port else ""
    except ValueError:  # not a port number: shown as given
        port = ":" + parts.netloc.rpartition(":")[2]
    return f"{parts.scheme}://{host}{port}{parts.path}"
