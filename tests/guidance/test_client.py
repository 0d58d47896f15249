"""The chat-completions client against a scripted server on 127.0.0.1 (no other network)."""

from __future__ import annotations

import base64
import email.utils
import io
import logging
import threading
import time

import pytest
from PIL import Image

from mmp_astar.errors import (
    AuthError,
    CacheMiss,
    EndpointBusy,
    EndpointError,
    EndpointTimeout,
    InputError,
    ModelOutputError,
)
from mmp_astar.guidance.cache import ResponseCache
from mmp_astar.guidance.client import PRESETS, ChatClient, ClientSettings, parse_model_spec
from mmp_astar.guidance.parsing import parse_llm_waypoints, parse_vlm_selection
from mmp_astar.guidance.retry import retry_after_s

from model_server import FakeModelServer, Reply, chat_reply, has_images, refused_url

CANARY = "sk-canary-7f3a9c1e-DO-NOT-LEAK"
FAST = ClientSettings(
    connect_timeout_s=2.0,
    read_timeout_s=2.0,
    max_retries=3,
    backoff_base_s=0.01,
    backoff_max_s=0.05,
    max_retry_time_s=5.0,
)


def png(color=(255, 255, 255), size=(8, 6)) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", size, color).save(buf, format="PNG")
    return buf.getvalue()


@pytest.fixture
def server():
    with FakeModelServer() as s:
        yield s


def make_client(server, monkeypatch, settings=FAST, **kw):
    monkeypatch.setenv("MMP_TEST_KEY", CANARY)
    waits = []
    client = ChatClient(
        base_url=server.base_url,
        model="fake-model",
        api_key_env="MMP_TEST_KEY",
        settings=settings,
        sleep=waits.append,
        **kw,
    )
    return client, waits


# ----------------------------------------------------------------- specs, presets


def test_parse_model_spec():
    assert parse_model_spec("openai:gpt-4o-mini") == parse_model_spec(" OpenAI:gpt-4o-mini ")
    spec = parse_model_spec("ollama:qwen2.5:7b")
    assert (spec.provider, spec.model) == ("ollama", "qwen2.5:7b")
    assert parse_model_spec("coarse").model is None
    assert str(parse_model_spec("openrouter:meta-llama/llama-3.3-70b-instruct")).startswith("openrouter:")
    for bad in ("", ":gpt", "openai:"):
        with pytest.raises(InputError):
            parse_model_spec(bad)


def test_presets(monkeypatch):
    assert set(PRESETS) == {
        "openai",
        "deepseek",
        "together",
        "groq",
        "openrouter",
        "gemini",
        "ollama",
        "vllm",
        "llamacpp",
    }
    for name in ("ollama", "vllm", "llamacpp"):
        assert PRESETS[name].base_url.startswith("http://127.0.0.1:")
        client = ChatClient.from_spec(f"{name}:m")  # no key needed
        assert client.url == PRESETS[name].base_url + "/chat/completions"
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    with pytest.raises(AuthError, match="OPENAI_API_KEY"):
        ChatClient.from_spec("openai:gpt-4o-mini")
    with pytest.raises(InputError, match="unknown provider"):
        ChatClient.from_spec("nosuch:model")
    with pytest.raises(InputError):
        ChatClient.from_spec("ollama")  # no model
    custom = ChatClient.from_spec("mylab:m", base_url="http://127.0.0.1:9/v1/")
    assert custom.url == "http://127.0.0.1:9/v1/chat/completions"
    with pytest.raises(InputError):
        ChatClient(base_url="ftp://x/v1", model="m")
    with pytest.raises(InputError):
        ClientSettings(temperature=3.0)
    with pytest.raises(InputError):
        ClientSettings(read_timeout_s=0)


def test_retry_after_parsing():
    now = 1_700_000_000.0
    assert retry_after_s("3") == 3.0
    assert retry_after_s(" 0.5 ") == 0.5
    assert retry_after_s(email.utils.formatdate(now + 7, usegmt=True), now=now) == pytest.approx(7, abs=1)
    assert retry_after_s(email.utils.formatdate(now - 60, usegmt=True), now=now) == 0.0
    assert retry_after_s("soon") is None
    assert retry_after_s(None) is None


# ----------------------------------------------------------------- LLM requests


def test_success_request_shape(server, monkeypatch):
    # A proxy in the environment must not capture loopback traffic.
    monkeypatch.setenv("HTTP_PROXY", "http://127.0.0.1:9")
    monkeypatch.setenv("http_proxy", "http://127.0.0.1:9")
    server.push(
        chat_reply(
            "Thought: go around.\nGenerated Path: [[1, 1], [5, 2], [9, 9]]", prompt_tokens=120, completion_tokens=30
        )
    )
    client, waits = make_client(
        server,
        monkeypatch,
        settings=ClientSettings(temperature=0.2, top_p=0.9, max_tokens=256, seed=7, read_timeout_s=2),
    )
    result = client.complete("Start Point: [1, 1]", system="You plan paths.")
    req = server.chat_requests[0]
    assert req.path == "/v1/chat/completions"
    assert req.headers["Authorization"] == f"Bearer {CANARY}"
    assert req.headers["Content-Type"] == "application/json"
    assert req.json == {
        "model": "fake-model",
        "messages": [
            {"role": "system", "content": "You plan paths."},
            {"role": "user", "content": "Start Point: [1, 1]"},
        ],
        "temperature": 0.2,
        "top_p": 0.9,
        "max_tokens": 256,
        "seed": 7,
    }
    assert result.attempts == 1 and not result.cached and waits == []
    assert (result.usage.prompt_tokens, result.usage.completion_tokens, result.usage.total_tokens) == (120, 30, 150)
    assert result.latency_s > 0
    assert result.finish_reason == "stop"
    assert parse_llm_waypoints(result.text).points == [(1, 1), (5, 2), (9, 9)]
    assert client.stats["prompt_tokens"] == 120 and client.stats["requests"] == 1


def test_no_key_no_authorization_header(server):
    server.push(chat_reply("ok"))
    client = ChatClient(base_url=server.base_url, model="m", settings=FAST)
    client.complete("hi")
    assert "Authorization" not in server.chat_requests[0].headers


def test_prose_around_answer_and_malformed_content(server, monkeypatch):
    server.push(
        chat_reply("Let me think.\n```\nGenerated Path: [(2, 2), (7.6, 3.2)]\n```\nDone!"),
        chat_reply("I am not able to help with that."),
    )
    client, _ = make_client(server, monkeypatch)
    assert parse_llm_waypoints(client.complete("q").text).points == [(2, 2), (8, 3)]
    with pytest.raises(ModelOutputError):
        parse_llm_waypoints(client.complete("q").text)


@pytest.mark.parametrize(
    "reply",
    [
        Reply(200, "<html>not json</html>"),
        Reply(200, {"object": "chat.completion", "choices": []}),
        Reply(200, {"choices": [{"message": {"content": 42}}]}),
    ],
)
def test_malformed_body_is_endpoint_error(server, monkeypatch, reply):
    server.push(reply)
    client, waits = make_client(server, monkeypatch)
    with pytest.raises(EndpointError) as info:
        client.complete("q")
    assert not info.value.retryable
    assert len(server.chat_requests) == 1 and waits == []


def test_429_honours_retry_after(server, monkeypatch):
    server.push(
        Reply(429, {"error": {"message": "rate limited"}}, {"Retry-After": "3"}), chat_reply("Generated Path: [[1, 1]]")
    )
    client, waits = make_client(
        server,
        monkeypatch,
        settings=ClientSettings(
            max_retries=2, backoff_base_s=0.01, backoff_max_s=0.05, max_retry_time_s=10, read_timeout_s=2
        ),
    )
    result = client.complete("q")
    assert waits == [3.0]  # the server's value, not the (much smaller) backoff
    assert result.attempts == 2 and len(server.chat_requests) == 2
    assert client.stats["retries"] == 1


def test_retry_after_beyond_budget_gives_up(server, monkeypatch):
    server.push(Reply(429, {"error": {"message": "slow down"}}, {"Retry-After": "120"}))
    client, waits = make_client(server, monkeypatch)  # 5 s budget
    with pytest.raises(EndpointError, match="retry budget") as info:
        client.complete("q")
    assert info.value.status == 429 and waits == []


def test_500_then_success_with_backoff(server, monkeypatch):
    server.push(
        Reply(500, {"error": {"message": "boom"}}),
        Reply(502, "bad gateway"),
        chat_reply("Generated Path: [[3, 3], [4, 4]]"),
    )
    client, waits = make_client(server, monkeypatch)
    result = client.complete("q")
    assert result.attempts == 3
    assert len(waits) == 2
    # equal jitter: between half and all of base * 2^(n-1), capped at backoff_max
    assert 0.005 <= waits[0] <= 0.01 and 0.01 <= waits[1] <= 0.02


def test_retries_exhausted(server, monkeypatch):
    server.push(*[Reply(503, {"error": {"message": "overloaded"}}) for _ in range(4)])
    client, waits = make_client(server, monkeypatch)
    with pytest.raises(EndpointBusy) as info:
        client.complete("q")
    assert info.value.status == 503 and info.value.retryable
    assert len(server.chat_requests) == 4 and len(waits) == 3


def test_read_timeout(server, monkeypatch):
    server.push(Reply(delay_s=1.5, body=chat_reply("late").body))
    settings = ClientSettings(read_timeout_s=0.2, max_retries=0, backoff_base_s=0.01)
    client, _ = make_client(server, monkeypatch, settings=settings)
    t0 = time.monotonic()
    with pytest.raises(EndpointTimeout) as info:
        client.complete("q")
    assert time.monotonic() - t0 < 1.2
    assert info.value.retryable
    # with one retry the hang is survived
    server.push(Reply(delay_s=1.5, body=chat_reply("late").body), chat_reply("Generated Path: [[1, 2]]"))
    client2, waits = make_client(
        server,
        monkeypatch,
        settings=ClientSettings(read_timeout_s=0.2, max_retries=1, backoff_base_s=0.01, backoff_max_s=0.01),
    )
    assert client2.complete("q").text == "Generated Path: [[1, 2]]"
    assert len(waits) == 1 and len(server.chat_requests) == 3


def test_connection_refused_is_retryable_error(monkeypatch):
    with refused_url() as url:
        client = ChatClient(
            base_url=url,
            model="m",
            settings=ClientSettings(max_retries=1, backoff_base_s=0.01, backoff_max_s=0.01, connect_timeout_s=1),
            sleep=lambda s: None,
        )
        with pytest.raises(EndpointError) as info:
            client.complete("q")
    assert info.value.retryable and info.value.status is None


def test_auth_error_and_400_not_retried(server, monkeypatch):
    server.push(Reply(401, {"error": {"message": "bad key"}}), Reply(400, {"error": {"message": "bad param"}}))
    client, waits = make_client(server, monkeypatch)
    with pytest.raises(AuthError, match="MMP_TEST_KEY"):
        client.complete("q")
    with pytest.raises(EndpointError, match="bad param") as info:
        client.complete("q")
    assert info.value.status == 400 and not info.value.retryable
    assert waits == [] and len(server.chat_requests) == 2


def test_redirect_not_followed(monkeypatch):
    with FakeModelServer() as other, FakeModelServer() as server:
        # a different host name for the same loopback: requests would strip the
        # header on a host change, but we refuse to follow at all
        server.push(Reply(307, "", {"Location": f"http://localhost:{other.port}/v1/chat/completions"}))
        client, _ = make_client(server, monkeypatch)
        with pytest.raises(EndpointError, match="redirect"):
            client.complete("q")
        assert other.requests == []


def test_response_size_cap(server, monkeypatch):
    server.push(chat_reply("x" * 50_000))
    client, _ = make_client(server, monkeypatch, settings=ClientSettings(max_response_bytes=10_000))
    with pytest.raises(EndpointError, match="larger than"):
        client.complete("q")


def test_concurrency_limit_shared_by_threads(monkeypatch):
    active = {"now": 0, "max": 0}
    lock = threading.Lock()

    def responder(req):
        with lock:
            active["now"] += 1
            active["max"] = max(active["max"], active["now"])
        time.sleep(0.15)
        with lock:
            active["now"] -= 1
        return chat_reply("ok")

    with FakeModelServer(responder=responder) as server:
        client, _ = make_client(server, monkeypatch, settings=ClientSettings(max_concurrency=2, read_timeout_s=5))
        threads = [threading.Thread(target=client.complete, args=(f"q{i}",)) for i in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert len(server.chat_requests) == 6
    assert active["max"] == 2


# ----------------------------------------------------------------- VLM requests


def test_vlm_request_images_and_schema(server, monkeypatch):
    server.push(chat_reply('{"selected_waypoints": [2], "final_reasoning": "open"}'))
    client, _ = make_client(server, monkeypatch)
    clean, marked = png((255, 255, 255)), png((0, 0, 255), (10, 4))
    result = client.vlm_select("Pick waypoints.", clean, marked)
    req = server.chat_requests[0]
    assert has_images(req)
    (message,) = req.json["messages"]
    assert message["role"] == "user"
    text, img1, img2 = message["content"]
    assert text == {"type": "text", "text": "Pick waypoints."}
    sizes = []
    for part in (img1, img2):
        assert part["type"] == "image_url"
        url = part["image_url"]["url"]
        assert url.startswith("data:image/png;base64,")
        raw = base64.b64decode(url.split(",", 1)[1], validate=True)
        with Image.open(io.BytesIO(raw)) as im:
            assert im.format == "PNG"
            sizes.append(im.size)
    assert sizes == [(8, 6), (10, 4)]
    fmt = req.json["response_format"]
    assert fmt["type"] == "json_schema"
    assert set(fmt["json_schema"]["schema"]["required"]) == {"selected_waypoints", "final_reasoning"}
    assert result.response_format
    assert parse_vlm_selection(result.text, 3).ids == [2]
    with pytest.raises(InputError):
        client.vlm_select("x", b"GIF89a....", marked)


def test_vlm_falls_back_without_response_format(server, monkeypatch):
    server.push(
        Reply(400, {"error": {"message": "response_format json_schema is not supported"}}),
        chat_reply('Sure: {"selected-waypoints": [1, 3]}'),
        chat_reply('{"selected_waypoints": []}'),
    )
    client, _ = make_client(server, monkeypatch)
    result = client.vlm_select("Pick.", png(), png())
    assert not result.response_format
    assert parse_vlm_selection(result.text, 3).ids == [1, 3]
    first, second = server.chat_requests
    assert "response_format" in first.json and "response_format" not in second.json
    client.vlm_select("Pick.", png(), png())  # the endpoint is known not to take it now
    assert "response_format" not in server.chat_requests[2].json


# ----------------------------------------------------------------- cache


def test_cache_rw_and_replay(server, monkeypatch, tmp_path):
    path = tmp_path / "cache.sqlite"
    server.push(chat_reply("Generated Path: [[1, 1], [2, 2]]"))
    with ResponseCache(path, "rw") as cache:
        client, _ = make_client(server, monkeypatch, cache=cache)
        first = client.complete("q")
        second = client.complete("q")
        assert not first.cached and second.cached
        assert second.text == first.text and second.usage == first.usage
        assert len(server.chat_requests) == 1
    # replay: served from the cache alone; a miss is an error before any request
    with ResponseCache(path, "replay") as cache:
        client = ChatClient(base_url=server.base_url + "/", model="fake-model", settings=FAST, cache=cache)
        assert client.complete("q").text == "Generated Path: [[1, 1], [2, 2]]"
        with pytest.raises(CacheMiss):
            client.complete("another prompt")
        # the key names the endpoint: the same model name elsewhere is not this reply
        for other in ("http://localhost:9/other/v1", server.base_url.replace("/v1", "/v2")):
            with pytest.raises(CacheMiss):
                ChatClient(base_url=other, model="fake-model", settings=FAST, cache=cache).complete("q")
    assert len(server.chat_requests) == 1


# ----------------------------------------------------------------- the key never leaks


def test_canary_key_never_leaks(monkeypatch, tmp_path, caplog):
    caplog.set_level(logging.DEBUG)
    path = tmp_path / "cache.sqlite"

    def echo_auth(req):
        # a hostile or buggy server that echoes the Authorization header back
        return Reply(401, {"error": {"message": f"invalid key {req.headers.get('Authorization')}"}})

    messages = []
    with FakeModelServer(
        [Reply(500, {"error": {"message": "oops"}}), chat_reply("Generated Path: [[1, 1]]")], responder=echo_auth
    ) as server:
        with ResponseCache(path, "rw") as cache:
            client, _ = make_client(server, monkeypatch, cache=cache)
            result = client.complete("q")  # 500 (logged retry) then success, cached
            for _ in range(2):
                try:
                    client.complete("different prompt")
                except AuthError as exc:
                    messages += [str(exc), repr(exc)]
            try:
                client.vlm_select("p", png(), png())
            except EndpointError as exc:
                messages += [str(exc), repr(exc)]
            messages += [repr(client), str(client.__dict__), repr(result), repr(cache)]
        assert server.chat_requests[0].headers["Authorization"] == f"Bearer {CANARY}"  # it was sent
    assert len(messages) >= 6
    for text in messages + [caplog.text]:
        assert CANARY not in text
    assert "retry" in caplog.text  # the retry was logged, without the key
    assert CANARY.encode() not in path.read_bytes()
    for suffix in ("-wal", "-shm"):
        extra = tmp_path / ("cache.sqlite" + suffix)
        if extra.exists():
            assert CANARY.encode() not in extra.read_bytes()
