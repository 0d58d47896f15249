"""Bad input that must be a one-line error (exit 2) or handled, never an
internal error, a hang, a leak onto the terminal or a wrong map (SPEC
section 12). Each case runs the `mmp` command's main() as its process would
(tests/in_process.py), or the real process where the environment it is
given is the point."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import mmp_astar
from mmp_astar.guidance.factories import make_llm_stage
from mmp_astar.guidance.planner import Planner
from mmp_astar.guidance.stage_config import StageConfig
from mmp_astar.maps import load_map

from model_server import FakeModelServer, chat_reply
from run_helpers import mmp as run_mmp

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "examples" / "demo_scene.json"


def mmp(*args, cwd=None, env=None, timeout=60):
    """Without the developer's MMP_CONFIG, ``env`` added (run_helpers.mmp: in
    this process unless the variables need a new one)."""
    full_env = {k: v for k, v in os.environ.items() if k != "MMP_CONFIG"}
    return run_mmp(*args, cwd=cwd, timeout=timeout, env={**full_env, **(env or {})})


def assert_one_line_exit_2(proc, needle=None):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("mmp: error: "), proc.stderr
    assert "internal error" not in proc.stderr
    if needle is not None:
        assert needle in proc.stderr, proc.stderr


def test_invalid_utf8_in_a_json_map(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_bytes(
        b'{"name": "\xff\xfe", "range_x": [0, 10], "range_y": [0, 10], "horizontal_barriers": [],'
        b' "vertical_barriers": [], "start_goal": [[[1, 1], [5, 5]]]}'
    )
    assert_one_line_exit_2(mmp("plan", "--map", bad, "--method", "astar"), "UTF-8")


@pytest.mark.parametrize(
    "url, needle",
    [
        ("http://127.0.0.1:99999/v1", "port"),
        ("http://127.0.0.1:0/v1", "port"),
        ("http://127.0.0.1:8/v1?api-version=1", "query"),
        ("http://127.0.0.1:8/v1#frag", "fragment"),
    ],
)
def test_bad_base_urls(url, needle):
    proc = mmp("plan", "--map", DEMO, "--llm", "custom:m", "--llm-base-url", url, "--vlm", "none")
    assert_one_line_exit_2(proc, needle)


def test_base_url_with_a_query_never_reaches_the_server():
    with FakeModelServer(responder=lambda r: chat_reply("Generated Path: [[1, 1]]")) as server:
        proc = mmp(
            "plan", "--map", DEMO, "--llm", "custom:m", "--llm-base-url", server.base_url + "?x=1", "--vlm", "none"
        )
        assert server.requests == []
    assert_one_line_exit_2(proc, "query")


def test_config_path_with_an_unknown_user():
    proc = mmp("--config", "~nosuchuser_mmp/config.toml", "plan", "--map", DEMO, "--method", "astar")
    assert_one_line_exit_2(proc, "~")


def test_key_with_non_latin1_characters_is_refused_without_quoting_it():
    key = "sk-\u00e9\u4e2d-secret-value"
    proc = mmp(
        "plan",
        "--map",
        DEMO,
        "--llm",
        "custom:m",
        "--llm-base-url",
        "http://127.0.0.1:9/v1",
        "--api-key-env",
        "MMP_ODD_KEY",
        "--vlm",
        "none",
        env={"MMP_ODD_KEY": key},
    )
    assert_one_line_exit_2(proc, "MMP_ODD_KEY")
    assert "secret-value" not in proc.stderr + proc.stdout


def test_file_name_with_a_newline_is_one_line(tmp_path):
    proc = mmp("plan", "--map", tmp_path / "a\nb.json", "--method", "astar")
    assert_one_line_exit_2(proc, "a\\nb.json")


def test_huge_config_value_is_not_echoed_whole(tmp_path):
    cfg = tmp_path / "big.toml"
    cfg.write_text('[defaults]\nllm = "' + "x" * 2_000_000 + '"\n')
    proc = mmp("--config", cfg, "plan", "--map", DEMO)
    assert_one_line_exit_2(proc)
    assert len(proc.stderr) < 2100


def test_ansi_escapes_in_a_map_name_are_not_printed_raw(tmp_path):
    doc = json.loads(DEMO.read_text())
    doc["id"] = "\x1b[2J\x1b[31mred\x07"  # the scene's name
    (tmp_path / "m.json").write_text(json.dumps(doc))
    proc = mmp("plan", "--map", tmp_path / "m.json", "--method", "astar")
    assert proc.returncode == 0, proc.stderr
    assert "\x1b" not in proc.stdout and "\x07" not in proc.stdout
    assert "\\x1b[31mred" in proc.stdout


def test_broken_config_does_not_break_gen_or_render(tmp_path):
    cfg = tmp_path / "broken.toml"
    cfg.write_text("not toml [[[")
    gen = mmp(
        "--config", cfg, "gen", "--kind", "complexity", "--per-level", "1", "--seed", "1", "--out", tmp_path / "g"
    )
    assert gen.returncode == 0, gen.stderr
    render = mmp("render", "--map", DEMO, "--out", tmp_path / "r.png", "--size", "128", env={"MMP_CONFIG": str(cfg)})
    assert render.returncode == 0, render.stderr
    plan = mmp("--config", cfg, "plan", "--map", DEMO)  # plan reads settings: still an error
    assert_one_line_exit_2(plan, "invalid TOML")


# ------------------------------------------------------------------ ROS map YAML


def _ros(tmp_path, yaml_text, image_name="room.pgm"):
    Image.fromarray(np.array([[254, 0, 254]], np.uint8)).save(tmp_path / image_name)
    (tmp_path / "room.yaml").write_text(yaml_text)
    return str(tmp_path / "room.yaml")


def test_ros_yaml_hash_inside_a_value_is_not_a_comment(tmp_path):
    path = _ros(tmp_path, "image: my#map.pgm   # the image\nresolution: 0.05 # m/cell\n", "my#map.pgm")
    s = load_map(path)
    assert s.occupancy.tolist() == [[False, True, False]] and s.metadata["resolution"] == 0.05
    quoted = _ros(tmp_path, "image: 'my #map.pgm'\n", "my #map.pgm")
    assert load_map(quoted).occupancy.tolist() == [[False, True, False]]


@pytest.mark.parametrize(
    "line, needle",
    [
        ("resolution: -1", "resolution"),
        ("resolution: nan", "resolution"),
        ("resolution: 0", "resolution"),
        ("resolution: inf", "resolution"),
        ("negate: maybe", "negate"),
    ],
)
def test_ros_yaml_bad_values_are_refused(tmp_path, line, needle):
    path = _ros(tmp_path, f"image: room.pgm\n{line}\n")
    with pytest.raises(mmp_astar.InputError, match=needle):
        load_map(path)


# ------------------------------------------------------------------ render --size, prompt budget


def test_render_size_is_an_upper_bound(tmp_path):
    occ = np.zeros((300, 1000), np.uint8) + 255
    Image.fromarray(occ).save(tmp_path / "wide.png")
    small = mmp(
        "render",
        "--map",
        tmp_path / "wide.png",
        "--start",
        "1,1",
        "--goal",
        "900,200",
        "--size",
        "768",
        "--out",
        tmp_path / "a.png",
    )
    assert_one_line_exit_2(small, "1000")
    assert not (tmp_path / "a.png").exists()
    ok = mmp(
        "render",
        "--map",
        tmp_path / "wide.png",
        "--start",
        "1,1",
        "--goal",
        "900,200",
        "--size",
        "1000",
        "--out",
        tmp_path / "b.png",
    )
    assert ok.returncode == 0, ok.stderr
    assert max(Image.open(tmp_path / "b.png").size) <= 1000


def test_oversized_prompt_is_refused_before_the_paid_call():
    rng = np.random.default_rng(0)
    occ = rng.random((400, 400)) < 0.3
    occ[1, 1] = occ[398, 398] = False
    scene = mmp_astar.Scene.from_array(occ)
    with FakeModelServer(responder=lambda r: chat_reply("Generated Path: [[2, 2]]")) as server:
        planner = Planner(
            method="llm-astar", llm=make_llm_stage(StageConfig("custom:m", "llm", base_url=server.base_url))
        )
        r = planner.plan(scene, (1, 1), (398, 398))
        assert server.requests == []
    [fallback] = r.fallbacks
    assert fallback.startswith("llm failed (PromptTooLarge: the prompt is about ") and "32000" in fallback
    assert r.waypoints == [(1, 1), (398, 398)]
