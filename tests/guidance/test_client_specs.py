"""Model specs to clients, and what a 200 reply is cleaned of before anyone sees it.

``ChatClient.from_spec`` decides which URL, key variable and key rule a
``PROVIDER:MODEL`` gets and hands on the cache, session and limiter; each is
checked by its effect on a real loopback server. ``secrets.Scrubber.reply`` makes every
string of a reply safe to show and store (docs/design.md section 8: no key shown or
stored, no string a JSON writer refuses): the key scrubbed, lone surrogates replaced, at any depth, keys of
objects included.
"""

import json

import pytest
import requests

from mmp_astar.errors import AuthError, InputError
from mmp_astar.guidance.cache import ResponseCache
from mmp_astar.guidance.client import ChatClient, ClientSettings, ModelSpec, Usage, parse_model_spec

from model_server import FakeModelServer, Reply, chat_reply

KEY = "sk-canary-0b7c4e19d2a6f853"
FAST = ClientSettings(connect_timeout_s=2.0, read_timeout_s=2.0, max_retries=0, max_retry_time_s=5.0)


@pytest.mark.parametrize(
    "spec,message",
    [
        ("", "model spec must be PROVIDER or PROVIDER:MODEL, got an empty string"),
        ("   ", "model spec must be PROVIDER or PROVIDER:MODEL, got an empty string"),
        (None, "model spec must be PROVIDER or PROVIDER:MODEL, got an empty string"),
        (":gpt-4o", "model spec ':gpt-4o' has no provider (expected PROVIDER:MODEL)"),
        ("openai:", "model spec 'openai:' has an empty model name"),
    ],
)
def test_refused_model_specs(spec, message):
    with pytest.raises(InputError) as err:
        parse_model_spec(spec)
    assert str(err.value) == message


def test_an_unknown_provider_needs_a_base_url():
    with pytest.raises(InputError) as err:
        ChatClient.from_spec("acme:m1")
    assert str(err.value) == (
        "unknown provider 'acme': known are openai, deepseek, together, groq, openrouter, "
        "gemini, ollama, vllm, llamacpp; or give the endpoint's base URL"
    )


def test_which_specs_need_a_key(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("MMP_TEST_KEY", raising=False)
    with pytest.raises(AuthError, match="OPENAI_API_KEY"):
        ChatClient.from_spec("openai:gpt-4o")  # a hosted preset: its key is required
    local = ChatClient.from_spec("openai:gpt-4o", base_url="http://127.0.0.1:8/v1")  # own endpoint: optional
    assert (local.provider, local.model, local.api_key_env) == ("openai", "gpt-4o", "OPENAI_API_KEY")
    with pytest.raises(AuthError, match="MMP_TEST_KEY"):  # a named variable must be set
        ChatClient.from_spec("ollama:m", api_key_env="MMP_TEST_KEY")
    assert ChatClient.from_spec(ModelSpec("ollama", "m")).url == "http://127.0.0.1:11434/v1/chat/completions"


def test_from_spec_hands_on_cache_session_and_limiter(monkeypatch, tmp_path):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)

    class CountingSession(requests.Session):
        posts = 0

        def post(self, *args, **kwargs):
            CountingSession.posts += 1
            return super().post(*args, **kwargs)

    class CountingLimiter:
        entered = 0

        def __enter__(self):
            CountingLimiter.entered += 1

        def __exit__(self, *exc):
            return False

    with (
        FakeModelServer(responder=lambda req: chat_reply("hello")) as server,
        ResponseCache(str(tmp_path / "c.sqlite")) as cache,
    ):
        client = ChatClient.from_spec(
            "acme:m1",
            base_url=server.base_url,
            api_key_env="MMP_TEST_KEY",
            settings=FAST,
            cache=cache,
            session=CountingSession(),
            limiter=CountingLimiter(),
        )
        first, second = client.complete("hi"), client.complete("hi")
        assert (first.cached, second.cached, len(server.chat_requests)) == (False, True, 1)
        assert server.chat_requests[0].headers["Authorization"] == f"Bearer {KEY}"
    assert (client.provider, CountingSession.posts, CountingLimiter.entered) == ("acme", 1, 1)


# ------------------------------------------------------------------ cleaning replies


def reply_with(content, extra=None):
    body = chat_reply("placeholder").body
    body["choices"][0]["message"]["content"] = content
    body.update(extra or {})
    # A JSON escape the server sends as text: "\ud800" cannot be encoded in UTF-8.
    return Reply(
        200, json.dumps(body).replace("PLACEHOLDER_SURROGATE", "\\ud800"), headers={"Content-Type": "application/json"}
    )


def test_a_lone_surrogate_is_replaced_and_the_reply_cached(monkeypatch, tmp_path):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    with (
        FakeModelServer([reply_with("a PLACEHOLDER_SURROGATE b")]) as server,
        ResponseCache(str(tmp_path / "c.sqlite")) as cache,
    ):
        client = ChatClient(base_url=server.base_url, model="m", api_key_env="MMP_TEST_KEY", settings=FAST, cache=cache)
        got = client.complete("hi")
        again = client.complete("hi")  # from the cache, which stored it
    assert got.text.startswith("a ") and got.text.endswith(" b") and "\ufffd" in got.text
    got.text.encode("utf-8")  # no surrogate left
    assert again.cached and again.text == got.text


def test_the_key_is_scrubbed_everywhere_in_a_reply(monkeypatch):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    extra = {"echo": [{"deep": [f"your key is {KEY}"]}], f"key-{KEY}": 1, "count": 3, "flag": None}
    with FakeModelServer([reply_with(f"use {KEY[:12]} please", extra)]) as server:
        client = ChatClient(base_url=server.base_url, model="m", api_key_env="MMP_TEST_KEY", settings=FAST)
        got = client.complete("hi")
    assert got.text == "use <redacted> please"
    body = got.response
    assert body["echo"] == [{"deep": ["your key is <redacted>"]}]
    assert body["key-<redacted>"] == 1 and body["count"] == 3 and body["flag"] is None
    assert KEY[:8] not in json.dumps(body)


def test_usage_is_read_only_from_an_object():
    assert Usage.from_response({"usage": {"prompt_tokens": 3, "completion_tokens": True}}) == Usage(3, None, None)
    assert Usage.from_response(["usage"]) == Usage() == Usage.from_response({"usage": [1, 2]})


def test_a_cache_hit_is_a_full_result_and_counted(monkeypatch, tmp_path):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    with (
        FakeModelServer([chat_reply("hello", prompt_tokens=5, completion_tokens=2)]) as server,
        ResponseCache(str(tmp_path / "c.sqlite")) as cache,
    ):
        c = ChatClient(base_url=server.base_url, model="m1", api_key_env="MMP_TEST_KEY", settings=FAST, cache=cache)
        miss, hit = c.complete("hi"), c.complete("hi")
        stats = c.stats
    assert (miss.cached, miss.attempts, miss.latency_s > 0) == (False, 1, True)
    assert (
        hit.text,
        hit.model,
        hit.usage,
        hit.latency_s,
        hit.attempts,
        hit.cached,
        hit.finish_reason,
        hit.response_format,
    ) == ("hello", "m1", Usage(5, 2, 7), 0.0, 0, True, "stop", False)
    assert hit.response == miss.response and hit.response["choices"][0]["message"]["content"] == "hello"
    assert (stats["calls"], stats["cache_hits"], stats["requests"]) == (2, 1, 1)
    assert (stats["prompt_tokens"], stats["completion_tokens"]) == (5, 2)  # a hit costs no tokens
