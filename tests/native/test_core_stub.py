"""_core.pyi against the built extension: parameter names, order, keyword-only
marks and which have defaults, for every function and method.

mypy.stubtest (the CI stage; see python/mmp_astar/_core.stubtest-allowlist)
compares names, classes and properties, but pybind11 functions carry no
__text_signature__, so it cannot see their parameters. pybind11 writes each
signature as the first line of the docstring; that line is compared here.
"""

from __future__ import annotations

import ast
import inspect
import os
import re

import pytest

from mmp_astar import _core

STUB = os.path.join(os.path.dirname(_core.__file__), "_core.pyi")


def split_top(text: str) -> list[str]:
    """Splits at the commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
            continue
        cur += ch
    if cur.strip():
        parts.append(cur.strip())
    return parts


def runtime_params(obj) -> list[str]:
    """['name', 'name=', '*', ...] from pybind11's signature line."""
    line = obj.__doc__.splitlines()[0]
    inner = line[line.index("(") + 1 : line.rindex(") ->")]
    out = []
    for p in split_top(inner):
        if p == "*":
            out.append("*")
            continue
        name = p.split(":", 1)[0].strip()
        out.append(name + ("=" if "=" in p.split(":", 1)[1] else ""))
    return out


def stub_params(fn: ast.FunctionDef) -> list[str]:
    a = fn.args
    pos = a.posonlyargs + a.args
    # pybind11 calls a parameter bound without py::arg "argN" (N from 0, self
    # not counted); it cannot be passed by keyword, so the stub makes it
    # positional-only and its own name does not matter.
    names = [f"arg{i - 1}" if i < len(a.posonlyargs) and p.arg != "self" else p.arg for i, p in enumerate(pos)]
    out = [n + ("=" if i >= len(pos) - len(a.defaults) else "") for i, n in enumerate(names)]
    if a.kwonlyargs:
        out.append("*")
        out += [p.arg + ("" if d is None else "=") for p, d in zip(a.kwonlyargs, a.kw_defaults)]
    return out


def stub_functions():
    tree = ast.parse(open(STUB).read())
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            yield node.name, None, node
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and not item.decorator_list:
                    yield item.name, node.name, item


CASES = list(stub_functions()) if os.path.exists(STUB) else []


@pytest.mark.skipif(not CASES, reason="no _core.pyi next to the extension")
@pytest.mark.parametrize("name, cls, fn", CASES, ids=[f"{c}.{n}" if c else n for n, c, _ in CASES])
def test_stub_parameters_match_the_binding(name, cls, fn):
    owner = getattr(_core, cls) if cls else _core
    obj = inspect.getattr_static(owner, name)
    assert runtime_params(obj) == stub_params(fn)


def docstrings(module):
    """(name, docstring) of every function, method and property of ``module``."""
    for name, value in sorted(vars(module).items()):
        if name.startswith("__"):
            continue
        if not inspect.isclass(value):
            yield name, getattr(value, "__doc__", None) or ""
            continue
        for attr, member in sorted(vars(value).items()):
            if isinstance(member, property):
                member = member.fget
            yield f"{name}.{attr}", getattr(member, "__doc__", None) or ""


def test_signatures_name_python_types_only():
    # pybind11 writes a parameter or result whose class was not registered yet
    # under its C++ name (mmp::Grid): the binding registers a class before any
    # signature that names it.
    cpp_names = {
        name: re.findall(r"\b(?:mmp|std|Eigen|pybind11)::[\w:<>, ]+", doc)
        for name, doc in docstrings(_core)
        if re.search(r"\b(?:mmp|std|Eigen|pybind11)::", doc)
    }
    assert cpp_names == {}
