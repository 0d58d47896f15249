"""A scripted fake OpenAI-compatible model server on 127.0.0.1, for tests.

It runs ``http.server`` in a background thread on a free loopback port,
records every request it receives, and answers ``POST /v1/chat/completions``
from a script of responses (status, headers, body, delay before answering).
``GET /v1/models`` lists the ``models`` given (404 without them, as a server
without the route). Any other path gets 404. Nothing leaves the machine.

Usage::

    from model_server import FakeModelServer, Reply, chat_reply

    with FakeModelServer([chat_reply("Generated Path: [[1, 1], [5, 5]]")]) as server:
        client = ChatClient(base_url=server.base_url, model="fake")
        client.complete("...")
        req = server.requests[0]           # RecordedRequest
        req.path, req.headers["Authorization"], req.json["messages"]

Script entries are :class:`Reply` objects used one per request, in order.
When the script runs out, ``responder`` (a function ``RecordedRequest ->
Reply``) answers, or, without one, a 500 "script exhausted" reply. A
responder alone (no script) lets a test answer by content, e.g. VLM requests
(with image parts) differently from LLM ones.
"""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Callable, Iterable, Optional

__all__ = ["Reply", "RecordedRequest", "FakeModelServer", "chat_reply", "has_images", "refused_port", "refused_url"]


@dataclass
class Reply:
    """One scripted answer. ``body``: dict/list (sent as JSON), str or bytes; ``delay_s`` before the headers."""

    status: int = 200
    body: Any = None
    headers: dict = field(default_factory=dict)
    delay_s: float = 0.0


def chat_reply(
    content: str,
    *,
    prompt_tokens: int = 11,
    completion_tokens: int = 7,
    model: str = "fake-model",
    finish_reason: str = "stop",
) -> Reply:
    """A 200 chat-completions reply whose assistant message is ``content``."""
    return Reply(
        body={
            "id": "chatcmpl-fake",
            "object": "chat.completion",
            "created": 0,
            "model": model,
            "choices": [
                {"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": finish_reason}
            ],
            "usage": {
                "prompt_tokens": prompt_tokens,
                "completion_tokens": completion_tokens,
                "total_tokens": prompt_tokens + completion_tokens,
            },
        }
    )


@dataclass
class RecordedRequest:
    """A request as the server saw it. ``json`` is the parsed body, or None if it was not JSON."""

    method: str
    path: str
    headers: dict
    body: bytes
    json: Any


def has_images(request: RecordedRequest) -> bool:
    """True when a chat request carries image_url parts (a VLM request)."""
    try:
        for message in request.json["messages"]:
            content = message.get("content")
            if isinstance(content, list) and any(p.get("type") == "image_url" for p in content):
                return True
    except (TypeError, KeyError, AttributeError):
        pass
    return False


class FakeModelServer:
    """The server. Use as a context manager, or call :meth:`start` and :meth:`stop`."""

    def __init__(
        self,
        script: Iterable[Reply] = (),
        responder: Optional[Callable[[RecordedRequest], Reply]] = None,
        models: Optional[Iterable[str]] = None,
    ) -> None:
        self._script = list(script)
        self._responder = responder
        # GET /v1/models lists these ids (an OpenAI-style listing); None: 404, as a server without the route.
        self._models = None if models is None else list(models)
        self._lock = threading.Lock()
        self.requests: list[RecordedRequest] = []
        self._httpd: Optional[ThreadingHTTPServer] = None
        self._thread: Optional[threading.Thread] = None

    # -- lifecycle -------------------------------------------------------

    def start(self) -> "FakeModelServer":
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: Any) -> None:  # keep test output quiet
                pass

            def do_POST(self) -> None:
                server._handle(self)

            def do_GET(self) -> None:
                server._handle(self)

        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._httpd.daemon_threads = True
        self._httpd.block_on_close = False  # a handler still sleeping in a "hang" must not block stop()
        self._thread = threading.Thread(
            target=self._httpd.serve_forever, kwargs={"poll_interval": 0.02}, name="fake-model-server", daemon=True
        )
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None

    def __enter__(self) -> "FakeModelServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- addresses and script ---------------------------------------------

    @property
    def port(self) -> int:
        assert self._httpd is not None, "server not started"
        return self._httpd.server_address[1]

    @property
    def base_url(self) -> str:
        """``http://127.0.0.1:PORT/v1``: what a client's base URL should be."""
        return f"http://127.0.0.1:{self.port}/v1"

    def push(self, *replies: Reply) -> None:
        """Append replies to the script."""
        with self._lock:
            self._script.extend(replies)

    @property
    def chat_requests(self) -> list:
        """The recorded POSTs to /v1/chat/completions."""
        with self._lock:
            return [r for r in self.requests if r.method == "POST" and r.path == "/v1/chat/completions"]

    # -- handling ----------------------------------------------------------

    def _handle(self, h: BaseHTTPRequestHandler) -> None:
        length = int(h.headers.get("Content-Length") or 0)
        raw = h.rfile.read(length) if length else b""
        try:
            parsed = json.loads(raw.decode("utf-8")) if raw else None
        except (UnicodeDecodeError, ValueError):
            parsed = None
        req = RecordedRequest(h.command, h.path, dict(h.headers.items()), raw, parsed)
        with self._lock:
            self.requests.append(req)
            if h.command == "GET" and h.path == "/v1/models" and self._models is not None:
                listing = [{"id": m, "object": "model", "owned_by": "fake"} for m in self._models]
                reply = Reply(200, {"object": "list", "data": listing})
            elif h.command != "POST" or h.path != "/v1/chat/completions":
                reply = Reply(404, {"error": {"message": f"no route {h.command} {h.path}"}})
            elif self._script:
                reply = self._script.pop(0)
            else:
                reply = None
        if reply is None:
            reply = (
                self._responder(req)
                if self._responder is not None
                else Reply(500, {"error": {"message": "fake server: script exhausted"}})
            )
        if reply.delay_s:
            time.sleep(reply.delay_s)
        body = reply.body
        if isinstance(body, (dict, list)):
            data = json.dumps(body).encode("utf-8")
            ctype = "application/json"
        elif isinstance(body, str):
            data = body.encode("utf-8")
            ctype = "text/plain; charset=utf-8"
        else:
            data = body or b""
            ctype = "application/octet-stream"
        try:
            h.send_response(reply.status)
            headers = {"Content-Type": ctype, **reply.headers}
            for k, v in headers.items():
                h.send_header(k, str(v))
            h.send_header("Content-Length", str(len(data)))
            h.end_headers()
            h.wfile.write(data)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the client gave up (read timeout); nothing to answer


@contextlib.contextmanager
def refused_port():
    """A loopback port where every connection is refused for as long as the
    block runs: bound, never listened on. A port merely closed (a server
    stopped, a probe socket closed) can be taken meanwhile by a server of a
    test running beside this one (pytest -n), which would then answer."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))  # no SO_REUSEADDR: no other socket can bind it while held
        yield s.getsockname()[1]


@contextlib.contextmanager
def refused_url():
    """``http://127.0.0.1:PORT/v1`` on a :func:`refused_port`."""
    with refused_port() as port:
        yield f"http://127.0.0.1:{port}/v1"
