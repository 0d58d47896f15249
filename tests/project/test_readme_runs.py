"""The README's examples run as a reader runs them, on the shipped examples:
its Python blocks, its Use section's commands, and its Benchmarks section's
commands top to bottom (what they say about themselves:
test_readme_examples.py)."""

import importlib.util
import os
import subprocess
import sys

import pytest

from readme_sections import python_blocks, readme_benchmark_commands, readme_use_commands
from repo_paths import REPO


def test_the_readmes_python_examples_run(tmp_path):
    blocks = python_blocks((REPO / "README.md").read_text())
    assert len(blocks) >= 3
    for i, block in enumerate(blocks):
        proc = subprocess.run(
            [sys.executable, "-c", block],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
            env={**__import__("os").environ, "MMP_REPO": str(REPO)},
        )
        assert proc.returncode == 0, f"README python block {i + 1}:\n{block}\n{proc.stderr}"


def test_the_readmes_use_commands_run_on_the_shipped_examples(tmp_path):
    import shutil

    from run_helpers import mmp, mmp_plan_binary

    shutil.copytree(REPO / "examples", tmp_path / "examples")
    commands = readme_use_commands()
    assert len(commands) >= 8
    for argv in commands:
        if argv[0] == "mmp_plan":
            binary = mmp_plan_binary()  # skipped when none is built, a failure under CI
            proc = subprocess.run([binary, *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        else:
            proc = mmp(*argv[1:], cwd=tmp_path, timeout=300)
        assert proc.returncode == 0, f"{' '.join(argv)}:\n{proc.stderr}"
    assert (tmp_path / "plan.png").read_bytes().startswith(b"\x89PNG") and (tmp_path / "vlm.png").exists()


@pytest.mark.cluster  # one of its lines starts a Dask LocalCluster: orchestration, run once (not under ASan)
def test_the_readmes_benchmark_commands_run_in_order(tmp_path):
    """Top to bottom as written. The hosted model is a loopback server that a
    user's config file names as the openai endpoint (the key comes from the
    environment, as for a real study); Dask is skipped only where it is not
    installed outside CI."""
    from run_helpers import SlowModel, mmp

    commands = readme_benchmark_commands()
    assert [argv[1] for argv in commands[:2]] == ["gen", "bench"] and commands[-1][1] == "report"
    with SlowModel() as model:
        config = tmp_path / "config.toml"
        config.write_text(f'[providers.openai]\nbase_url = "{model.server.base_url}"\n')
        env = {**os.environ, "MMP_CONFIG": str(config), "OPENAI_API_KEY": "sk-readme-test"}
        for argv in commands:
            if "dask" in argv and importlib.util.find_spec("distributed") is None and not os.environ.get("CI"):
                continue
            before = len(model.server.chat_requests)
            proc = mmp(*argv[1:], cwd=tmp_path, timeout=600, env=env)
            assert proc.returncode == 0, f"{' '.join(argv)}:\n{proc.stderr}"
            if "--dry-run" in argv:
                assert len(model.server.chat_requests) == before  # it sends nothing
    assert (tmp_path / "runs" / "m" / "report.md").exists() and (tmp_path / "runs" / "c" / "summary.json").exists()
