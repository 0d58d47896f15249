"""The client's units on their own, without a server: the retry policy
(guidance.retry) and the key holder and scrubber (guidance.secrets). The
client's behaviour over HTTP is in test_client*.py and test_hostile*.py."""

from __future__ import annotations

import pytest

from mmp_astar.errors import AuthError, EndpointBusy, EndpointError, EndpointTimeout, InputError
from mmp_astar.guidance import retry as retry_module
from mmp_astar.guidance.retry import RetryPolicy, retryable_status
from mmp_astar.guidance.secrets import Scrubber, Secret, read_key

KEY = "sk-unit-0123456789abcdef"


def policy(**kw):
    fields = dict(max_retries=3, backoff_base_s=1.0, backoff_max_s=30.0, max_retry_time_s=60.0)
    fields.update(kw)
    return RetryPolicy(**fields)


def test_retryable_statuses_are_429_and_5xx():
    assert [s for s in (200, 400, 401, 404, 422, 429, 500, 503, 599) if retryable_status(s)] == [429, 500, 503, 599]


def test_the_policy_retries_what_is_retryable_and_reports_each_retry(monkeypatch):
    monkeypatch.setattr(retry_module.random, "uniform", lambda a, b: b)
    failures = [EndpointBusy("busy", status=503), EndpointTimeout("slow", retryable=True)]
    told, slept = [], []

    def attempt(deadline):
        if failures:
            raise failures.pop(0)
        return "ok"

    result = policy().run(attempt, sleep=slept.append, on_retry=lambda e, k, w: told.append((str(e), k, w)))
    assert result == ("ok", 3)
    assert told == [("busy", 1, 1.0), ("slow", 2, 2.0)] and slept == [1.0, 2.0]


def test_the_policy_gives_up_on_what_is_not_retryable_or_past_its_count():
    def refused(deadline):
        raise EndpointError("bad request", status=400)

    with pytest.raises(EndpointError, match="^bad request$"):
        policy().run(refused, sleep=pytest.fail, on_retry=lambda *a: pytest.fail("no retry"))

    def busy(deadline):
        raise EndpointBusy("busy", status=503, retry_after_s=0.0)

    slept = []
    with pytest.raises(EndpointBusy):
        policy(max_retries=2).run(busy, sleep=slept.append, on_retry=lambda *a: None)
    assert slept == [0.0, 0.0]


def test_a_wait_past_the_budget_gives_up_before_sleeping():
    def busy(deadline):
        raise EndpointBusy("busy", status=503, retry_after_s=100.0)

    with pytest.raises(EndpointError) as err:
        policy(max_retry_time_s=5.0).run(busy, sleep=pytest.fail, on_retry=lambda *a: None)
    assert str(err.value) == "busy (giving up: waiting 100.0 s more would pass the 5 s retry budget)"
    assert err.value.retryable is True and err.value.status == 503


def test_read_key_and_its_holder(monkeypatch):
    monkeypatch.setenv("MMP_UNIT_KEY", f"  {KEY} ")
    secret = read_key("MMP_UNIT_KEY", provider="p", required=True)
    assert isinstance(secret, Secret) and secret.reveal() == KEY
    assert repr(secret) == str(secret) == "<secret>"
    monkeypatch.setenv("MMP_UNIT_KEY", "")
    assert read_key("MMP_UNIT_KEY", provider="p", required=False) is None
    assert read_key(None, provider="p", required=False) is None
    with pytest.raises(AuthError, match="^provider 'p' needs an API key: set the environment variable MMP_UNIT_KEY$"):
        read_key("MMP_UNIT_KEY", provider="p", required=True)
    monkeypatch.setenv("MMP_UNIT_KEY", "sk-\u00e9")
    with pytest.raises(InputError, match="printable ASCII"):
        read_key("MMP_UNIT_KEY", provider="p", required=False)


def test_the_scrubber_cleans_texts_and_replies():
    scrub = Scrubber(Secret(KEY))
    assert scrub.text(f"bad key {KEY[:10]}") == "bad key <redacted>"
    reply = {KEY: [f"x {KEY} y", {"k": "\ud800"}], "n": 1}
    # A lone surrogate's three bytes are each replaced.
    assert scrub.reply(reply) == {"<redacted>": ["x <redacted> y", {"k": "\ufffd" * 3}], "n": 1}
    assert Scrubber(None).text(KEY) == KEY
    assert repr(scrub) == "<scrubber>"
