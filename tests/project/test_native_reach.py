"""The rule that picks the tests of the ASan stage (tests/support/native_reach.py), on
small made-up source trees whose answers follow from the rule as its
docstring states it, and the watch that checks it while the plain stage runs."""

import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

from native_reach import NativeWatch, Tree, native_files

PACKAGE = {
    "__init__.py": """
        from ._core import Grid
        from .errors import InputError
        from .search import search
    """,
    "errors.py": "class InputError(ValueError):\n    pass\n",
    "search.py": """
        from typing import TYPE_CHECKING
        from . import _core
        from .errors import InputError

        if TYPE_CHECKING:
            from .maps import Scene

        def as_point(p, what) -> "Scene":
            return tuple(p)

        def search(grid, start, goal):
            return _core.search_grid(grid, as_point(start, "start"), goal)

        def via_search(grid):
            return search(grid, (0, 0), (1, 1))
    """,
    "maps.py": """
        def load(path):
            from .search import search
            return search(None, (0, 0), (1, 1))
    """,
    "parsing.py": """
        from .errors import InputError
        from .search import as_point

        def parse(text):
            return as_point(text.split(","), "point")
    """,
    "guidance/__init__.py": """
        from importlib import import_module
        _EXPORTS = {"Client": "client", "Planner": "planner"}

        def __getattr__(name):
            return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    """,
    "guidance/client.py": """
        import logging
        from ..parsing import parse
        log = logging.getLogger("mmp_astar.guidance.client")

        class Client:
            def ask(self, text):
                return parse(text)
    """,
    "guidance/planner.py": """
        from ..maps import load

        class Planner:
            def plan(self, path):
                return load(path)
    """,
}

CONFTEST = """
    import json
    import pytest

    def _scene():
        from mmp_astar.maps import load
        return load("x")

    @pytest.fixture
    def scene():
        return _scene()

    @pytest.fixture
    def wrapped(scene):
        return [scene]

    @pytest.fixture
    def raw():
        return json.loads("{}")

    CONSTANT = 3
"""

HELPER_PURE = "def wait_for(f):\n    return f()\n"
HELPER_CLI = """
    import subprocess, sys

    def mmp(*args):
        return subprocess.run([sys.executable, "-m", "mmp_astar.cli", *args])
"""


def write_tree(root, tests):
    """The package, and tests/ laid out as the repository's is: the conftest
    at the top, the helpers in support/, each test in a layer's folder
    (``core/`` unless its name says another)."""
    for rel, text in PACKAGE.items():
        path = root / "python" / "mmp_astar" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    folder = root / "tests"
    (folder / "support").mkdir(parents=True)
    (folder / "conftest.py").write_text(textwrap.dedent(CONFTEST))
    (folder / "support" / "helper_pure.py").write_text(HELPER_PURE)
    (folder / "support" / "helper_cli.py").write_text(textwrap.dedent(HELPER_CLI))
    for name, text in tests.items():
        path = folder / case_path(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return Tree(root / "python", folder)


def case_path(name):
    return name if "/" in name else f"core/{name}"


# test module -> whether it reaches the core, each by one clause of the rule.
CASES = {
    "test_errors.py": ("from mmp_astar.errors import InputError\n", False),
    "test_reexport_pure.py": ("from mmp_astar import InputError\n", False),
    "test_reexport_core.py": ("from mmp_astar import search\n", True),
    "test_bare_package.py": ("import mmp_astar.errors\n", True),
    "test_module_alias.py": ("import mmp_astar.errors as e\n", False),
    "test_core_direct.py": ("from mmp_astar import _core\n", True),
    "test_pure_name_of_core_module.py": ("from mmp_astar.search import as_point\n", False),
    "test_core_name.py": ("from mmp_astar.search import via_search\n", True),
    "test_parser.py": ("from mmp_astar.parsing import parse\n", False),
    "test_nested_import.py": ("def test_x():\n    from mmp_astar.maps import load\n", True),
    "test_lazy_pure.py": ("from mmp_astar.guidance import Client\n", False),
    "test_lazy_core.py": ("from mmp_astar.guidance import Planner\n", True),
    "test_lazy_unknown.py": ("from mmp_astar.guidance import Other\n", True),
    "test_whole_module.py": ("from mmp_astar.guidance import planner\n", True),
    "test_logger_name.py": ("import logging\nlogging.getLogger('mmp_astar.guidance.client')\n", False),
    "test_cli_process.py": ("import sys\nCMD = [sys.executable, '-m', 'mmp_astar.cli', 'plan']\n", True),
    "test_cpp_tool.py": ("import shutil\nshutil.which('mmp_plan')\n", True),
    "test_python_c.py": ("CODE = 'import mmp_astar; print(1)'\n", True),
    "test_module_string.py": ("TARGET = 'mmp_astar.maps'\n", True),
    "test_docstring.py": ('"""Runs like python -m mmp_astar.cli, in words only."""\n', False),
    "test_dynamic.py": ("import importlib\nname = 'x'\nimportlib.import_module(name)\n", True),
    "test_by_path.py": ("import runpy\nrunpy.run_path('scripts/x.py')\n", True),
    "test_helper_pure.py": ("from helper_pure import wait_for\n", False),
    "test_helper_cli.py": ("from helper_cli import mmp\n", True),
    "cli/test_helper_cli_other_folder.py": ("from helper_cli import mmp\n", True),
    "guidance/test_helper_beside.py": ("from helper_near import f\n", False),
    "native/test_helper_beside_cli.py": ("from helper_near_cli import f\n", True),
    "test_fixture_core.py": ("def test_x(scene):\n    pass\n", True),
    "test_fixture_through_fixture.py": ("def test_x(wrapped):\n    pass\n", True),
    "test_fixture_pure.py": ("def test_x(raw, tmp_path):\n    pass\n", False),
    "test_conftest_constant.py": ("from conftest import CONSTANT\n", False),
    "test_conftest_function.py": ("from conftest import _scene\n", True),
    "test_usefixtures.py": ("import pytest\npytestmark = pytest.mark.usefixtures('scene')\n", True),
}


# Helpers beside a test (pytest puts the test's own folder on sys.path too).
BESIDE = {
    "guidance/helper_near.py": "def f():\n    return 1\n",
    "native/helper_near_cli.py": "import shutil\n\ndef f():\n    return shutil.which('mmp_plan')\n",
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_rule(tmp_path, name):
    tree = write_tree(tmp_path, {name: CASES[name][0], **BESIDE})
    assert tree.file_reaches(tmp_path / "tests" / case_path(name)) is CASES[name][1]


def test_native_files_caches_and_sees_a_change(tmp_path):
    tree_files = {
        "test_a.py": "from mmp_astar.errors import InputError\n",
        "test_b.py": "from mmp_astar import search\n",
    }
    write_tree(tmp_path, tree_files)
    tests = [tmp_path / "tests" / case_path(n) for n in tree_files]
    cache = tmp_path / "cache" / "native.json"
    args = dict(src=tmp_path / "python", tests=tmp_path / "tests", cache=cache)
    assert native_files(tests, **args) == {str(tests[1])}
    assert cache.is_file()
    assert native_files(tests, **args) == {str(tests[1])}  # read back
    tests[0].write_text("from mmp_astar import _core\n# longer, so the size changes too\n")
    assert native_files(tests, **args) == {str(tests[0]), str(tests[1])}


@pytest.fixture(scope="module")
def watch():
    return NativeWatch()


def test_watch_sees_calls_into_the_core(watch):
    from mmp_astar import _core, search

    occ = np.zeros((6, 6), bool)
    watch.arm()
    try:
        sorted([3, 1, 2])  # a C function outside the core
    finally:
        assert watch.disarm() == []
    watch.arm()
    try:
        _core.Grid(occ)
    finally:
        assert watch.disarm() == ["Grid(...)"]
    watch.arm()
    try:
        search(occ, (1, 1), (4, 4))
    finally:
        assert any("search_grid" in hit for hit in watch.disarm())
    grid = _core.Grid(occ)
    watch.arm()
    try:
        worker = threading.Thread(target=lambda: grid.blocked(1, 1))
        worker.start()
        worker.join()
    finally:
        hits = watch.disarm()
    assert hits == ["blocked()"], "a method of a core object, called in a thread the test started"


def test_watch_sees_a_process_that_runs_the_core(watch):
    watch.arm()
    try:
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        assert watch.hits == []
        subprocess.run([sys.executable, "-m", "mmp_astar.cli", "--help"], capture_output=True, check=True)
    finally:
        hits = watch.disarm()
    assert hits and hits[0].startswith("a process:")
