"""Hooks and fixtures for every folder of tests/ (tests/README.md says what
goes where); the helpers they use are in tests/support/."""

import json
import os
import shutil
from pathlib import Path

import pytest

import run_helpers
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


# -- the command lines and what several folders' tests build alike ------------------


@pytest.fixture(scope="session")
def mmp():
    """``mmp(*args, timeout=, env=, cwd=)``: the `mmp` command as a user runs
    it (support/run_helpers.py: its main() in this process as its process
    would run it, a real process where only one shows what a test is about);
    a subprocess.CompletedProcess with text stdout and stderr."""
    return run_helpers.mmp


@pytest.fixture(scope="session")
def mmp_process():
    """``mmp_process(*args, ...)``: `python -m mmp_astar.cli ARGS` in a new
    process, for what only a process shows (signals, the real entry point)."""
    return run_helpers.mmp_process


@pytest.fixture
def mmp_plan():
    """The path of the `mmp_plan` binary ($MMP_PLAN, the one installed beside
    this Python, or build/dev's); the test is skipped when there is none, and
    fails under CI."""
    return run_helpers.mmp_plan_binary()


@pytest.fixture(scope="session")
def complexity_set(tmp_path_factory, mmp):
    """``complexity_set(per_level, seed)``: a folder named ``complexity``
    holding what `mmp gen --kind complexity --per-level PER_LEVEL --seed SEED`
    writes (five levels, PER_LEVEL queries each, on 101 x 61 maps). Each set
    is generated once a session and every call gets a copy of its own, which
    its test may change."""
    made = {}

    def make(per_level: int, seed: int) -> Path:
        if (per_level, seed) not in made:
            root = tmp_path_factory.mktemp(f"gen-{per_level}-{seed}") / "complexity"
            proc = mmp("gen", "--kind", "complexity", "--per-level", per_level, "--seed", seed, "--out", root)
            assert proc.returncode == 0, proc.stderr
            made[per_level, seed] = root
        copy = tmp_path_factory.mktemp("set") / "complexity"
        shutil.copytree(made[per_level, seed], copy)
        return copy

    return make
