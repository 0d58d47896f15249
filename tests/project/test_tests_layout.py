"""The tests' own layout (tests/README.md): every test file in the folder of
one layer, no two Python files of tests/ with one name but conftest.py (pytest's default
import mode imports each test module by its bare name, and a helper by its
bare name from tests/support), no test importing another test module, and
the helpers in support/ alone."""

import ast
from collections import Counter

from repo_paths import REPO

TESTS = REPO / "tests"
FOLDERS = ("core", "guidance", "bench", "cli", "native", "project")


def python_files():
    return sorted(p for p in TESTS.rglob("*.py") if "__pycache__" not in p.parts)


def rel(path):
    return path.relative_to(TESTS).as_posix()


def test_every_test_file_is_in_the_folder_of_one_layer():
    tests = [p for p in python_files() if p.name.startswith("test_")]
    assert {p.parent.name for p in tests} == set(FOLDERS), "a layer folder without tests, or tests elsewhere"
    assert [rel(p) for p in tests if p.parent.parent != TESTS] == []


def test_helpers_live_in_support_and_only_there():
    stray = []
    for p in python_files():
        if p.name == "conftest.py":
            if p.parent != TESTS and p.parent.name not in FOLDERS:
                stray.append(rel(p))
        elif (p.parent.name == "support") == p.name.startswith("test_") or p.parent.parent != TESTS:
            stray.append(rel(p))
    assert stray == []


def test_no_two_python_files_share_a_name():
    # conftest.py files are pytest's own: it imports each apart, and no test imports one.
    names = Counter(p.name for p in python_files() if p.name != "conftest.py")
    assert sorted(name for name, n in names.items() if n > 1) == []


def test_no_test_imports_another_test_module():
    found = []
    for p in python_files():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            modules = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                modules = [node.module]
            found += [f"{rel(p)} imports {m}" for m in modules if m.split(".")[0].startswith(("test_", "conftest"))]
    assert found == []


def test_the_readme_names_every_folder():
    text = (TESTS / "README.md").read_text(encoding="utf-8")
    assert [f for f in (*FOLDERS, "support") if f"`{f}/`" not in text] == []
