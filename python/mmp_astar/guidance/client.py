"""OpenAI-compatible chat-completions client for the LLM and VLM stages.

One :class:`ChatClient` owns one ``requests.Session``, its base URL, the name
of the environment variable holding the API key, and explicit connect/read
timeouts for every call. It sends ``POST {base_url}/chat/completions``:

* LLM stage: text messages (:meth:`ChatClient.complete`).
* VLM stage: one user message with the prompt text and two ``image_url`` parts
  (``data:image/png;base64,...``), asking for JSON through a JSON-schema
  ``response_format`` and falling back to no ``response_format`` when the
  endpoint rejects it with 400 (:meth:`ChatClient.vlm_select`).

Failures raise the package's exception tree: :class:`EndpointTimeout`,
:class:`AuthError`, :class:`EndpointError` (with ``status`` and
``retryable``). Connection errors, timeouts, 429 and 5xx are retried with
exponential backoff and jitter, honouring ``Retry-After``, within a bounded
total time. A semaphore shared by all threads using one client limits the
requests in flight. Each call records its latency and token usage.

The API key is read from the environment when the client is built, is sent
only in the ``Authorization`` header of requests to the configured host
(redirects are not followed), and never appears in logs, exception messages,
reprs, cache rows or results.

Provider presets (``PROVIDER:MODEL``, e.g. ``openai:gpt-4o-mini`` or
``ollama:qwen2.5:7b``; only the first colon separates):

========== ============================================== ==================
provider   base URL                                       key variable
========== ============================================== ==================
openai     https://api.openai.com/v1                      OPENAI_API_KEY
deepseek   https://api.deepseek.com/v1                    DEEPSEEK_API_KEY
together   https://api.together.xyz/v1                    TOGETHER_API_KEY
groq       https://api.groq.com/openai/v1                 GROQ_API_KEY
openrouter https://openrouter.ai/api/v1                   OPENROUTER_API_KEY
gemini     https://generativelanguage.googleapis.com/     GEMINI_API_KEY
           v1beta/openai
ollama     http://127.0.0.1:11434/v1                      (none needed)
vllm       http://127.0.0.1:8000/v1                       VLLM_API_KEY, optional
llamacpp   http://127.0.0.1:8080/v1                       LLAMA_API_KEY, optional
========== ============================================== ==================

Local servers: ``ollama serve`` then ``mmp plan ... --llm ollama:qwen2.5:7b``;
``vllm serve MODEL`` then ``--llm vllm:MODEL``; ``llama-server -m FILE.gguf
--port 8080`` then ``--llm llamacpp:any``. Any other endpoint: give its base
URL (``--llm-base-url http://host:port/v1``) and, if it needs a key,
``--api-key-env NAME``.
"""

from __future__ import annotations

import base64
import email.utils
import ipaddress
import json
import logging
import os
import random
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Tuple
from urllib.parse import urlsplit

import requests
import urllib3

from ..errors import (
    AuthError,
    CacheError,
    EndpointBusy,
    EndpointError,
    EndpointTimeout,
    InputError,
)
from .cache import ReplyStore, request_key

__all__ = [
    "PRESETS",
    "ProviderPreset",
    "ModelSpec",
    "parse_model_spec",
    "ClientSettings",
    "Usage",
    "ChatResult",
    "ChatClient",
    "image_part",
    "vlm_messages",
    "VLM_RESPONSE_SCHEMA",
]

log = logging.getLogger(__name__)

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class ProviderPreset:
    """Where a provider's OpenAI-compatible endpoint lives and which variable holds its key."""

    name: str
    base_url: str
    key_env: Optional[str]
    key_required: bool


PRESETS: Mapping[str, ProviderPreset] = {
    p.name: p
    for p in (
        ProviderPreset("openai", "https://api.openai.com/v1", "OPENAI_API_KEY", True),
        ProviderPreset("deepseek", "https://api.deepseek.com/v1", "DEEPSEEK_API_KEY", True),
        ProviderPreset("together", "https://api.together.xyz/v1", "TOGETHER_API_KEY", True),
        ProviderPreset("groq", "https://api.groq.com/openai/v1", "GROQ_API_KEY", True),
        ProviderPreset("openrouter", "https://openrouter.ai/api/v1", "OPENROUTER_API_KEY", True),
        ProviderPreset("gemini", "https://generativelanguage.googleapis.com/v1beta/openai", "GEMINI_API_KEY", True),
        ProviderPreset("ollama", "http://127.0.0.1:11434/v1", None, False),
        ProviderPreset("vllm", "http://127.0.0.1:8000/v1", "VLLM_API_KEY", False),
        ProviderPreset("llamacpp", "http://127.0.0.1:8080/v1", "LLAMA_API_KEY", False),
    )
}


@dataclass(frozen=True)
class ModelSpec:
    """A parsed ``PROVIDER[:MODEL]`` string. ``model`` is None when only a provider was named."""

    provider: str
    model: Optional[str]

    def __str__(self) -> str:
        return self.provider if self.model is None else f"{self.provider}:{self.model}"


def parse_model_spec(spec: str) -> ModelSpec:
    """Split ``PROVIDER:MODEL`` at the first colon (model names may hold colons: ``qwen2.5:7b``).

    The provider is lower-cased; it is not checked against the presets here
    (offline providers such as ``coarse`` are the pipeline's business).
    """
    if not isinstance(spec, str) or not spec.strip():
        raise InputError("model spec must be PROVIDER or PROVIDER:MODEL, got an empty string")
    provider, sep, model = spec.strip().partition(":")
    provider = provider.strip().lower()
    model = model.strip()
    if not provider:
        raise InputError(f"model spec {spec!r} has no provider (expected PROVIDER:MODEL)")
    if sep and not model:
        raise InputError(f"model spec {spec!r} has an empty model name")
    return ModelSpec(provider, model or None)


# Requests in flight per endpoint (--max-concurrency): no provider serves more
# from one key, and on Dask the bound is a distributed.Semaphore, whose lease
# count must fit its C integers (a 20-digit value was an OverflowError a query).
MAX_CONCURRENCY = 1024


@dataclass(frozen=True)
class ClientSettings:
    """Request and retry settings. Timeouts and delays are seconds.

    ``max_retries`` counts repeats after the first try; ``max_retry_time_s``
    bounds the whole call (tries plus waits). ``max_concurrency`` is the
    number of requests one client has in flight at once, across threads.
    """

    temperature: Optional[float] = 0.0
    top_p: Optional[float] = None
    max_tokens: Optional[int] = 1024
    seed: Optional[int] = None
    connect_timeout_s: float = 10.0
    read_timeout_s: float = 120.0
    max_retries: int = 4
    backoff_base_s: float = 1.0
    backoff_max_s: float = 30.0
    max_retry_time_s: float = 300.0
    max_concurrency: int = 4
    max_response_bytes: int = 8 * 1024 * 1024
    # Whole-try deadline (request sent to body read). read_timeout_s bounds
    # each socket read only, so a server trickling a byte at a time would
    # otherwise hold a call forever.
    total_timeout_s: float = 300.0

    def __post_init__(self) -> None:
        if self.temperature is not None and not 0.0 <= self.temperature <= 2.0:
            raise InputError(f"temperature must be in [0, 2], got {self.temperature}")
        if self.top_p is not None and not 0.0 < self.top_p <= 1.0:
            raise InputError(f"top_p must be in (0, 1], got {self.top_p}")
        if self.max_tokens is not None and self.max_tokens < 1:
            raise InputError(f"max_tokens must be >= 1, got {self.max_tokens}")
        for name in ("connect_timeout_s", "read_timeout_s", "total_timeout_s"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("backoff_base_s", "backoff_max_s", "max_retry_time_s"):
            if getattr(self, name) < 0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.max_retries < 0:
            raise InputError(f"max_retries must be >= 0, got {self.max_retries}")
        if self.max_concurrency < 1:
            raise InputError(f"max_concurrency must be >= 1, got {self.max_concurrency}")
        if self.max_concurrency > MAX_CONCURRENCY:
            raise InputError(f"max_concurrency must be at most {MAX_CONCURRENCY}, got {self.max_concurrency}")
        if self.max_response_bytes < 1024:
            raise InputError(f"max_response_bytes must be >= 1024, got {self.max_response_bytes}")


@dataclass(frozen=True)
class Usage:
    """Token counts reported by the endpoint (None when it reported none)."""

    prompt_tokens: Optional[int] = None
    completion_tokens: Optional[int] = None
    total_tokens: Optional[int] = None

    @classmethod
    def from_response(cls, body: Any) -> "Usage":
        usage = body.get("usage") if isinstance(body, dict) else None
        if not isinstance(usage, dict):
            return cls()

        def _int(key: str) -> Optional[int]:
            v = usage.get(key)
            return v if isinstance(v, int) and not isinstance(v, bool) else None

        return cls(_int("prompt_tokens"), _int("completion_tokens"), _int("total_tokens"))


@dataclass(frozen=True)
class ChatResult:
    """One completed chat call.

    ``text`` is the assistant message; ``latency_s`` the wall time of the
    whole call including retries (0 for a cache hit); ``attempts`` the HTTP
    requests sent; ``cached`` whether it came from the cache;
    ``response_format`` whether the JSON-schema response format was used.
    """

    text: str
    model: str
    usage: Usage
    latency_s: float
    attempts: int
    cached: bool
    finish_reason: Optional[str] = None
    response_format: bool = False
    response: Any = field(default=None, repr=False)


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


class _Secret:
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


def _is_loopback(host: Optional[str]) -> bool:
    if not host:
        return False
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _safe_url(url: str) -> str:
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


def _retry_after_s(value: Optional[str], now: Optional[float] = None) -> Optional[float]:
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


def image_part(png: bytes) -> dict:
    """A chat ``image_url`` content part carrying ``png`` as a base64 data URL."""
    if not isinstance(png, (bytes, bytearray)) or not bytes(png).startswith(_PNG_SIGNATURE):
        raise InputError("VLM images must be PNG bytes")
    data = base64.b64encode(bytes(png)).decode()  # base64 is ASCII, a subset of the default UTF-8
    return {"type": "image_url", "image_url": {"url": f"data:image/png;base64,{data}"}}


def vlm_messages(prompt: str, clean_png: bytes, candidates_png: bytes) -> list:
    """One user message: the prompt text, then the clean map, then the map with numbered candidates."""
    return [
        {
            "role": "user",
            "content": [{"type": "text", "text": prompt}, image_part(clean_png), image_part(candidates_png)],
        }
    ]


VLM_RESPONSE_SCHEMA: Mapping[str, Any] = {
    "type": "json_schema",
    "json_schema": {
        "name": "waypoint_selection",
        "strict": True,
        "schema": {
            "type": "object",
            "properties": {
                "selected_waypoints": {"type": "array", "items": {"type": "integer"}},
                "final_reasoning": {"type": "string"},
            },
            "required": ["selected_waypoints", "final_reasoning"],
            "additionalProperties": False,
        },
    },
}


class ChatClient:
    """A client for one model on one OpenAI-compatible endpoint.

    Build it with :meth:`from_spec` (presets) or directly with a base URL.
    Safe to share between threads; close it (or use ``with``) when done.
    """

    def __init__(
        self,
        *,
        base_url: str,
        model: str,
        provider: str = "custom",
        api_key_env: Optional[str] = None,
        key_required: bool = False,
        settings: ClientSettings = ClientSettings(),
        cache: Optional[ReplyStore] = None,
        session: Optional[requests.Session] = None,
        sleep: Callable[[float], None] = time.sleep,
        limiter: Any = None,
    ) -> None:
        if not isinstance(model, str) or not model:
            raise InputError(f"a model name is needed for provider {provider!r} (use {provider}:MODEL)")
        parts = urlsplit(base_url or "")
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise InputError(f"base URL must be http(s)://host[:port]/path, got {_safe_url(base_url or '')!r}")
        if parts.username or parts.password:
            raise InputError("base URL must not contain a user name or password; use api_key_env")
        try:
            port = parts.port
        except ValueError:
            port = -1
        if port is not None and not 1 <= port <= 65535:
            raise InputError(f"base URL {_safe_url(base_url)!r}: the port is not a number in 1..65535") from None
        if parts.query or parts.fragment:
            # "/chat/completions" would be appended to the query, not the path.
            raise InputError(f"base URL {_safe_url(base_url)!r} must not have a query (?...) or fragment (#...)")
        self.base_url = base_url.rstrip("/")
        self.url = self.base_url + "/chat/completions"
        self.model = model
        self.provider = provider
        self.api_key_env = api_key_env
        self.settings = settings
        self.cache = cache
        self._sleep = sleep

        key = os.environ.get(api_key_env, "").strip() if api_key_env else ""
        if key and not all(" " < c <= "~" for c in key):
            # The key travels in an HTTP header: printable ASCII only (requests
            # would fail mid-call with UnicodeEncodeError). The key is not quoted.
            raise InputError(f"the API key in {api_key_env} has characters other than printable ASCII")
        if key_required and not key:
            raise AuthError(
                f"provider {provider!r} needs an API key: set the environment variable {api_key_env or '(none given)'}"
            )
        self._key: Optional[_Secret] = _Secret(key) if key else None

        self._session = session or requests.Session()
        if _is_loopback(parts.hostname):
            # Local servers never need a proxy, and an HTTP(S)_PROXY from the
            # environment would otherwise capture loopback traffic.
            self._session.trust_env = False
        # What bounds the requests in flight: this client's own semaphore, or a
        # limiter shared wider (a context manager; a cluster-wide
        # distributed.Semaphore per endpoint on Dask, docs/design.md section 13).
        self._semaphore = limiter if limiter is not None else threading.BoundedSemaphore(settings.max_concurrency)
        self._stats_lock = threading.Lock()
        self._stats = {
            "calls": 0,
            "requests": 0,
            "retries": 0,
            "cache_hits": 0,
            "prompt_tokens": 0,
            "completion_tokens": 0,
            "latency_s": 0.0,
        }
        # True once the endpoint answered 400/422 to the JSON-schema response format.
        self._schema_refused = False

    @classmethod
    def from_spec(
        cls,
        spec: "str | ModelSpec",
        *,
        base_url: Optional[str] = None,
        api_key_env: Optional[str] = None,
        settings: ClientSettings = ClientSettings(),
        cache: Optional[ReplyStore] = None,
        session: Optional[requests.Session] = None,
        limiter: Any = None,
    ) -> "ChatClient":
        """A client from ``PROVIDER:MODEL``; ``base_url``/``api_key_env`` override the preset.

        An unknown provider needs ``base_url``. With an explicit
        ``api_key_env`` the key is required to be set.
        """
        ms = parse_model_spec(spec) if isinstance(spec, str) else spec
        preset = PRESETS.get(ms.provider)
        if preset is None and not base_url:
            raise InputError(
                f"unknown provider {ms.provider!r}: known are {', '.join(PRESETS)}; or give the endpoint's base URL"
            )
        key_env = api_key_env or (preset.key_env if preset else None)
        key_required = bool(api_key_env) or bool(preset and preset.key_required and not base_url)
        if not base_url:
            assert preset is not None  # an unknown provider without a base URL was refused above
            base_url = preset.base_url
        return cls(
            base_url=base_url,
            model=ms.model or "",
            provider=ms.provider,
            api_key_env=key_env,
            key_required=key_required,
            settings=settings,
            cache=cache,
            session=session,
            limiter=limiter,
        )

    def __repr__(self) -> str:
        return (
            f"ChatClient(provider={self.provider!r}, model={self.model!r}, "
            f"url={_safe_url(self.url)!r}, api_key_env={self.api_key_env!r})"
        )

    @property
    def stats(self) -> dict:
        """Totals over this client's calls: calls, requests, retries, cache hits, tokens, latency."""
        with self._stats_lock:
            return dict(self._stats)

    def close(self) -> None:
        self._session.close()

    def __enter__(self) -> "ChatClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- calls -----------------------------------------------------------

    def complete(self, prompt: str, *, system: Optional[str] = None) -> ChatResult:
        """The LLM call: one user message (after an optional system message)."""
        messages = [] if system is None else [{"role": "system", "content": system}]
        messages.append({"role": "user", "content": prompt})
        return self.chat(messages)

    def vlm_select(self, prompt: str, clean_png: bytes, candidates_png: bytes) -> ChatResult:
        """The VLM call: prompt + two PNG images, JSON-schema output where the endpoint takes it.

        When the endpoint answers 400 to the request with ``response_format``,
        the same request is sent once without it (the prompt itself asks for
        strict JSON), and later calls on this client skip it.
        """
        messages = vlm_messages(prompt, clean_png, candidates_png)
        if not self._schema_refused:
            try:
                return self.chat(messages, response_format=VLM_RESPONSE_SCHEMA)
            except EndpointError as exc:
                if exc.status not in (400, 422):
                    raise
                log.info(
                    "endpoint %s rejected response_format (HTTP %s); retrying without it",
                    _safe_url(self.url),
                    exc.status,
                )
                self._schema_refused = True
        return self.chat(messages)

    def chat(
        self, messages: Sequence[Mapping[str, Any]], *, response_format: Optional[Mapping[str, Any]] = None
    ) -> ChatResult:
        """Send one chat-completions request (through the cache when there is one)."""
        s = self.settings
        params = {
            "temperature": s.temperature,
            "top_p": s.top_p,
            "max_tokens": s.max_tokens,
            "seed": s.seed,
            "response_format": response_format,
        }
        params = {k: v for k, v in params.items() if v is not None}
        messages = [dict(m) for m in messages]
        # The endpoint is part of the key: one model name on two servers is two
        # models. A replay client names the base URL the replies came from.
        key: Optional[str] = None
        if self.cache is not None:
            key = request_key(self.model, messages, params, base_url=self.base_url)
            hit = self.cache.get(key)  # replay mode raises CacheMiss here, before any network
            if hit is not None:
                response = self._clean(hit.response)  # a row stored before scrubbing existed
                text, finish = self._extract(response, cached_key=key)
                with self._stats_lock:
                    self._stats["calls"] += 1
                    self._stats["cache_hits"] += 1
                return ChatResult(
                    text,
                    self.model,
                    Usage.from_response(response),
                    0.0,
                    0,
                    True,
                    finish,
                    response_format is not None,
                    response,
                )

        body = {"model": self.model, "messages": messages, **params}
        t0 = time.monotonic()
        response, attempts = self._post_with_retries(body)
        latency = time.monotonic() - t0
        text, finish = self._extract(response)
        usage = Usage.from_response(response)
        if self.cache is not None:
            assert key is not None  # computed above whenever there is a cache
            try:
                self.cache.put(key, response, model=self.model)
            except CacheError as exc:
                # The reply is paid for and good: use it. Failing the call here
                # would lose it (and a retry would pay again).
                log.warning(
                    "the cache could not store the reply to request %s... (it is used, not stored): %s",
                    key[:16],
                    " ".join(str(exc).split()),
                )
        with self._stats_lock:
            st = self._stats
            st["calls"] += 1
            st["prompt_tokens"] += usage.prompt_tokens or 0
            st["completion_tokens"] += usage.completion_tokens or 0
            st["latency_s"] += latency
        log.debug(
            "chat %s model=%s attempts=%d latency=%.3fs tokens=%s/%s",
            _safe_url(self.url),
            self.model,
            attempts,
            latency,
            usage.prompt_tokens,
            usage.completion_tokens,
        )
        return ChatResult(
            text, self.model, usage, latency, attempts, False, finish, response_format is not None, response
        )

    # -- internals -------------------------------------------------------

    def _scrub(self, text: str) -> str:
        if self._key is not None and self._key.reveal():
            text = self._key.scrub(text)
        return text

    def _clean(self, response: Any) -> Any:
        """The decoded response with every string made safe to show and store:
        the key (and fragments of it) scrubbed, lone surrogates (a JSON
        ``"\\ud800"``, which UTF-8 cannot encode) replaced. Iterative: the
        depth is whatever the server sent."""

        def fix(text: str) -> str:
            try:
                text.encode()
            except UnicodeEncodeError:
                text = text.encode(errors="surrogatepass").decode(errors="replace")
            return self._scrub(text)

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

    def _headers(self) -> dict:
        headers = {"Accept": "application/json"}  # requests sets Content-Type for json= bodies
        if self._key is not None:
            headers["Authorization"] = "Bearer " + self._key.reveal()
        return headers

    def _post_with_retries(self, body: dict) -> tuple[Any, int]:
        s = self.settings
        deadline = time.monotonic() + s.max_retry_time_s
        attempt = 0
        while True:
            attempt += 1
            try:
                return self._post_once(body, deadline), attempt
            except EndpointError as exc:
                if not exc.retryable or attempt > s.max_retries:
                    raise
                if time.monotonic() >= deadline:
                    raise EndpointTimeout(
                        f"{exc} (giving up: the {s.max_retry_time_s:g} s budget of the whole call is spent)",
                        status=exc.status,
                    ) from None
                wait = getattr(exc, "retry_after_s", None)
                if wait is None:
                    cap = min(s.backoff_max_s, s.backoff_base_s * (2 ** (attempt - 1)))
                    wait = cap / 2 + random.uniform(0, cap / 2)  # "equal jitter"
                if time.monotonic() + wait > deadline:
                    raise EndpointError(
                        f"{exc} (giving up: waiting {wait:.1f} s more would pass the "
                        f"{s.max_retry_time_s:g} s retry budget)",
                        status=exc.status,
                        retryable=True,
                    ) from None
                log.warning(
                    "request to %s failed (%s); retry %d/%d in %.2f s",
                    _safe_url(self.url),
                    exc,
                    attempt,
                    s.max_retries,
                    wait,
                )
                with self._stats_lock:
                    self._stats["retries"] += 1
                self._sleep(wait)

    def _post_once(self, body: dict, call_deadline: Optional[float] = None) -> Any:
        s = self.settings
        where = _safe_url(self.url)
        with self._semaphore:
            with self._stats_lock:
                self._stats["requests"] += 1
            # One try ends by its own deadline and by the whole call's (tries and waits).
            deadline = time.monotonic() + s.total_timeout_s
            if call_deadline is not None:
                deadline = min(deadline, call_deadline)
            left = max(0.001, deadline - time.monotonic())
            try:
                resp = self._post_by(
                    deadline,
                    where,
                    json=body,
                    headers=self._headers(),
                    timeout=(min(s.connect_timeout_s, left), min(s.read_timeout_s, left)),
                    allow_redirects=False,  # never carry the key to another address
                    stream=True,
                )
            except requests.exceptions.ConnectTimeout:
                raise EndpointTimeout(
                    f"connect timeout ({s.connect_timeout_s:g} s) to {where}", retryable=True
                ) from None
            except requests.exceptions.ReadTimeout:
                raise EndpointTimeout(f"read timeout ({s.read_timeout_s:g} s) from {where}", retryable=True) from None
            except requests.exceptions.ConnectionError as exc:
                raise EndpointError(f"cannot connect to {where}: {type(exc).__name__}", retryable=True) from None
            except requests.exceptions.RequestException as exc:
                raise EndpointError(f"request to {where} failed: {type(exc).__name__}") from None
            try:
                raw = self._read_capped(resp, where, deadline)
            finally:
                resp.close()

        status = resp.status_code
        if status == 200:
            try:
                return self._clean(json.loads(raw.decode()))
            except (UnicodeDecodeError, ValueError):
                raise EndpointError(f"{where} answered 200 with a body that is not JSON", status=status) from None
            except RecursionError:  # e.g. "[[[[..." 100 000 deep
                raise EndpointError(f"{where} answered 200 with JSON nested too deeply", status=status) from None
        detail = self._error_detail(raw)
        if 300 <= status < 400:
            target = urlsplit(resp.headers.get("Location", "")).hostname or "?"
            raise EndpointError(
                f"{where} answered HTTP {status} redirecting to host {target}; redirects are not "
                "followed (the key would travel with them): set the base URL to the final address",
                status=status,
            )
        if status in (401, 403):
            raise AuthError(
                f"{where} refused the credentials (HTTP {status}); check the key in "
                f"{self.api_key_env or '(no key variable set)'}{detail}",
                status=status,
            )
        if status == 429 or status >= 500:
            raise EndpointBusy(
                f"{where} answered HTTP {status}{detail}",
                status=status,
                retry_after_s=_retry_after_s(resp.headers.get("Retry-After")),
            )
        raise EndpointError(f"{where} answered HTTP {status}{detail}", status=status)

    def _post_by(self, deadline: float, where: str, **kwargs) -> requests.Response:
        """``session.post`` until the response headers arrive, by ``deadline``.

        requests reads the status line and headers itself, one socket read at
        a time, so a server trickling header bytes never trips the read
        timeout. The request runs in a daemon thread; past the deadline it is
        abandoned (its socket closes when the server gives up or the process
        ends) and the call fails like any other timeout.
        """
        box: dict = {}
        done = threading.Event()

        def send() -> None:
            try:
                box["response"] = self._session.post(self.url, **kwargs)
            except BaseException as exc:  # handed to the caller below
                box["error"] = exc
            finally:
                done.set()

        threading.Thread(target=send, name="mmp-http", daemon=True).start()
        if not done.wait(max(0.0, deadline - time.monotonic())):
            raise EndpointTimeout(
                f"no response headers from {where} by the total deadline "
                f"({self.settings.total_timeout_s:g} s a try, "
                f"{self.settings.max_retry_time_s:g} s the whole call)",
                retryable=True,
            )
        if "error" in box:
            raise box["error"]
        return box["response"]

    def _read_capped(self, resp: requests.Response, where: str, deadline: float) -> bytes:
        """The body, at most ``max_response_bytes`` (decoded), read by ``deadline``."""
        cap = self.settings.max_response_bytes
        total = self.settings.total_timeout_s
        chunks = []
        size = 0
        # urllib3 >= 2: read1 returns after one socket read, so the deadline
        # is checked however slowly the bytes come. (Older urllib3: chunks of
        # iter_content, which a trickle can stretch; the deadline is then
        # checked per chunk only.)
        read1 = getattr(resp.raw, "read1", None)
        pieces = (
            iter(lambda: read1(65536, decode_content=True), b"")
            if read1 is not None
            else resp.iter_content(chunk_size=65536)
        )
        try:
            for chunk in pieces:
                size += len(chunk)
                if size > cap:
                    raise EndpointError(f"response from {where} is larger than {cap} bytes")
                chunks.append(chunk)
                if time.monotonic() > deadline:
                    raise EndpointTimeout(
                        f"response from {where} took longer than the {total:g} s total deadline", retryable=True
                    )
        except (requests.exceptions.RequestException, urllib3.exceptions.HTTPError, OSError) as exc:
            # A read timeout while streaming the body surfaces as ConnectionError
            # (requests) or ReadTimeoutError / ProtocolError (urllib3).
            raise EndpointTimeout(
                f"reading the response from {where} failed: {type(exc).__name__}", retryable=True
            ) from None
        return b"".join(chunks)

    def _error_detail(self, raw: bytes) -> str:
        """A short excerpt of an error body, with the key scrubbed in case the server echoes it."""
        try:
            body = json.loads(raw.decode())
            msg = body.get("error", body) if isinstance(body, dict) else body
            if isinstance(msg, dict):
                msg = msg.get("message", msg)
            text = msg if isinstance(msg, str) else json.dumps(msg, ensure_ascii=False)[:4096]
        except (UnicodeDecodeError, ValueError, RecursionError):
            text = raw[:4096].decode(errors="replace")
        # Scrub first, then cut: a cut could leave a key fragment the scrubber misses.
        text = self._scrub(" ".join(self._scrub(text).split()))
        text = text.encode(errors="replace").decode()[:300]
        return f": {text}" if text else ""

    def _extract(self, response: Any, cached_key: Optional[str] = None) -> tuple[str, Optional[str]]:
        """Text and finish reason of a reply. ``cached_key``: the reply came from
        the cache under this key, so a bad shape is the cache entry's fault, and
        the message says which entry, not the server."""
        if cached_key is None:
            source, damaged = f"response from {_safe_url(self.url)}", ""
        else:
            where = getattr(self.cache, "path", None) or "the response cache"
            source = f"cached reply {cached_key[:16]}... in {where}"
            damaged = " (the cache entry is damaged; delete it or use another cache)"
        try:
            choice = response["choices"][0]
            content = choice["message"].get("content")
        except (KeyError, IndexError, TypeError, AttributeError):
            raise EndpointError(f"{source} has no choices[0].message{damaged}") from None
        if isinstance(content, list):  # some servers return content parts
            # Parts whose text is not a string (wrong-shape JSON) are skipped,
            # not joined (that raised TypeError).
            content = "".join(p["text"] for p in content if isinstance(p, dict) and isinstance(p.get("text"), str))
        if content is None:
            content = ""
        if not isinstance(content, str):
            raise EndpointError(f"{source} has non-text content{damaged}")
        finish = choice.get("finish_reason")  # choice is a JSON object: choice["message"] was read
        return content, finish if isinstance(finish, str) else None
