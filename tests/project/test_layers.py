"""The package's layers, read from its import graph (docs/design.md section 2).

Data flows one way: the map and search core (top-level modules) -> guidance/
(the model stages and the Planner) -> bench/ (datasets, the run, reports) ->
cli/ (flags only). Every import counts, also one made inside a function,
since that is where a cycle hides.
"""

import ast
from pathlib import Path

import mmp_astar

PACKAGE = Path(mmp_astar.__file__).resolve().parent
LAYERS = {"core": 0, "guidance": 1, "bench": 2, "cli": 3}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules():
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def import_pairs(name: str, path: Path):
    """(module, name) of every import in ``name``'s file, anywhere in it, the
    module resolved from a relative import; ``import m`` gives (m, "")."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from ((a.name, "") for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield from ((target, a.name) for a in node.names)


def imports_of(name: str, path: Path, known) -> set:
    """The package's modules that ``name`` imports (relative or absolute, anywhere in the file)."""
    out = set()
    for target, word in import_pairs(name, path):
        if target in known:
            out.add(target)
        if word and f"{target}.{word}" in known:  # `from . import cache`: a module, not a name
            out.add(f"{target}.{word}")
    out.discard(name)
    return out


def graph():
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


def layer(name: str) -> int:
    parts = name.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def test_the_folders_are_the_layers():
    names = set(modules())
    for expected in (
        "mmp_astar.search",
        "mmp_astar.maps",
        "mmp_astar.grids",
        "mmp_astar.render.vlm",
        "mmp_astar.render.results",
        "mmp_astar.guidance.planner",
        "mmp_astar.guidance.client",
        "mmp_astar.guidance.offline.coarse",
        "mmp_astar.bench.run",
        "mmp_astar.bench.results",
        "mmp_astar.bench.generate.writer",
        "mmp_astar.cli.main",
    ):
        assert expected in names


def test_no_module_imports_a_layer_above_its_own():
    upward = sorted(
        f"{a} imports {b}" for a, deps in graph().items() for b in deps if layer(b) > layer(a) and a != "mmp_astar"
    )
    assert upward == []


def test_the_package_root_imports_only_the_core():
    # `import mmp_astar` stays cheap and below every layer.
    assert {layer(b) for b in graph()["mmp_astar"]} == {0}


def test_no_import_cycle():
    g = graph()
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for dep in sorted(g[node]):
            # A package's __init__ that re-exports its own modules is not a cycle
            # with them (importing a submodule runs it first by design).
            if node.startswith(dep + "."):
                continue
            if state.get(dep) == "open":
                cycles.append(stack[stack.index(dep) :] + [dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = "done"

    for n in sorted(g):
        if n not in state:
            visit(n, [])
    assert cycles == []


def test_the_graph_reader_sees_imports_inside_functions(tmp_path):
    # The checks above are only as good as this reader: a lazy import counts.
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from .guidance.planner import Planner\n    from . import files\n")
    known = {"mmp_astar.guidance.planner": None, "mmp_astar.files": None}
    assert imports_of("mmp_astar.m", src, known) == {"mmp_astar.guidance.planner", "mmp_astar.files"}


def private_imports(name: str, path: Path) -> set:
    """What ``name`` imports from another layer that is private there: a name
    with a leading underscore (``_pct``), or any name of a private module
    (``mmp_astar._core``); dunders (``__version__``) are public."""

    def private(word: str) -> bool:
        return word.startswith("_") and not word.startswith("__")

    return {
        f"{target}.{word}" if word else target
        for target, word in import_pairs(name, path)
        if target.startswith("mmp_astar")
        and layer(target) != layer(name)
        and (private(word) or any(private(part) for part in target.split(".")))
    }


def test_the_cli_imports_no_private_name_of_another_layer():
    # The CLI only translates flags: what it calls below is the layers' public API.
    known = modules()
    found = sorted(
        f"{name} imports {what}"
        for name, path in known.items()
        if layer(name) == LAYERS["cli"]
        for what in private_imports(name, path)
    )
    assert found == []


def test_the_private_import_reader_sees_private_names_and_modules(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "from .. import __version__\n"
        "from .parser import _private_of_its_own_layer\n"
        "def f():\n"
        "    from ..bench.reports import _pct, fallback_flags\n"
        "    from .._core import parse_point\n"
        "    import mmp_astar._core\n"
    )
    assert private_imports("mmp_astar.cli.m", src) == {
        "mmp_astar.bench.reports._pct",
        "mmp_astar._core.parse_point",
        "mmp_astar._core",
    }
