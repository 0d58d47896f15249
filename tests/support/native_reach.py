"""Which test modules can reach the native core, read from the source, never
imported: the pytest stage under ASan + UBSan (scripts/test.sh) runs only the
tests marked ``native`` (tests/conftest.py marks them by this rule); the rest
(client, cache, transport, ...) run once, in the plain stage.

The rule is conservative. A test module reaches the core when one of these
is in it, or in a test helper module it imports, or in a conftest fixture it
takes:

- an import of a package name that reaches the core. A name of the package
  reaches it when it is ``mmp_astar._core`` or one of its names, or when its
  definition (a function, a class, an assignment, at the top of its module)
  uses such a name or imports one; re-exported and lazily exported names are
  followed to the module that defines them; a whole module (``import
  mmp_astar.x``, ``from mmp_astar import x``) reaches it when any of its
  names does, and ``import mmp_astar`` always does;
- a string that starts the core in another process (``mmp_plan``, the
  ``mmp`` script, ``-m mmp_astar.cli``, ``import mmp_astar`` for ``python
  -c``) or names a module that reaches it; a logger's name does not;
- an import whose target is not a constant string (``import_module(name)``,
  ``__import__``, ``runpy``, ``exec``, ``spec_from_file_location``).

Importing a package runs its ``__init__`` (and so loads ``_core``); that
alone does not count, since pytest imports every test module while
collecting, in the ASan stage too. A core object can only come from a call
of a name that reaches the core, so one passed along (a test's scene handed
to a parser) is seen where it was made.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import re
from functools import lru_cache
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGE = "mmp_astar"
CORE = f"{PACKAGE}._core"
RUNS_CORE = re.compile(r"mmp_plan|^(.*/)?mmp$|mmp_astar\.(cli|_core)|(import|from) mmp_astar")
MODULE_NAME = re.compile(r"mmp_astar(\.\w+)*")
DYNAMIC_CALLS = {"import_module", "__import__", "importorskip", "exec", "run_module", "run_path"}
BY_PATH = {"exec", "run_path", "spec_from_file_location"}


class Tree:
    """The package sources (``python/``) and the tests folder the rule reads."""

    def __init__(self, src: Path = REPO / "python", tests: Path = REPO / "tests"):
        self.src, self.tests = Path(src), Path(tests)
        self._memo: dict = {}

    # -- where a module's source is -------------------------------------------------
    def package_file(self, name: str) -> Path | None:
        base = self.src.joinpath(*name.split("."))
        for path in (base.with_suffix(".py"), base / "__init__.py"):
            if path.is_file():
                return path
        return None

    def helper_file(self, name: str, near: Path) -> Path | None:
        """A test helper imported by its bare name, looked up where sys.path has
        it under pytest: the test's own folder, tests/support (pyproject's
        ``pythonpath``), then tests/ (its conftest)."""
        if "." in name:
            return None
        for folder in (near.parent, self.tests / "support", self.tests):
            if (folder / f"{name}.py").is_file():
                return folder / f"{name}.py"
        return None

    # -- package names ----------------------------------------------------------------
    def module_reaches(self, module: str) -> bool:
        """Whether some name of package module ``module`` reaches the core."""
        if module == CORE or module.startswith(CORE + "."):
            return True
        return any(self.names(module).values())

    def name_reaches(self, module: str, name: str) -> bool:
        """Whether ``from module import name`` gives something that reaches the core."""
        if module == CORE or module.startswith(CORE + ".") or f"{module}.{name}" == CORE:
            return True
        if name != "*" and self.package_file(f"{module}.{name}") is not None:
            return self.module_reaches(f"{module}.{name}")
        names = self.names(module)
        if name in names:
            return names[name]
        path = self.package_file(module)
        lazy = _lazy_exports(_parse(path)) if path is not None and path.name == "__init__.py" else {}
        if name in lazy:
            return self.name_reaches(module, lazy[name])  # the submodule that defines it
        if lazy:  # an unknown name of a lazily exporting package: any of its modules may give it
            return any(self.module_reaches(f"{module}.{sub}") for sub in set(lazy.values()))
        return self.module_reaches(module)

    def names(self, module: str) -> dict:
        """{top-level name: whether it reaches the core} of a package module."""
        key = ("names", module)
        if key in self._memo:
            return self._memo[key]
        self._memo[key] = {}  # an import cycle adds nothing
        path = self.package_file(module)
        if path is None:
            return {}
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        self._memo[key] = self._bindings(_parse(path), path, package)
        return self._memo[key]

    def _bindings(self, tree: ast.Module, path: Path, package: str | None) -> dict:
        """{name: reaches} for the top-level statements of a file, to a fixpoint
        over the names each definition uses."""
        lazy_init = path.name == "__init__.py" and bool(_lazy_exports(tree))
        direct, uses = {}, {}
        for stmt in tree.body:
            bound = _bound_names(stmt)
            if not bound:
                continue
            reaches = self._statement_reaches(stmt, path, package, lazy_init)
            used = _names_used(stmt)
            for name in bound:
                direct[name] = direct.get(name, False) or reaches
                uses[name] = uses.get(name, set()) | used
        native = {name for name, r in direct.items() if r}
        grew = True
        while grew:
            grew = False
            for name, used in uses.items():
                if name not in native and used & native:
                    native.add(name)
                    grew = True
        return {name: name in native for name in direct}

    def _statement_reaches(self, stmt: ast.AST, path: Path, package: str | None, lazy_init: bool = False) -> bool:
        """Whether one statement reaches the core by what it imports, loads or names itself."""
        in_package = package is not None and path.is_relative_to(self.src)
        docstrings = _docstrings(stmt)
        for node in ast.walk(stmt):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if self._import_reaches(alias.name, alias.asname is None, path):
                        return True
            elif isinstance(node, ast.ImportFrom):
                base = _absolute(node, package)
                if base is not None and any(self._from_reaches(base, a.name, path) for a in node.names):
                    return True
            elif isinstance(node, ast.Call) and _called_name(node) in DYNAMIC_CALLS | BY_PATH:
                if lazy_init:
                    continue  # the lazy exports: followed by name_reaches
                target = node.args[0] if node.args else None
                if _called_name(node) in BY_PATH or not (
                    isinstance(target, ast.Constant) and isinstance(target.value, str)
                ):
                    return True
                if self._import_reaches(target.value, False, path):
                    return True
            elif not in_package and isinstance(node, ast.Constant) and isinstance(node.value, str):
                if id(node) not in docstrings and self._string_reaches(node.value):
                    return True
        return False

    def _string_reaches(self, text: str) -> bool:
        if RUNS_CORE.search(text):
            return True
        return MODULE_NAME.fullmatch(text) is not None and (text == PACKAGE or self.module_reaches(text))

    def _import_reaches(self, name: str, binds_top: bool, path: Path) -> bool:
        top = name.partition(".")[0]
        if top == PACKAGE:
            # `import mmp_astar.x` binds `mmp_astar`, and with it every name
            # the package exports (its search, Grid, ...).
            return binds_top or name == PACKAGE or self.module_reaches(name)
        helper = self.helper_file(name, path)
        return helper is not None and self.file_reaches(helper)

    def _from_reaches(self, base: str, name: str, path: Path) -> bool:
        if base.partition(".")[0] == PACKAGE:
            return self.name_reaches(base, name)
        helper = self.helper_file(base, path)
        if helper is None:
            return False
        if helper.name == "conftest.py":
            return name in self.native_fixtures(helper)
        return self.file_reaches(helper)

    # -- test modules and their helpers -----------------------------------------------
    def file_reaches(self, path: Path) -> bool:
        """Whether test module (or helper) ``path`` may run native code."""
        path = Path(path).resolve()
        key = ("file", path)
        if key not in self._memo:
            self._memo[key] = False
            tree = _parse(path)
            self._memo[key] = self._statement_reaches(tree, path, None) or self._uses_native_fixture(tree, path)
        return self._memo[key]

    def native_fixtures(self, conftest: Path) -> set:
        """The names a conftest defines (fixtures, helpers, imported names) that reach the core."""
        key = ("fixtures", Path(conftest).resolve())
        if key not in self._memo:
            self._memo[key] = set()
            names = self._bindings(_parse(conftest), Path(conftest), None)
            self._memo[key] = {name for name, reaches in names.items() if reaches}
        return self._memo[key]

    def _uses_native_fixture(self, tree: ast.AST, path: Path) -> bool:
        """Whether a function of ``path`` takes a fixture of a conftest above it that reaches the core."""
        native = set()
        folder = path.parent
        while True:
            conftest = folder / "conftest.py"
            if conftest.is_file() and conftest != path:
                native |= self.native_fixtures(conftest)
            if folder == self.tests or folder == folder.parent:
                break
            folder = folder.parent
        if not native:
            return False
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if {a.arg for a in node.args.args + node.args.kwonlyargs} & native:
                    return True
            elif isinstance(node, ast.Constant) and node.value in native:  # usefixtures("name")
                return True
        return False


def _parse(path: Path) -> ast.Module:
    # Read again when the file changed (the rule runs again in one process in its tests).
    st = Path(path).stat()
    return _parse_once(str(path), st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=None)
def _parse_once(path: str, size: int, mtime_ns: int) -> ast.Module:
    return ast.parse(Path(path).read_text(encoding="utf-8"), filename=path)


def _bound_names(stmt: ast.AST) -> set:
    """The names a top-level statement binds (a def, a class, an import, an
    assignment, or any of these inside an if/try/with at the top)."""
    if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {stmt.name}
    if isinstance(stmt, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).partition(".")[0] for a in stmt.names if a.name != "*"}
    if isinstance(stmt, ast.If) and "TYPE_CHECKING" in ast.unparse(stmt.test):
        return set()  # imports for the type checker only: never run
    names = set()
    for node in ast.walk(stmt):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).partition(".")[0] for a in node.names if a.name != "*"}
    return names


def _names_used(node: ast.AST) -> set:
    """The names a statement uses when it runs: annotations left out (they are
    not evaluated), the parameters of functions in (a fixture's are fixtures)."""
    names = set()
    todo = [node]
    while todo:
        n = todo.pop()
        if isinstance(n, ast.Name):
            names.add(n.id)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names |= {a.arg for a in n.args.posonlyargs + n.args.args + n.args.kwonlyargs}
        for field, value in ast.iter_fields(n):
            if field in ("annotation", "returns"):
                continue
            for child in value if isinstance(value, list) else [value]:
                if isinstance(child, ast.AST):
                    todo.append(child)
    return names


def _docstrings(tree: ast.AST) -> set:
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                found.add(id(first.value))
    return found


def _absolute(node: ast.ImportFrom, package: str | None) -> str | None:
    if not node.level:
        return node.module
    if package is None:
        return node.module  # a relative import beside a test: a helper module there
    parts = package.split(".")
    if node.level > 1:
        parts = parts[: -(node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _called_name(node: ast.Call) -> str | None:
    func = node.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def _lazy_exports(tree: ast.Module) -> dict:
    """A package's ``{name: submodule}`` table of names loaded on first use."""
    table = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict):
            pairs = list(zip(node.value.keys, node.value.values))
            if pairs and all(isinstance(k, ast.Constant) and isinstance(v, ast.Constant) for k, v in pairs):
                table.update({k.value: v.value for k, v in pairs if isinstance(v.value, str)})
    return table


def native_files(paths, src: Path = REPO / "python", tests: Path = REPO / "tests", cache: Path | None = None) -> set:
    """The files among ``paths`` (test modules) that reach the core. With
    ``cache``, the answer is kept in that JSON file under a key made of every
    source's size and modification time, so that the pytest processes of a
    run (one a worker) read the sources once."""
    paths = sorted({str(Path(p).resolve()) for p in paths})
    key = None
    if cache is not None:
        stamp = hashlib.sha256()
        for folder in (Path(src), Path(tests)):
            for source in sorted(folder.rglob("*.py")):
                st = source.stat()
                stamp.update(f"{source}:{st.st_size}:{st.st_mtime_ns}\n".encode())
        stamp.update("\n".join(paths).encode())
        key = stamp.hexdigest()
        try:
            stored = json.loads(Path(cache).read_text())
            if stored.get("key") == key:
                return set(stored["native"])
        except (OSError, ValueError, KeyError, AttributeError):
            pass
    tree = Tree(src, tests)
    native = {p for p in paths if tree.file_reaches(Path(p))}
    if cache is not None:
        try:
            Path(cache).parent.mkdir(parents=True, exist_ok=True)
            part = Path(cache).with_name(f"{Path(cache).name}.{os.getpid()}")
            part.write_text(json.dumps({"key": key, "native": sorted(native)}))
            os.replace(part, cache)
        except OSError:
            pass  # a read-only checkout: the next process reads the sources again
    return native


class NativeWatch:
    """Sees a test that the rule leaves out of the ASan stage reach the core
    anyway (tests/conftest.py arms it around such tests when
    MMP_CHECK_NATIVE_RULE=1; scripts/test.sh sets it in the plain stage): a
    call of a function or method of ``mmp_astar._core`` (a profile hook, in
    the test's thread and the threads it starts), a construction of one of its
    classes (their metaclass's call), a process started with a command line
    that runs the core. Not seen: properties and operators of a core object
    (but the object came from a call that is seen), and a core function
    called from C (``map(grid.blocked, ...)``, a ``functools.partial``)."""

    def __init__(self):
        import sys
        import threading

        self._sys, self._threading = sys, threading
        self.hits: list = []
        self.armed = False
        from mmp_astar import _core

        meta = type(_core.Grid)
        original = meta.__call__
        watch = self

        def construct(cls, *args, **kwargs):
            if watch.armed and getattr(cls, "__module__", None) == CORE:
                watch.hits.append(f"{cls.__name__}(...)")
            return original(cls, *args, **kwargs)

        meta.__call__ = construct
        sys.addaudithook(self._audit)

    def _profile(self, frame, event, arg):
        if event == "c_call" and self.armed:
            owner = getattr(arg, "__self__", None)
            if getattr(arg, "__module__", None) == CORE or type(owner).__module__ == CORE:
                self.hits.append(f"{getattr(arg, '__name__', arg)}()")

    def _audit(self, event, args):
        if not self.armed:
            return
        if event in ("subprocess.Popen", "os.posix_spawn", "os.exec", "os.system"):
            words = args[1] if event != "os.system" and len(args) > 1 else args[:1]
            words = [words] if isinstance(words, (str, bytes)) else list(words or [])
            text = " ".join(w.decode(errors="replace") if isinstance(w, bytes) else str(w) for w in words)
            if RUNS_CORE.search(text) or any(RUNS_CORE.search(str(w)) for w in words):
                self.hits.append(f"a process: {text[:80]}")

    def arm(self):
        self.hits = []
        self.armed = True
        self._sys.setprofile(self._profile)
        self._threading.setprofile(self._profile)

    def disarm(self) -> list:
        self.armed = False
        self._sys.setprofile(None)
        self._threading.setprofile(None)
        return sorted(set(self.hits))
