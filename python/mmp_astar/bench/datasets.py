"""A benchmark's queries: a folder of query files (groups = sub-folders), an
LLM-A* environment list, or a MovingAI .scen, as ``Item``s with stable query
ids (results.jsonl and ``--resume`` match on them); a query that cannot be
planned is an Item with a problem, reported as a row.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Tuple

from ..errors import InputError
from ..maps import DEFAULT_DIAGONAL, Scene, load_maps
from ..search import Point, cell_problem

# ------------------------------------------------------------------ dataset


@dataclass
class Item:
    """One query of a dataset. ``problem`` is (reason, message) when the query
    cannot be planned (its file is unreadable or malformed, its start or goal
    is blocked or outside the map): it becomes an error row, not a search."""

    group: str
    name: str
    scene: Optional[Scene]
    start: Optional[Point]
    goal: Optional[Point]
    qid: str = ""  # unique in the dataset; what --resume matches
    index: int = 0  # position in the dataset (report order)
    map_id: str = ""  # the queries of one map share its guide's one-off build
    problem: Optional[Tuple[str, str]] = None
    reference_length: Optional[float] = None  # a MovingAI .scen's optimal length for this query


def _natural_key(text: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


# Files a dataset folder may hold that are not queries: gen's manifest and
# the files a benchmark writes into its --out (which may sit inside a dataset).
NOT_QUERIES = {"manifest.json", "run.json", "summary.json", "robustness.json"}


def _query_files(root: Path) -> List[Path]:
    """The .json query files under a folder: hidden files and folders, and
    benchmark output folders (they hold a run.json) left out."""
    files = []
    for p in root.rglob("*.json"):
        rel = p.relative_to(root)
        if p.is_dir():  # a folder named x.json: its files are found on their own
            continue
        if any(part.startswith(".") for part in rel.parts) or p.name in NOT_QUERIES:
            continue
        if any((root.joinpath(*rel.parts[:i]) / "run.json").is_file() for i in range(1, len(rel.parts))):
            continue
        files.append(p)
    return sorted(files, key=lambda p: _natural_key(str(p.relative_to(root))))


def _file_problem(group: str, f: Path, qid: str, reason: str, message: str) -> Item:
    """The one Item of a query file that gives no query (its row is an error row)."""
    return Item(group, f.stem, None, None, None, qid=qid, problem=(reason, message))


def _file_items(f: Path, rel: Path, root_name: str, compat: Optional[str]) -> List[Item]:
    """The Items of one query file of a folder: its queries, or one Item with
    the problem when it cannot be read or holds none. Query ids: the file's
    path without .json for one query, PATH#N for each query of a list."""
    group = rel.parts[0] if len(rel.parts) > 1 else root_name
    base = rel.with_suffix("").as_posix()
    try:
        scenes = load_maps(str(f), compat=compat)
    except InputError as exc:
        unreadable = "cannot read" in str(exc)
        return [_file_problem(group, f, base, "unreadable file" if unreadable else "malformed file", str(exc))]
    queries = [(si, scene, q) for si, scene in enumerate(scenes) for q in scene.queries]
    if not queries:
        return [_file_problem(group, f, base, "malformed file", f"{rel.as_posix()}: holds no query")]
    items = []
    for qi, (si, scene, q) in enumerate(queries):
        one = len(queries) == 1
        map_id = base if len(scenes) == 1 else f"{base}@{si}"
        items.append(
            Item(
                group,
                f.stem if one else f"{f.stem}_q{qi}",
                scene,
                q.start,
                q.goal,
                qid=base if one else f"{base}#{qi}",
                map_id=map_id,
            )
        )
    return items


def load_dataset(path: str, compat: Optional[str] = None, only: Optional[Iterable[str]] = None) -> List[Item]:
    """Queries of a dataset: a folder of query files (groups = sub-folders),
    an LLM-A* environment list, or a MovingAI .scen (``compat``: as for
    ``maps.load_maps``). In a folder, a file that cannot be read is one Item
    with a problem; so is every query whose start or goal is blocked or
    outside the map. ``only``: just these query ids (in a folder, only the
    files that give them are read: report.html redraws a few queries of a
    large run)."""
    root = Path(path)
    items: List[Item] = []
    wanted = None if only is None else set(only)
    if root.is_dir():
        files = _query_files(root)
        if not files:
            raise InputError(f"{path}: no .json query files in this folder")
        # A file's queries are its path without .json (one query) or PATH#N.
        bases = None if wanted is None else wanted | {q.rsplit("#", 1)[0] for q in wanted}
        owner: Dict[str, str] = {}  # qid -> the file that gave it
        for f in files:
            rel = f.relative_to(root)
            if bases is not None and rel.with_suffix("").as_posix() not in bases:
                continue
            found = _file_items(f, rel, root.name, compat)
            for it in found:
                # results.jsonl and --resume know a query by its id alone: g/a.json's
                # second query (g/a#1) and a file g/a#1.json would be counted as one
                # query and a resumed run would skip the one that never ran.
                other = owner.setdefault(it.qid, rel.as_posix())
                if other != rel.as_posix():
                    raise InputError(
                        f"{path}: {other} and {rel.as_posix()} both give query id {it.qid!r}; rename one of the files"
                    )
            items.extend(found)
    else:
        if not root.exists():
            raise InputError(f"{path}: no such file or folder")
        scenes = load_maps(str(root), compat=compat)
        for si, scene in enumerate(scenes):
            for qi, q in enumerate(scene.queries):
                name = f"map{si}_q{qi}" if len(scenes) > 1 else f"q{qi}"
                items.append(
                    Item(
                        root.stem,
                        name,
                        scene,
                        q.start,
                        q.goal,
                        qid=name,
                        map_id=f"map{si}",
                        reference_length=q.optimal_length,
                    )
                )
    if not any(it.scene is not None for it in items):
        raise InputError(f"{path}: the dataset holds no query that can be read")
    if wanted is not None:
        items = [it for it in items if it.qid in wanted]
    for i, it in enumerate(items):
        it.index = i
        if it.problem is None:
            it.problem = cell_problem(it.scene, it.start, "start") or cell_problem(it.scene, it.goal, "goal")
    return items


def dataset_diagonal(items: List[Item]) -> str:
    """The diagonal rule of the dataset's map format (``Scene.diagonal_convention``):
    no-corner-cut for a MovingAI .scen or .map, always for the others. A
    folder holds only .json files, so one dataset has one format; should
    conventions ever differ, the core's default is kept."""
    rules = {it.scene.diagonal_convention for it in items if it.scene is not None}
    return rules.pop() if len(rules) == 1 else DEFAULT_DIAGONAL


def dataset_fingerprint(path: str) -> str:
    """SHA-256 over a dataset's query files (relative path and bytes): a resumed
    run must read the same queries."""
    return dataset_digests(path)[0]


def dataset_digests(path: str) -> Tuple[str, Dict[str, str]]:
    """(``dataset_fingerprint``, each query file's SHA-256 by its relative
    path): the fingerprint compares two runs' datasets, the files say which
    query files differ when they do (run.json keeps them), in one read."""
    import hashlib

    root = Path(path)
    h = hashlib.sha256()
    digests: Dict[str, str] = {}
    files = _query_files(root) if root.is_dir() else [root]
    for f in files:
        name = str(f.relative_to(root) if root.is_dir() else f.name)
        h.update(name.encode("utf-8", "surrogateescape") + b"\0")
        try:
            data = f.read_bytes()
        except OSError:
            data = b"<unreadable>"
        h.update(data)
        h.update(b"\0")
        digests[name] = hashlib.sha256(data).hexdigest()
    return h.hexdigest(), digests
