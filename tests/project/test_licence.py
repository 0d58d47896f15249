"""The project's own licence: pyproject.toml says MIT; the LICENSE file at
the top says so with its holder, and the sdist and the installed wheel
carry it."""

from __future__ import annotations

import subprocess
import sys
import tarfile
from importlib import metadata

import pytest

from repo_paths import REPO


def check_mit(text: str) -> None:
    assert text.startswith("MIT License\n")
    assert "Copyright (c) 2026 the mmp-astar authors" in text
    assert "Permission is hereby granted, free of charge" in text


def test_the_repository_has_an_mit_licence_as_pyproject_says():
    assert 'license = { text = "MIT" }' in (REPO / "pyproject.toml").read_text()
    check_mit((REPO / "LICENSE").read_text())


def test_the_installed_wheel_carries_the_licence():
    dist = metadata.distribution("mmp-astar")
    licences = [f for f in dist.files or [] if f.name == "LICENSE" and ".dist-info" in str(f)]
    assert licences, "the wheel's .dist-info has no LICENSE"
    check_mit(licences[0].read_text())


def test_the_sdist_carries_the_licence(tmp_path):
    pytest.importorskip("scikit_build_core")
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from scikit_build_core.build import build_sdist; build_sdist(sys.argv[1])"]
        + [str(tmp_path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    (sdist,) = tmp_path.glob("*.tar.gz")
    with tarfile.open(sdist) as tar:
        top = tar.getnames()[0].split("/")[0]
        member = tar.extractfile(f"{top}/LICENSE")
        assert member is not None
        check_mit(member.read().decode())
