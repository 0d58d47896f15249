"""The model client against hostile servers on 127.0.0.1 (cases test_client.py
does not already cover): a 50 MB body and a gzip bomb (capped, not read
whole), invalid UTF-8, JSON of the wrong shape, a server that trickles bytes
forever (the total deadline fires), redirects of every kind to another host
(the key does not follow) and 403 (names the key variable, never the key)."""

from __future__ import annotations

import gzip
import socket
import threading
import time

import pytest

from mmp_astar.errors import AuthError, EndpointError, EndpointTimeout, MMPError
from mmp_astar.guidance.client import ChatClient, ClientSettings

from model_server import FakeModelServer, Reply

CANARY = "sk-canary-hostile-51d2e0-DO-NOT-LEAK"
KEY_ENV = "MMP_HOSTILE_KEY"
FAST = ClientSettings(
    connect_timeout_s=2.0,
    read_timeout_s=2.0,
    max_retries=0,
    backoff_base_s=0.01,
    backoff_max_s=0.01,
    max_retry_time_s=5.0,
)


class RawServer:
    """A one-thread TCP server on 127.0.0.1 that reads a request's headers and
    body and hands the socket to ``handler(conn, stats)`` to answer with raw
    bytes however it likes (slowly, hugely, malformed). ``stats['sent']``
    counts the bytes the handler managed to send."""

    def __init__(self, handler):
        self.handler = handler
        self.stats = {"sent": 0, "requests": 0, "headers": []}
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.listen(4)
        self._sock.settimeout(0.2)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self._sock.getsockname()[1]}/v1"

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except OSError:
                continue
            with conn:
                conn.settimeout(5)
                try:
                    data = b""
                    while b"\r\n\r\n" not in data:
                        data += conn.recv(65536)
                    head, _, body = data.partition(b"\r\n\r\n")
                    length = 0
                    for line in head.split(b"\r\n")[1:]:
                        k, _, v = line.partition(b":")
                        if k.strip().lower() == b"content-length":
                            length = int(v)
                    while len(body) < length:
                        body += conn.recv(65536)
                    self.stats["requests"] += 1
                    self.stats["headers"].append(head.decode("latin-1"))
                    self.handler(conn, self.stats, self._stop)
                except OSError:
                    pass  # the client hung up: expected for the capped cases

    def send(self, conn, data: bytes) -> None:
        conn.sendall(data)
        self.stats["sent"] += len(data)

    def __enter__(self) -> "RawServer":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(5)
        self._sock.close()


def client_for(url, monkeypatch, **settings):
    monkeypatch.setenv(KEY_ENV, CANARY)
    opts = {**FAST.__dict__, **settings}
    return ChatClient(
        base_url=url, model="fake-model", api_key_env=KEY_ENV, settings=ClientSettings(**opts), sleep=lambda s: None
    )


def no_canary(exc: BaseException) -> None:
    assert CANARY not in str(exc) and CANARY not in repr(exc)


def test_50mb_body_is_capped_not_read_whole(monkeypatch):
    total = 50 * 1024 * 1024
    block = b"x" * 65536

    def huge(conn, stats, stop):
        conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % total)
        sent = 0
        while sent < total:
            conn.sendall(block)
            sent += len(block)
            stats["sent"] = sent

    with RawServer(huge) as srv:
        client = client_for(srv.base_url, monkeypatch)  # default cap: 8 MiB
        t0 = time.monotonic()
        with pytest.raises(EndpointError, match="larger than") as info:
            client.complete("q")
        assert time.monotonic() - t0 < 10
        time.sleep(0.2)
        # the client stopped reading at the cap: the server could not push the
        # 50 MB (what it sent is the cap plus socket buffers)
        assert srv.stats["sent"] < 24 * 1024 * 1024
    assert not info.value.retryable
    no_canary(info.value)


def test_gzip_bomb_is_capped_after_decoding(monkeypatch):
    bomb = gzip.compress(b"\x00" * (50 * 1024 * 1024), compresslevel=9)  # ~50 KB on the wire
    assert len(bomb) < 200_000
    with FakeModelServer(
        [Reply(200, bomb, {"Content-Encoding": "gzip", "Content-Type": "application/json"})]
    ) as server:
        client = client_for(server.base_url, monkeypatch, max_response_bytes=1024 * 1024)
        with pytest.raises(EndpointError, match="larger than"):
            client.complete("q")


@pytest.mark.parametrize(
    "status,body",
    [
        (200, b'{"choices": [{"message": {"content": "\xff\xfe caf\xe9"}}]}'),
        (200, b"\xc3\x28\xa0\xa1"),
    ],
)
def test_invalid_utf8_body(monkeypatch, status, body):
    with FakeModelServer([Reply(status, body)]) as server:
        client = client_for(server.base_url, monkeypatch)
        with pytest.raises(EndpointError, match="not JSON") as info:
            client.complete("q")
        no_canary(info.value)


def test_invalid_utf8_error_body_is_reported_readably(monkeypatch):
    with FakeModelServer([Reply(500, b"boom \xff\xfe\xfd " + CANARY.encode())]) as server:
        client = client_for(server.base_url, monkeypatch)
        with pytest.raises(EndpointError, match="HTTP 500") as info:
            client.complete("q")
        assert "boom" in str(info.value)
        no_canary(info.value)  # an echoed key is scrubbed from the excerpt


@pytest.mark.parametrize(
    "body",
    [
        [],
        [{"choices": []}],
        "just a string",
        42,
        None,
        {"choices": "nope"},
        {"choices": [None]},
        {"choices": [[1, 2]]},
        {"choices": [{"message": "text instead of an object"}]},
        {"choices": [{"message": {"content": {"nested": "object"}}}]},
        {"choices": [{"message": {"content": [{"text": 5}, {"text": None}, "raw", 7]}}]},
        {"choices": [{"message": {"content": "ok"}, "finish_reason": ["x"]}], "usage": "lots"},
        {"choices": [{"message": {"content": "ok"}}], "usage": {"prompt_tokens": "7", "completion_tokens": True}},
    ],
)
def test_wrong_shape_json_is_endpoint_error_or_text(monkeypatch, body):
    import json

    with FakeModelServer([Reply(200, json.dumps(body).encode(), {"Content-Type": "application/json"})]) as server:
        client = client_for(server.base_url, monkeypatch)
        try:
            result = client.complete("q")
        except EndpointError as exc:
            no_canary(exc)
            return
        except Exception as exc:  # anything else is a bug
            raise AssertionError(f"{type(exc).__name__}: {exc}") from exc
        assert isinstance(result.text, str)
        assert result.usage.prompt_tokens is None or isinstance(result.usage.prompt_tokens, int)
        assert result.finish_reason is None or isinstance(result.finish_reason, str)


def assert_total_deadline_ends(trickle, monkeypatch):
    """A 1 s whole-request deadline ends a call to a server that trickles
    bytes (at least 5 sent) well inside each socket read timeout."""
    with RawServer(trickle) as srv:
        client = client_for(srv.base_url, monkeypatch, total_timeout_s=1.0)
        t0 = time.monotonic()
        with pytest.raises(EndpointTimeout, match="total deadline") as info:
            client.complete("q")
        assert 0.9 < time.monotonic() - t0 < 3.0
        assert srv.stats["sent"] >= 5  # it really was trickling
    assert info.value.retryable
    no_canary(info.value)


def test_trickling_server_hits_the_total_deadline(monkeypatch):
    # One byte every 50 ms: each socket read succeeds well inside the 2 s read
    # timeout, so only a whole-request deadline can end the call.
    def trickle(conn, stats, stop):
        conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 1000000000\r\n\r\n{")
        while not stop.is_set():
            conn.sendall(b" ")
            stats["sent"] += 1
            time.sleep(0.05)

    assert_total_deadline_ends(trickle, monkeypatch)


def test_server_trickling_headers_hits_the_total_deadline(monkeypatch):
    # Header lines one byte every 50 ms: the body phase is never reached.
    def trickle(conn, stats, stop):
        conn.sendall(b"HTTP/1.1 200 OK\r\nX-Slow: ")
        while not stop.is_set() and stats["sent"] < 200:  # gives up after ~10 s: a regression fails, not hangs
            conn.sendall(b"a")
            stats["sent"] += 1
            time.sleep(0.05)

    assert_total_deadline_ends(trickle, monkeypatch)


def test_trickle_with_retries_stays_bounded(monkeypatch):
    def trickle(conn, stats, stop):
        conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 100000\r\n\r\n")
        while not stop.is_set():
            conn.sendall(b"x")
            time.sleep(0.05)

    with RawServer(trickle) as srv:
        client = client_for(srv.base_url, monkeypatch, total_timeout_s=0.5, max_retries=2)
        t0 = time.monotonic()
        with pytest.raises(EndpointTimeout):
            client.complete("q")
        assert time.monotonic() - t0 < 4.0
        assert srv.stats["requests"] == 3


@pytest.mark.parametrize("status", [301, 302, 303, 308])
def test_redirect_to_another_host_is_not_followed(monkeypatch, status):
    with FakeModelServer() as other, FakeModelServer() as server:
        server.push(Reply(status, "", {"Location": f"http://localhost:{other.port}/v1/chat/completions"}))
        client = client_for(server.base_url, monkeypatch)
        with pytest.raises(EndpointError, match="redirect") as info:
            client.complete("q")
        assert info.value.status == status
        assert other.requests == []  # nothing (and no key) reached the other host
        assert server.chat_requests[0].headers["Authorization"] == f"Bearer {CANARY}"
        no_canary(info.value)


def test_403_names_the_variable_never_the_key(monkeypatch):
    echo = Reply(403, {"error": {"message": f"key {CANARY} is not allowed here"}})
    with FakeModelServer([echo]) as server:
        client = client_for(server.base_url, monkeypatch)
        with pytest.raises(AuthError) as info:
            client.complete("q")
    assert info.value.status == 403 and not info.value.retryable
    assert KEY_ENV in str(info.value) and "403" in str(info.value)
    no_canary(info.value)
    assert isinstance(info.value, MMPError)
