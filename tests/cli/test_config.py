"""Settings precedence for the mmp command: flags > environment > TOML file > defaults."""

import argparse
import json
import os

import pytest

from mmp_astar.cli import config
from mmp_astar.errors import InputError

from model_server import FakeModelServer, chat_reply
from repo_paths import DEMO
from run_helpers import mmp


def _args(**kw):
    base = dict(llm=None, vlm=None, alpha=None, prompt=None, cache=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_precedence(tmp_path, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[defaults]\nllm = "none"\nvlm = "none"\nalpha = 0.5\nprompt = "cot"\n')
    conf = config.load(cfg)
    monkeypatch.setenv("MMP_VLM", "clearance")
    monkeypatch.delenv("MMP_LLM", raising=False)
    monkeypatch.delenv("MMP_ALPHA", raising=False)
    monkeypatch.delenv("MMP_PROMPT", raising=False)
    monkeypatch.delenv("MMP_CACHE", raising=False)
    a = _args(alpha=0.9)
    config.resolve(a, conf)
    assert a.alpha == 0.9  # flag
    assert a.vlm == "clearance"  # environment over file
    assert a.llm == "none"  # file
    assert a.prompt == "cot"  # file
    assert a.cache is None  # built-in default
    b = _args()
    config.resolve(b, config.load(None))
    assert (b.llm, b.vlm, b.prompt) == ("coarse", "clearance", "standard")


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[defaults]\nllm = ", "invalid TOML"),
        ("[defaults]\nspeed = 3\n", "unknown setting"),
        ('[defaults]\nalpha = "fast"\n', "float"),
        ('[defaults]\nprompt = "poem"\n', "prompt"),
        ('[providers.lab]\nbase_url = "http://127.0.0.1:1/v1"\napi_key = "sk-123"\n', "never go in files"),
        ('[providers.lab]\napi_key_env = "X"\n', "base_url"),
        ("[other]\nx = 1\n", "unknown section"),
    ],
)
def test_bad_config_is_a_clear_error(tmp_path, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    with pytest.raises(InputError, match=needle):
        config.load(cfg)


def test_bad_environment_value(monkeypatch):
    monkeypatch.setenv("MMP_ALPHA", "lots")
    with pytest.raises(InputError, match="MMP_ALPHA"):
        config.resolve(_args(), config.load(None))


def test_provider_from_config_reaches_its_endpoint(tmp_path):
    with FakeModelServer(responder=lambda req: chat_reply("Generated Path: [[14, 12], [40, 10]]")) as server:
        cfg = tmp_path / "c.toml"
        cfg.write_text(
            f'[defaults]\nllm = "lab:tiny"\nvlm = "none"\n\n[providers.lab]\nbase_url = "{server.base_url}"\n'
        )
        env = {k: v for k, v in os.environ.items() if not k.startswith("MMP_")}
        proc = mmp("--config", cfg, "plan", "--map", DEMO, "--json", env=env, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert len(server.chat_requests) == 1
        assert server.chat_requests[0].json["model"] == "tiny"
    doc = json.loads(proc.stdout)
    assert doc["llm_waypoints"] == [[14, 12], [40, 10]] and doc["llm"] == "lab:tiny"


def test_missing_config_file_named_in_error(tmp_path):
    proc = mmp("--config", str(tmp_path / "nope.toml"), "plan", "--demo", timeout=60)
    assert proc.returncode == 2 and "nope.toml" in proc.stderr and "not found" in proc.stderr
