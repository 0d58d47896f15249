"""What an endpoint's error body becomes in our one-line message, exactly.

The excerpt of an error body (``transport.Transport._error_detail``) is what a user
reads when a run's query fails ("HTTP 400: model not found"): the provider's
``error.message`` where there is one, the body as JSON otherwise, whitespace
collapsed, the key scrubbed, cut to 300 characters. Each case is served by a
real HTTP server on loopback. Also here: the response_format fallback of the
VLM call (400 and 422, and only those), and the small printed forms (a
client's repr, a model spec, the redaction mark) that logs and messages show.
"""

import email.utils
import json
import logging
import time

import pytest

from mmp_astar.errors import EndpointError, InputError
from mmp_astar.guidance.client import ChatClient, ClientSettings, image_part, parse_model_spec
from mmp_astar.guidance.retry import retry_after_s

from model_server import FakeModelServer, Reply, chat_reply

KEY = "sk-canary-5d2e8b71c0a94f36"
NO_RETRY = ClientSettings(
    connect_timeout_s=2.0,
    read_timeout_s=2.0,
    max_retries=0,
    backoff_base_s=0.01,
    backoff_max_s=0.01,
    max_retry_time_s=5.0,
)


def client_for(server, monkeypatch):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    return ChatClient(base_url=server.base_url, model="m", api_key_env="MMP_TEST_KEY", settings=NO_RETRY)


def error_message(monkeypatch, body, status=400):
    """The message of the error a call gets when the server answers ``status`` with ``body``."""
    raw = body if isinstance(body, bytes) else json.dumps(body, ensure_ascii=False).encode("utf-8")
    with FakeModelServer([Reply(status, raw, headers={"Content-Type": "application/json"})]) as server:
        with pytest.raises(EndpointError) as err:
            client_for(server, monkeypatch).complete("hi")
        where = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    text = str(err.value)
    prefix = f"{where} answered HTTP {status}"
    assert text.startswith(prefix), text
    return text[len(prefix) :]


SPACES = " " * 4093  # with '["' in front: 4095 characters of JSON text


@pytest.mark.parametrize(
    "body,detail",
    [
        ({"error": {"message": "model  not\n found", "code": 404}}, ": model not found"),
        ({"error": "quota exceeded"}, ": quota exceeded"),
        ({"error": {"code": 7, "type": "x"}}, ': {"code": 7, "type": "x"}'),
        ({"detail": "nope"}, ': {"detail": "nope"}'),
        (["refusé", 1], ': ["refusé", 1]'),  # non-ASCII shown as it is
        ("plain string body", ": plain string body"),
        (b"<html>Bad Gateway</html>", ": <html>Bad Gateway</html>"),
        (b"", ""),  # no body: no colon
        (b"   \n ", ""),
        ({"error": {"message": "x" * 5000}}, ": " + "x" * 300),  # cut to 300 characters
        # The excerpt is taken from the first 4096 characters before whitespace is
        # collapsed: a body of spaces shows what those 4096 hold, not more.
        ((" " * 4094 + "abc").encode(), ": ab"),
        ([SPACES + "abc"], ': [" a'),
        (b"\xff\xfe bad bytes", ": \ufffd\ufffd bad bytes"),
    ],
)
def test_error_bodies_become_one_short_line(monkeypatch, body, detail):
    assert error_message(monkeypatch, body) == detail


def test_a_lone_surrogate_in_an_error_body_is_replaced_not_raised(monkeypatch):
    raw = b'{"error": {"message": "bad \\ud800 thing"}}'
    assert error_message(monkeypatch, raw) == ": bad ? thing"


def test_a_deeply_nested_error_body_is_shown_raw(monkeypatch):
    raw = b"[" * 100_000
    assert error_message(monkeypatch, raw) == ": " + "[" * 300


def test_the_key_is_scrubbed_from_an_error_body_and_marked(monkeypatch):
    detail = error_message(monkeypatch, {"error": {"message": f"key {KEY} is invalid"}})
    assert detail == ": key <redacted> is invalid"


# ------------------------------------------------------------------ response_format fallback


@pytest.mark.parametrize("status", [400, 422])
def test_the_vlm_retries_without_a_schema_on_400_and_422(monkeypatch, caplog, status):
    with FakeModelServer(
        [
            Reply(status, {"error": "no json_schema here"}),
            chat_reply('{"selected_waypoints": [1]}'),
            chat_reply('{"selected_waypoints": [2]}'),
        ]
    ) as server:
        client = client_for(server, monkeypatch)
        with caplog.at_level(logging.INFO, logger="mmp_astar.guidance.client"):
            client.vlm_select("Pick.", PNG, PNG)
            client.vlm_select("Pick.", PNG, PNG)
        sent = [("response_format" in r.json) for r in server.chat_requests]
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
    assert sent == [True, False, False]
    assert [r.getMessage() for r in caplog.records if "response_format" in r.getMessage()] == [
        f"endpoint {url} rejected response_format (HTTP {status}); retrying without it"
    ]


@pytest.mark.parametrize("status", [401, 404, 423, 500])
def test_other_errors_are_not_a_schema_problem(monkeypatch, status):
    with FakeModelServer([Reply(status, {"error": "no"})]) as server:
        with pytest.raises(EndpointError):
            client_for(server, monkeypatch).vlm_select("Pick.", PNG, PNG)
        assert len(server.chat_requests) == 1


def test_an_accepted_schema_is_sent_again(monkeypatch):
    with FakeModelServer(
        [chat_reply('{"selected_waypoints": [1]}'), chat_reply('{"selected_waypoints": [1]}')]
    ) as server:
        client = client_for(server, monkeypatch)
        client.vlm_select("Pick.", PNG, PNG)
        client.vlm_select("Pick.", PNG, PNG)
        assert [("response_format" in r.json) for r in server.chat_requests] == [True, True]


# ------------------------------------------------------------------ printed forms


PNG = (
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00\x00\x90wS"
    b"\xde\x00\x00\x00\x0cIDATx\x9cc\xf8\xff\xff?\x00\x05\xfe\x02\xfe\xa75\x81\x84\x00\x00\x00\x00IEND"
    b"\xaeB`\x82"
)


def test_printed_forms_show_no_key(monkeypatch):
    monkeypatch.setenv("MMP_TEST_KEY", KEY)
    client = ChatClient(base_url="http://127.0.0.1:8/v1", model="m", api_key_env="MMP_TEST_KEY")
    text = repr(client)
    assert KEY not in text and "url='http://127.0.0.1:8/v1/chat/completions'" in text
    assert "api_key_env='MMP_TEST_KEY'" in text
    assert repr(client._key) == str(client._key) == "<secret>"
    assert str(parse_model_spec("ollama")) == "ollama" and str(parse_model_spec("ollama:m")) == "ollama:m"


def test_image_parts_carry_png_only():
    part = image_part(PNG)
    assert part["type"] == "image_url" and part["image_url"]["url"].startswith("data:image/png;base64,iVBOR")
    with pytest.raises(InputError) as err:
        image_part(b"GIF89a")
    assert str(err.value) == "VLM images must be PNG bytes"


def test_retry_after_as_a_date_counts_from_now():
    when = email.utils.formatdate(time.time() + 30, usegmt=True)
    assert 25 <= retry_after_s(when) <= 31


# ------------------------------------------------------------------ reply shapes


def reply_text(monkeypatch, body):
    with FakeModelServer([Reply(200, body)]) as server:
        client = client_for(server, monkeypatch)
        url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
        try:
            return client.complete("hi").text, url
        except EndpointError as exc:
            return exc, url


def test_content_parts_are_joined_skipping_what_is_not_text(monkeypatch):
    parts = [{"type": "text", "text": "a"}, {"type": "text", "text": 5}, "loose", {"text": "b"}]
    text, _ = reply_text(monkeypatch, {"choices": [{"message": {"content": parts}}]})
    assert text == "ab"
    text, _ = reply_text(monkeypatch, {"choices": [{"message": {"content": None}}]})
    assert text == ""


@pytest.mark.parametrize(
    "body,problem",
    [
        ({"choices": []}, "has no choices[0].message"),
        ({"result": "ok"}, "has no choices[0].message"),
        ({"choices": [{"message": "hello"}]}, "has no choices[0].message"),
        ({"choices": [{"message": {"content": 42}}]}, "has non-text content"),
    ],
)
def test_replies_of_the_wrong_shape_name_the_endpoint(monkeypatch, body, problem):
    err, url = reply_text(monkeypatch, body)
    assert isinstance(err, EndpointError) and str(err) == f"response from {url} {problem}"


def test_a_json_list_as_the_reply_is_a_wrong_shape_not_a_crash(monkeypatch):
    err, url = reply_text(monkeypatch, ["choices", {"message": "x"}])
    assert isinstance(err, EndpointError) and str(err) == f"response from {url} has no choices[0].message"


def test_the_reply_cap_is_exact(monkeypatch):
    body = json.dumps(chat_reply("x" * 2000).body).encode()  # the cap is at least 1024 bytes
    for cap, ok in ((len(body), True), (len(body) - 1, False)):
        settings = ClientSettings(
            connect_timeout_s=2.0, read_timeout_s=2.0, max_retries=0, max_retry_time_s=5.0, max_response_bytes=cap
        )
        monkeypatch.setenv("MMP_TEST_KEY", KEY)
        with FakeModelServer([Reply(200, body)]) as server:
            client = ChatClient(base_url=server.base_url, model="m", api_key_env="MMP_TEST_KEY", settings=settings)
            url = f"http://127.0.0.1:{server.port}/v1/chat/completions"
            if ok:
                assert client.complete("hi").text == "x" * 2000
            else:
                with pytest.raises(EndpointError) as err:
                    client.complete("hi")
                assert str(err.value) == f"response from {url} is larger than {cap} bytes"
