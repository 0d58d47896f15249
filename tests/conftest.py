"""Hooks and fixtures for every folder of tests/ (tests/README.md says what
goes where); the helpers they use are in tests/support/."""

import json
import os
from pathlib import Path

import pytest

from native_reach import native_files
from repo_paths import DATASET, REPO
from wall_map import WALL_ENV


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (scripts/test.sh: -n auto --dist loadgroup) the
    cluster tests run on one worker, one after another, while the other
    workers run the rest. Each is safe beside any other test (every process it
    counts or signals is of its own run's session), but each starts a Dask
    LocalCluster of several processes and waits for them under timeouts sized
    for one cluster at a time on a 2-core machine; two at once on such a
    machine would double the start-up those timeouts absorb."""
    for item in items:
        if item.get_closest_marker("cluster") is not None:
            item.add_marker(pytest.mark.xdist_group("cluster"))
    # native: the test module may reach mmp_astar._core (tests/support/native_reach.py
    # says by what rule); the ASan + UBSan stage of scripts/test.sh runs only
    # these, the others run once, in the plain stage.
    native = native_files({str(item.path) for item in items}, cache=REPO / "build" / "native_reach.json")
    for item in items:
        if str(Path(str(item.path)).resolve()) in native:
            item.add_marker(pytest.mark.native)


_WATCH = []


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    """With MMP_CHECK_NATIVE_RULE=1 (scripts/test.sh's plain stage), a test
    not marked native fails if it reaches the core all the same: the rule
    would have left it out of the ASan stage."""
    if os.environ.get("MMP_CHECK_NATIVE_RULE") != "1" or item.get_closest_marker("native") is not None:
        return (yield)
    if not _WATCH:
        from native_reach import NativeWatch

        _WATCH.append(NativeWatch())
    _WATCH[0].arm()
    try:
        result = yield
    finally:
        hits = _WATCH[0].disarm()
    if hits:
        pytest.fail(
            f"{item.path.name} reached mmp_astar._core ({', '.join(hits[:5])}) but tests/support/native_reach.py "
            "does not mark it native, so the ASan stage would leave it out: fix the rule",
            pytrace=False,
        )
    return result


@pytest.fixture(scope="session")
def dataset_path():
    if not DATASET.exists():
        # In CI the dataset is part of the set-up: a silent skip there would hide
        # every test that reads it.
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(f"LLM-A* dataset not found at {DATASET} (CI={os.environ['CI']}: a skip is a failure)")
        pytest.skip(f"LLM-A* dataset not found at {DATASET}")
    return DATASET


@pytest.fixture(scope="session")
def dataset_raw(dataset_path):
    with open(dataset_path) as fh:
        return json.load(fh)


def _load_wall(tmp_path_factory, compat):
    from mmp_astar import load_maps

    path = tmp_path_factory.mktemp("wall") / "wall.json"
    path.write_text(json.dumps(WALL_ENV))
    return load_maps(str(path), compat=compat)[0]


@pytest.fixture(scope="session")
def wall_scene(tmp_path_factory):
    """WALL_ENV in our cell model."""
    return _load_wall(tmp_path_factory, None)


@pytest.fixture(scope="session")
def wall_scene_compat(tmp_path_factory):
    """WALL_ENV loaded as the published LLM-A* code reads it (compat llm-astar)."""
    return _load_wall(tmp_path_factory, "llm-astar")
