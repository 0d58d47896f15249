"""The package version is written once (python/mmp_astar/_version.py, which
the build reads) and every place that shows it agrees with the installed
distribution's metadata (``importlib.metadata``, the wheel's own record):
``mmp --version``, ``mmp_plan --version``, ``mmp_astar.__version__``,
run.json and the reports' header."""

from __future__ import annotations

import json
import re
import subprocess
from importlib import metadata

import pytest

import mmp_astar

from repo_paths import REPO
from run_helpers import mmp, mmp_plan_binary, mmp_process


@pytest.fixture(scope="module")
def installed() -> str:
    return metadata.version("mmp-astar")


def test_the_version_is_written_in_one_file():
    # pyproject.toml takes it from _version.py (no [project] version of its own),
    # and CMake reads the same file when scikit-build-core does not pass it.
    pyproject = (REPO / "pyproject.toml").read_text()
    project = pyproject.split("[project]", 1)[1].split("\n[", 1)[0]
    assert not re.search(r"^version\s*=", project, re.M)
    assert re.search(r'^dynamic\s*=\s*\["version"\]', project, re.M)
    assert 'input = "python/mmp_astar/_version.py"' in pyproject
    literal = re.findall(r'^__version__ = "([^"]+)"$', (REPO / "python/mmp_astar/_version.py").read_text(), re.M)
    assert len(literal) == 1
    for name in ("pyproject.toml", "CMakeLists.txt", "python/mmp_astar/__init__.py", "python/mmp_astar/cli/parser.py"):
        assert f'"{literal[0]}"' not in (REPO / name).read_text(), f"{name} writes the version again"


def test_the_package_version_is_the_distributions(installed):
    assert mmp_astar.__version__ == installed
    literal = re.search(r'^__version__ = "([^"]+)"$', (REPO / "python/mmp_astar/_version.py").read_text(), re.M)
    assert literal and literal.group(1) == installed  # the installed build is this tree's


def test_mmp_version_is_the_distributions(installed):
    # The real entry point (python -m mmp_astar.cli): its exit status and stdout as a shell sees them.
    proc = mmp_process("--version", timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"mmp {installed}"


def test_mmp_plan_version_is_the_distributions(installed):
    proc = subprocess.run([mmp_plan_binary(), "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"mmp_plan {installed}"
    usage = subprocess.run([mmp_plan_binary(), "--help"], capture_output=True, text=True, timeout=60).stdout
    assert "[--version]" in usage


def test_run_json_and_the_reports_name_the_distributions_version(installed, tmp_path):
    data = tmp_path / "data"
    assert mmp("gen", "--kind", "complexity", "--per-level", 1, "--seed", 5, "--out", data).returncode == 0
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", data, "--methods", "astar", "--limit", 2, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "run.json").read_text())["package_version"] == installed
    line = f"Package: mmp-astar {installed}"
    assert line in (out / "report.md").read_text().splitlines()
    assert f"<p>{line}</p>" in (out / "report.html").read_text()
    # mmp report OUT rebuilds the header from run.json's record, not from the running package.
    run = json.loads((out / "run.json").read_text())
    run["package_version"] = "9.9.9-recorded"
    (out / "run.json").write_text(json.dumps(run))
    assert mmp("report", out).returncode == 0
    assert "Package: mmp-astar 9.9.9-recorded" in (out / "report.md").read_text()
