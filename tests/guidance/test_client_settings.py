"""Client settings, request headers and the two ways a call gives up, exactly.

Every setting is refused outside its range with a one-line message and
accepted on its edge; what the client sends is read off a loopback server;
the retry budget's and a broken body's errors are checked by their text,
status and retry flag, against real servers (one of them a raw socket that
closes in the middle of a body).
"""

import socket
import threading

import pytest

from mmp_astar.errors import EndpointError, EndpointTimeout, InputError
from mmp_astar.guidance.client import ChatClient, ClientSettings

from model_server import FakeModelServer, Reply, chat_reply

KEY = "sk-canary-9e1f3a7c5b2d4860"


@pytest.mark.parametrize(
    "field,value,message",
    [
        ("temperature", 2.5, "temperature must be in [0, 2], got 2.5"),
        ("temperature", -0.1, "temperature must be in [0, 2], got -0.1"),
        ("top_p", 0.0, "top_p must be in (0, 1], got 0.0"),
        ("top_p", 1.5, "top_p must be in (0, 1], got 1.5"),
        ("max_tokens", 0, "max_tokens must be >= 1, got 0"),
        ("connect_timeout_s", 0.0, "connect_timeout_s must be > 0, got 0.0"),
        ("read_timeout_s", -1.0, "read_timeout_s must be > 0, got -1.0"),
        ("total_timeout_s", 0.0, "total_timeout_s must be > 0, got 0.0"),
        ("backoff_base_s", -0.5, "backoff_base_s must be >= 0, got -0.5"),
        ("backoff_max_s", -1.0, "backoff_max_s must be >= 0, got -1.0"),
        ("max_retry_time_s", -1.0, "max_retry_time_s must be >= 0, got -1.0"),
        ("max_retries", -1, "max_retries must be >= 0, got -1"),
        ("max_concurrency", 0, "max_concurrency must be >= 1, got 0"),
        # A distributed.Semaphore could not hold more (a 20-digit value: OverflowError on every query).
        ("max_concurrency", 1025, "max_concurrency must be at most 1024, got 1025"),
        ("max_concurrency", 10**20, f"max_concurrency must be at most 1024, got {10**20}"),
        ("max_response_bytes", 1023, "max_response_bytes must be >= 1024, got 1023"),
    ],
)
def test_settings_out_of_range_are_refused(field, value, message):
    with pytest.raises(InputError) as err:
        ClientSettings(**{field: value})
    assert str(err.value) == message


def test_settings_on_their_edges_are_accepted():
    edge = ClientSettings(
        temperature=2.0,
        top_p=1.0,
        max_tokens=1,
        backoff_base_s=0.0,
        backoff_max_s=0.0,
        max_retry_time_s=0.0,
        max_retries=0,
        max_concurrency=1,
        max_response_bytes=1024,
    )
    assert (edge.temperature, edge.top_p, edge.max_tokens, edge.max_concurrency) == (2.0, 1.0, 1, 1)
    assert ClientSettings(temperature=0.0, top_p=None, max_tokens=None).max_tokens is None
    assert ClientSettings(max_concurrency=1024).max_concurrency == 1024


def client(server, monkeypatch, **settings):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    base = dict(connect_timeout_s=2.0, read_timeout_s=2.0, max_retries=0, backoff_base_s=0.0, backoff_max_s=0.0)
    return ChatClient(
        base_url=server.base_url if hasattr(server, "base_url") else server,
        model="m",
        api_key_env="MMP_TEST_KEY",
        settings=ClientSettings(**{**base, **settings}),
    )


def test_what_a_request_carries(monkeypatch):
    with FakeModelServer([chat_reply("ok"), chat_reply("ok")]) as server:
        c = client(server, monkeypatch)
        c.complete("hello", system="be brief")
        c.complete("again")
        first, second = server.chat_requests
    assert first.headers["Content-Type"] == "application/json" and first.headers["Accept"] == "application/json"
    assert first.headers["Authorization"] == f"Bearer {KEY}"
    assert first.json["messages"] == [{"role": "system", "content": "be brief"}, {"role": "user", "content": "hello"}]
    assert second.json["messages"] == [{"role": "user", "content": "again"}]


def test_a_spent_retry_budget_is_named_in_the_error(monkeypatch):
    # Each answer takes 0.5 s; the whole call may take 0.2 s: the first try is
    # cut at the budget, and no second one is started.
    with FakeModelServer(responder=lambda req: Reply(503, {"error": "busy"}, delay_s=0.5)) as server:
        c = client(server, monkeypatch, max_retries=3, max_retry_time_s=0.2)
        with pytest.raises(EndpointTimeout) as err:
            c.complete("hi")
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
        assert len(server.chat_requests) == 1
    assert str(err.value) == (
        f"no response headers from {url} by the total deadline (300 s a try, 0.2 s the "
        "whole call) (giving up: the 0.2 s budget of the whole call is spent)"
    )
    assert err.value.retryable is False


def test_a_body_cut_by_the_server_is_a_retryable_read_failure(monkeypatch):
    """A raw socket server: headers promising 1000 bytes, 20 sent, then close."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(4)
    port = listener.getsockname()[1]

    def serve():
        for _ in range(2):
            conn, _ = listener.accept()
            conn.recv(65536)
            conn.sendall(
                b'HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n{"choices": [{"mess'
            )
            conn.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        c = client(f"http://127.0.0.1:{port}/v1", monkeypatch, max_retries=1, max_retry_time_s=5.0)
        with pytest.raises(EndpointError) as err:
            c.complete("hi")
    finally:
        listener.close()
    url = f"http://127.0.0.1:{port}/v1/chat/completions"
    assert str(err.value) == f"reading the response from {url} failed: ProtocolError"
    assert err.value.retryable is True and c.stats["requests"] == 2  # retried once, as a transient failure


@pytest.mark.parametrize("draw,waits", [("top", [1.0, 2.0, 4.0]), ("bottom", [0.5, 1.0, 2.0])])
def test_backoff_doubles_with_equal_jitter(monkeypatch, caplog, draw, waits):
    """Wait before retry k (k = 1, 2, ...): cap = min(backoff_max, base * 2**(k-1)),
    drawn uniformly from [cap / 2, cap]; here the draw is pinned to either end."""
    import logging

    from mmp_astar.guidance import retry as retry_module

    monkeypatch.setattr(retry_module.random, "uniform", lambda a, b: b if draw == "top" else a)
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    slept = []
    with FakeModelServer([Reply(503, {"error": "busy"})] * 3 + [chat_reply("ok")]) as server:
        c = ChatClient(
            base_url=server.base_url,
            model="m",
            api_key_env="MMP_TEST_KEY",
            sleep=slept.append,
            settings=ClientSettings(max_retries=3, backoff_base_s=1.0, backoff_max_s=30.0, max_retry_time_s=60.0),
        )
        with caplog.at_level(logging.WARNING, logger="mmp_astar.guidance.client"):
            assert c.complete("hi").text == "ok"
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert slept == waits and c.stats["retries"] == 3 and c.stats["requests"] == 4
    assert [r.getMessage() for r in caplog.records] == [
        f"request to {url} failed ({url} answered HTTP 503: busy); retry {k}/3 in {w:.2f} s"
        for k, w in enumerate(waits, 1)
    ]


def test_a_wait_past_the_budget_gives_up_before_sleeping(monkeypatch):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    slept = []
    with FakeModelServer([Reply(503, {"error": "busy"})]) as server:
        c = ChatClient(
            base_url=server.base_url,
            model="m",
            api_key_env="MMP_TEST_KEY",
            sleep=slept.append,
            settings=ClientSettings(max_retries=3, backoff_base_s=20.0, backoff_max_s=30.0, max_retry_time_s=5.0),
        )
        with pytest.raises(EndpointError) as err:
            c.complete("hi")
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert slept == [] and len(server.chat_requests) == 1
    text = str(err.value)
    assert text.startswith(f"{url} answered HTTP 503: busy (giving up: waiting ")
    assert text.endswith(" s more would pass the 5 s retry budget)")
    assert 10.0 <= float(text.split("waiting ")[1].split(" s")[0]) <= 20.0
    assert (err.value.status, err.value.retryable) == (503, True)  # another session may try again


def test_a_large_reply_read_in_many_pieces_is_whole(monkeypatch):
    content = "".join(f"{i:06d}," for i in range(40_000))  # 280 kB: several reads of 64 KiB
    with FakeModelServer([chat_reply(content)]) as server:
        assert client(server, monkeypatch).complete("hi").text == content


@pytest.mark.parametrize(
    "url,shown",
    [
        (
            "https://user:secret@api.example/v1/chat/completions?key=sk-1#frag",
            "https://api.example/v1/chat/completions",
        ),
        ("http://127.0.0.1:8080/v1", "http://127.0.0.1:8080/v1"),
        ("http://127.0.0.1:99999/v1", "http://127.0.0.1:99999/v1"),  # not a port: shown as given
        ("http://[::1]:8000/v1", "http://[::1]:8000/v1"),
        ("file:///tmp/x", "file:///tmp/x"),  # no host
    ],
)
def test_urls_in_messages_lose_user_query_and_fragment(url, shown):
    from mmp_astar.guidance.secrets import safe_url

    assert safe_url(url) == shown
