"""How one HTTP try fails, message by message (transport.Transport.post).

Each failure a run reports in its rows is produced for real on loopback: a
closed port, a server that answers too late, 200 bodies that are not JSON
or nest too deep, redirects (never followed: the key would go along), a
refused key with no key variable, and a body that stalls after its headers.
"""

import socket
import threading
import time

import pytest

from mmp_astar.errors import AuthError, EndpointError, EndpointTimeout
from mmp_astar.guidance.client import ChatClient, ClientSettings

from model_server import FakeModelServer, Reply, refused_port

KEY = "sk-canary-3c8a1e6f0d4b2957"


def make(base_url, monkeypatch, key=True, **settings):
    if key:
        monkeypatch.setenv("MMP_TEST_KEY", KEY)
    base = dict(connect_timeout_s=2.0, read_timeout_s=2.0, max_retries=0)
    return ChatClient(
        base_url=base_url,
        model="m",
        api_key_env="MMP_TEST_KEY" if key else None,
        settings=ClientSettings(**{**base, **settings}),
    )


def fails(client):
    with pytest.raises(EndpointError) as err:
        client.complete("hi")
    return err.value


def test_a_closed_port(monkeypatch):
    with refused_port() as port:  # nothing listens there
        err = fails(make(f"http://127.0.0.1:{port}/v1", monkeypatch))
    assert str(err) == f"cannot connect to http://127.0.0.1:{port}/v1/chat/completions: ConnectionError"
    assert err.retryable is True and not isinstance(err, EndpointTimeout)


def test_headers_later_than_the_read_timeout(monkeypatch):
    with FakeModelServer([Reply(200, {"choices": []}, delay_s=1.0)]) as server:
        err = fails(make(server.base_url, monkeypatch, read_timeout_s=0.2))
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert isinstance(err, EndpointTimeout) and err.retryable is True
    assert str(err) == f"read timeout (0.2 s) from {url}"


@pytest.mark.parametrize(
    "body,problem",
    [
        (b"<html>ok</html>", "with a body that is not JSON"),
        (b"\xff\xfe", "with a body that is not JSON"),
        (b"[" * 100_000, "with JSON nested too deeply"),
    ],
)
def test_a_200_that_is_not_a_reply(monkeypatch, body, problem):
    with FakeModelServer([Reply(200, body)]) as server:
        err = fails(make(server.base_url, monkeypatch))
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert str(err) == f"{url} answered 200 {problem}" and err.status == 200


@pytest.mark.parametrize(
    "status,location,host",
    [
        (300, "http://mirror.example/v1", "mirror.example"),
        (307, "https://evil.example:8443/x", "evil.example"),
        (308, None, "?"),
    ],
)
def test_redirects_are_refused_not_followed(monkeypatch, status, location, host):
    headers = {"Location": location} if location else {}
    with FakeModelServer([Reply(status, b"", headers=headers)]) as server:
        err = fails(make(server.base_url, monkeypatch))
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
        assert len(server.requests) == 1  # nothing went to the Location
    assert str(err) == (
        f"{url} answered HTTP {status} redirecting to host {host}; redirects are not followed "
        "(the key would travel with them): set the base URL to the final address"
    )
    assert err.status == status


def test_a_refused_key_with_no_key_variable(monkeypatch):
    with FakeModelServer([Reply(401, {"error": {"message": "key required"}})]) as server:
        with pytest.raises(AuthError) as err:
            make(server.base_url, monkeypatch, key=False).complete("hi")
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert str(err.value) == (
        f"{url} refused the credentials (HTTP 401); check the key in (no key variable set): key required"
    )


def test_a_body_that_stalls_is_cut_at_the_total_deadline(monkeypatch):
    """Headers at once, then silence: each socket read waits no longer than
    what is left of the try (0.3 s here), not the 5 s read timeout."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    release = threading.Event()

    def serve():
        conn, _ = listener.accept()
        conn.recv(65536)
        conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{")
        release.wait(10)
        conn.close()

    threading.Thread(target=serve, daemon=True).start()
    client = make(f"http://127.0.0.1:{port}/v1", monkeypatch, read_timeout_s=5.0, total_timeout_s=0.3)
    t0 = time.monotonic()
    try:
        err = fails(client)
    finally:
        release.set()
        listener.close()
    assert isinstance(err, EndpointTimeout) and err.retryable is True
    assert time.monotonic() - t0 < 2.5  # the deadline, not the read timeout, ended the try
