"""The dataset generator (mmp gen): complexity, scale and irregular sets."""

import json
import math
import os
import statistics
from collections import deque
from pathlib import Path

import numpy as np
import pytest

import mmp_astar
from mmp_astar.bench import generate as D
from mmp_astar.bench.generate import writer as W
from mmp_astar.bench.generate.layout import _Rng
from mmp_astar.errors import InputError

SEED = 0
PER_LEVEL = 10


def _generate(tmp_path_factory, kind, seed=SEED, per_level=PER_LEVEL):
    out = tmp_path_factory.mktemp(f"{kind}_{seed}") / "data"
    manifest = D.generate(kind, per_level, seed, out)
    return out, manifest


@pytest.fixture(scope="module")
def complexity(tmp_path_factory):
    return _generate(tmp_path_factory, "complexity")


@pytest.fixture(scope="module")
def scale(tmp_path_factory):
    return _generate(tmp_path_factory, "scale", per_level=6)


@pytest.fixture(scope="module")
def irregular(tmp_path_factory):
    return _generate(tmp_path_factory, "irregular")


def _files(root: Path):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


def _scenes(root: Path, group: str):
    files = sorted((root / group).glob("query_*.json"), key=lambda p: int(p.stem.split("_")[1]))
    return [mmp_astar.load_map(str(f)) for f in files]


def _components(occ: np.ndarray, eight: bool = False):
    """Labels of free cells (-1 blocked), independent of the generator's own helper."""
    h, w = occ.shape
    lab = -np.ones((h, w), dtype=int)
    steps = [(0, 1), (1, 0), (0, -1), (-1, 0)]
    if eight:
        steps += [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    n = 0
    for y0 in range(h):
        for x0 in range(w):
            if occ[y0, x0] or lab[y0, x0] >= 0:
                continue
            lab[y0, x0] = n
            q = deque([(y0, x0)])
            while q:
                y, x = q.popleft()
                for dy, dx in steps:
                    yy, xx = y + dy, x + dx
                    if 0 <= yy < h and 0 <= xx < w and not occ[yy, xx] and lab[yy, xx] < 0:
                        lab[yy, xx] = n
                        q.append((yy, xx))
            n += 1
    return lab, n


def _barrier_occupancy(scene) -> np.ndarray:
    """Border plus barriers only (no irregular obstacles)."""
    occ = np.zeros((scene.height, scene.width), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for y, x0, x1 in scene.horizontal_barriers:
        occ[y, x0 : x1 + 1] = True
    for x, y0, y1 in scene.vertical_barriers:
        occ[y0 : y1 + 1, x] = True
    return occ


def _count_2x2(occ: np.ndarray) -> int:
    return int((occ[:-1, :-1] & occ[1:, :-1] & occ[:-1, 1:] & occ[1:, 1:]).sum())


def _barrier_set(scene):
    return {("h", *b) for b in scene.horizontal_barriers} | {("v", *b) for b in scene.vertical_barriers}


# ------------------------------------------------------------------ determinism, files


@pytest.mark.parametrize("kind", D.DATASET_KINDS)
def test_same_seed_gives_identical_bytes(tmp_path, kind):
    a, b = tmp_path / "a", tmp_path / "b"
    D.generate(kind, 3, 7, a)
    D.generate(kind, 3, 7, b)
    assert _files(a) == _files(b)
    assert len(_files(a)) == 5 * 3 + 1
    for rel in _files(a):
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def test_different_seeds_give_different_maps():
    l0, l1 = D.complexity_layouts(0), D.complexity_layouts(1)
    assert [s for s in l0[-1].segments] != [s for s in l1[-1].segments]
    assert not np.array_equal(l0[-1].occupancy(), l1[-1].occupancy())
    d0, d1 = D.build("complexity", 2, 0), D.build("complexity", 2, 1)
    assert d0["level_5"][1] != d1["level_5"][1]
    # seeds that random.Random would fold together (negative vs positive) stay apart
    assert D.complexity_layouts(-1)[-1].segments != D.complexity_layouts(1)[-1].segments


def test_layout_is_what_files_hold(complexity):
    root, manifest = complexity
    layouts = D.complexity_layouts(SEED)
    for level, lay in enumerate(layouts, 1):
        hs, vs = lay.barriers()
        for scene in _scenes(root, f"level_{level}"):
            assert scene.horizontal_barriers == hs and scene.vertical_barriers == vs
            assert np.array_equal(scene.occupancy, lay.occupancy())


@pytest.mark.parametrize("which", ["complexity", "scale", "irregular"])
def test_files_load_and_manifest(which, request):
    root, manifest = request.getfixturevalue(which)
    on_disk = json.loads((root / "manifest.json").read_text())
    assert on_disk == manifest
    assert manifest["kind"] == which and manifest["seed"] == SEED
    assert manifest["generator_version"] == D.GENERATOR_VERSION
    prefix = "scale" if which == "scale" else "level"
    names = [g["dir"] for g in manifest["groups"]]
    assert names == [f"{prefix}_{n}" for n in range(1, 6)]
    assert sorted(p.name for p in root.iterdir()) == sorted(names + ["manifest.json"])
    for g in manifest["groups"]:
        scenes = _scenes(root, g["dir"])
        assert len(scenes) == manifest["per_level"] == g["queries"] == manifest["files"][g["dir"]]
        rows, cols = g["size"]
        for s in scenes:
            assert (s.width, s.height) == (cols + 1, rows + 1)
            assert len(s.queries) == 1 and s.barrier_source == "barriers"
            assert len(s.horizontal_barriers) + len(s.vertical_barriers) == g["barriers"]
            assert len(s.irregular_obstacles) == g["irregular_obstacles"]
    if which == "scale":
        assert [tuple(g["size"]) for g in manifest["groups"]] == list(D.SCALE_SIZES)
    else:
        assert all(
            g["size"] == [60, 100] and g["range_x"] == [0, 101] and g["range_y"] == [0, 61] for g in manifest["groups"]
        )


# ------------------------------------------------------------------ complexity levels


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 11])
def test_levels_are_nested_and_differ_by_2_or_3_clusters(seed):
    layouts = D.complexity_layouts(seed)
    assert len(layouts) == 5
    counts = [len(layout.clusters) for layout in layouts]
    assert counts[-1] in (12, 13), counts
    assert counts[0] >= 3
    for lo, hi in zip(layouts, layouts[1:]):
        assert len(hi.clusters) - len(lo.clusters) in (2, 3), counts
        assert set(lo.clusters) <= set(hi.clusters)
        assert set(lo.segments) <= set(hi.segments)
    for lay in layouts:
        for cl in lay.clusters:
            assert 1 <= len(cl.segments) <= 4
            # a cluster is connected: every wall shares a cell with another one (or is alone)
            if len(cl.segments) > 1:
                for s in cl.segments:
                    assert any(D.segment_distance(s, t) == 0 for t in cl.segments if t is not s)


def test_level_barrier_sets_nested_in_files(complexity):
    root, _ = complexity
    sets = [_barrier_set(_scenes(root, f"level_{n}")[0]) for n in range(1, 6)]
    for lo, hi in zip(sets, sets[1:]):
        assert lo < hi


@pytest.mark.parametrize("seed", [0, 1, 2, 5])
def test_walls_one_cell_thick_and_free_space_connected(seed):
    for lay in D.complexity_layouts(seed):
        occ = lay.occupancy()
        assert _count_2x2(occ) == 0  # walls one cell thick; no wall runs along another or the border
        assert _components(occ)[1] == 1
        assert _components(occ, eight=True)[1] == 1
        # walls that do not share a cell keep at least CLEARANCE - 1 free cells between them
        segs = lay.border() + lay.segments
        for i, a in enumerate(segs):
            for b in segs[i + 1 :]:
                d = D.segment_distance(a, b)
                assert d == 0 or d >= D.CLEARANCE


def test_level5_has_dead_ends_and_border_walls():
    kinds = [c.kind for c in D.complexity_layouts(SEED)[-1].clusters]
    assert kinds.count("wall") >= 2
    assert sum(k in ("U", "trap", "E") for k in kinds) >= 3


# ------------------------------------------------------------------ pairs


def _check_pairs(scenes):
    pairs = set()
    for s in scenes:
        occ = s.occupancy
        start, goal = s.queries[0].start, s.queries[0].goal
        for x, y in (start, goal):
            assert 0 < x < s.width - 1 and 0 < y < s.height - 1
            assert not occ[y, x]
        assert not mmp_astar.segment_free(s.grid, start, goal)
        assert math.dist(start, goal) >= math.hypot(s.width, s.height) / 3
        for diagonal in ("always", "never"):
            assert mmp_astar.search(s.grid, start, goal, diagonal=diagonal).found
        pairs.add((start, goal))
    assert len(pairs) == len(scenes)  # distinct within a group
    return [(s.queries[0].start, s.queries[0].goal) for s in scenes]


@pytest.mark.parametrize("which", ["complexity", "scale", "irregular"])
def test_pairs_satisfy_their_rules(which, request):
    root, manifest = request.getfixturevalue(which)
    for g in manifest["groups"]:
        _check_pairs(_scenes(root, g["dir"]))


def test_levels_share_their_queries(complexity, irregular):
    for root, _ in (complexity, irregular):
        lists = [[s.queries[0] for s in _scenes(root, f"level_{n}")] for n in range(1, 6)]
        assert all(one == lists[0] for one in lists)


def test_sample_pairs_refuses_a_map_without_pairs():
    occ = np.ones((10, 10), bool)
    occ[1:-1, 1:-1] = False  # empty room: every straight segment is free
    with pytest.raises(mmp_astar.MMPError):
        D.sample_pairs(occ, 1, _Rng("t"))


# ------------------------------------------------------------------ scale


def test_scale_sizes_and_same_topology(scale):
    root, manifest = scale
    base = D.complexity_layouts(SEED)[-1]
    base_occ = base.occupancy()
    base_lab4, n4 = _components(base_occ)
    base_lab8, n8 = _components(base_occ, eight=True)
    # base lattice points (even coordinates) free at the base, and the region each lies in
    pts = [(x, y) for y in range(2, base.height, 6) for x in range(2, base.width, 6) if not base_occ[y, x]]
    for g in manifest["groups"]:
        scene = _scenes(root, g["dir"])[0]
        rows, cols = g["size"]
        assert scene.occupancy.shape == (rows + 1, cols + 1)
        occ = _barrier_occupancy(scene)
        assert np.array_equal(occ, scene.occupancy)
        assert _count_2x2(occ) == 0, g["dir"]  # walls stay one cell thick
        lab4, m4 = _components(occ)
        lab8, m8 = _components(occ, eight=True)
        assert (m4, m8) == (n4, n8), g["dir"]
        # same regions: points in one region at the base are in one region here, and vice versa
        mapped = [D.scale_point(p, base, cols, rows) for p in pts]
        assert all(not occ[y, x] for x, y in mapped)
        assert len(pts) > 50
        for (p, q), (mp, mq) in zip(zip(pts, pts[1:]), zip(mapped, mapped[1:])):
            same_base = base_lab8[p[1], p[0]] == base_lab8[q[1], q[0]]
            assert same_base == (lab8[mp[1], mp[0]] == lab8[mq[1], mq[0]])
            assert (base_lab4[p[1], p[0]] == base_lab4[q[1], q[0]]) == (lab4[mp[1], mp[0]] == lab4[mq[1], mq[0]])


def test_scale_keeps_touching_walls_touching(scale):
    base = D.complexity_layouts(SEED)[-1]
    for rows, cols in D.SCALE_SIZES:
        scaled = D.scale_layout(base, cols, rows)
        assert D.topology_changes(base, scaled) == []
        for b, s in zip(base.segments, scaled.segments):
            assert b.axis == s.axis
            ext = base.width if b.axis == "h" else base.height
            sext = cols if b.axis == "h" else rows
            # an end on the border stays on the border (no new gap) and vice versa
            assert (b.lo == 0) == (s.lo == 0) and (b.hi == ext) == (s.hi == sext)
    # the files hold exactly these layouts
    root, manifest = scale
    for g, (rows, cols) in zip(manifest["groups"], D.SCALE_SIZES):
        hs, vs = D.scale_layout(base, cols, rows).barriers()
        scene = _scenes(root, g["dir"])[0]
        assert scene.horizontal_barriers == hs and scene.vertical_barriers == vs


def test_scale_pairs_are_the_same_queries(scale):
    root, manifest = scale
    base = D.complexity_layouts(SEED)[-1]
    groups = [_check_pairs(_scenes(root, g["dir"])) for g in manifest["groups"]]
    base_pairs = groups[1]  # 60 x 100 is the base map itself (factor 1)
    assert manifest["groups"][1]["factor"] == 1.0
    for (rows, cols), pairs in zip(D.SCALE_SIZES, groups):
        want = [(D.scale_point(s, base, cols, rows), D.scale_point(g, base, cols, rows)) for s, g in base_pairs]
        assert pairs == want


def _hand_layout():
    """Odd coordinates, a T, an L corner, ends on the border, a closed room."""
    S = D.Segment
    return D.WallLayout(
        101,
        61,
        [
            D.Cluster("wall", (S("v", 37, 0, 33), S("h", 33, 37, 55))),  # border wall with a hook
            D.Cluster("T", (S("h", 47, 11, 29), S("v", 19, 47, 61))),  # T standing on the bottom border
            D.Cluster("room", (S("v", 81, 0, 15), S("h", 15, 81, 101))),  # closes a room in a corner
            D.Cluster("L", (S("h", 25, 63, 73), S("v", 63, 25, 44))),
        ],
    )


@pytest.mark.parametrize("size", [(61, 101), (47, 83), (122, 202), (150, 250), (300, 500)])
def test_scale_layout_never_opens_gaps(size):
    rows, cols = size
    base = _hand_layout()
    scaled = D.scale_layout(base, cols, rows)
    assert D.topology_changes(base, scaled) == []
    occ = scaled.occupancy()
    assert _count_2x2(occ) == 0
    assert _components(occ)[1] == _components(base.occupancy())[1] == 2  # the room stays closed


def test_scale_layout_refuses_a_target_too_small():
    with pytest.raises(InputError, match="topology"):
        D.scale_layout(_hand_layout(), 12, 8)
    with pytest.raises(InputError):
        D.scale_layout(_hand_layout(), 1, 1)
    # without the check it still keeps every touching wall touching (only gaps may close)
    base = _hand_layout()
    rough = D.scale_layout(base, 12, 8, check=False)
    a, b = base.border() + base.segments, rough.border() + rough.segments
    for i in range(len(a)):
        for j in range(i + 1, len(a)):
            if D.segment_distance(a[i], a[j]) == 0:
                assert D.segment_distance(b[i], b[j]) == 0


# ------------------------------------------------------------------ irregular


def test_irregular_obstacles_in_open_space(irregular):
    root, manifest = irregular
    for g in manifest["groups"]:
        scene = _scenes(root, g["dir"])[0]
        obs = scene.irregular_obstacles
        assert 5 <= len(obs) <= 7
        assert {o.kind for o in obs} <= {"circle", "polygon"}
        walls = _barrier_occupancy(scene)
        h, w = walls.shape
        near = np.zeros_like(walls)  # cells within Chebyshev distance 3 of a wall or the border
        for y, x in np.argwhere(walls):
            near[max(y - 3, 0) : y + 4, max(x - 3, 0) : x + 4] = True
        for o in obs:
            assert o.cells
            assert not any(near[y, x] for x, y in o.cells)
            hy, hx0, hx1 = o.skeleton_horizontal
            vx, vy0, vy1 = o.skeleton_vertical
            assert hx0 <= vx <= hx1 and vy0 <= hy <= vy1  # the loader's skeleton crosses at the centroid
        # obstacles never split the free space
        assert _components(scene.occupancy)[1] == _components(walls)[1] == 1
    raw = json.loads((root / "level_5" / "query_1.json").read_text())
    assert {o["type"] for o in raw["irregular_obstacles"]} <= {"circle", "polygon"}


# ------------------------------------------------------------------ refusing and atomic writes


def test_refuses_non_empty_out_dir_without_force(tmp_path):
    out = tmp_path / "data"
    out.mkdir()
    mine = out / "notes.txt"
    mine.write_text("mine")
    with pytest.raises(InputError, match="not empty"):
        D.generate("complexity", 1, 0, out)
    assert mine.read_text() == "mine" and _files(out) == ["notes.txt"]
    D.generate("complexity", 1, 0, out, force=True)
    assert mine.read_text() == "mine" and (out / "manifest.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"]  # no temp folders left


def test_force_in_a_project_folder_replaces_only_what_gen_writes(tmp_path):
    """`mmp gen --out . --force` in a project folder replaces only gen's own
    files: it once deleted the whole folder, the project included."""

    project = tmp_path / "project"
    (project / "src").mkdir(parents=True)
    (project / "src" / "code.py").write_text("print('mine')\n")
    (project / "README.md").write_text("mine\n")
    (project / "level_1").mkdir()
    (project / "level_1" / "my_notes.txt").write_text("mine\n")
    cmd = [
        "gen",
        "--kind",
        "complexity",
        "--per-level",
        "3",
        "--seed",
        "1",
        "--out",
        ".",
        "--force",
    ]
    from run_helpers import mmp

    done = mmp(*cmd, cwd=project)
    assert done.returncode == 0, done.stderr
    assert (project / "src" / "code.py").read_text() == "print('mine')\n"
    assert (project / "README.md").read_text() == "mine\n"
    assert (project / "level_1" / "my_notes.txt").read_text() == "mine\n"
    assert sorted(p.name for p in (project / "level_1").iterdir()) == [
        "my_notes.txt",
        "query_1.json",
        "query_2.json",
        "query_3.json",
    ]
    # Fewer per level, then another kind: gen's old query files go, nothing else does.
    D.generate("complexity", 1, 1, project, force=True)
    assert sorted(p.name for p in (project / "level_2").iterdir()) == ["query_1.json"]
    D.generate("scale", 1, 1, project, force=True)
    assert not (project / "level_2").exists()
    assert sorted(p.name for p in (project / "level_1").iterdir()) == ["my_notes.txt"]
    assert json.loads((project / "manifest.json").read_text())["kind"] == "scale"
    assert (project / "src" / "code.py").exists() and (project / "README.md").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["project"]  # no temp folders left


@pytest.mark.parametrize("below", ["sub", "sub/deeper"])
def test_out_dir_under_a_file_is_an_input_error(tmp_path, below):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match="cannot create the dataset folder"):
        D.generate("complexity", 1, 0, tmp_path / "afile" / below)
    assert (tmp_path / "afile").read_text() == "x"


def test_force_refuses_a_file_where_a_group_folder_goes(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "level_3").write_text("mine")
    with pytest.raises(InputError, match="level_3.*not a folder"):
        D.generate("complexity", 1, 0, out, force=True)
    assert _files(out) == ["level_3"] and (out / "level_3").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_empty_out_dir_and_file_out_dir(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    D.generate("complexity", 1, 0, out)
    assert (out / "level_3" / "query_1.json").exists()
    f = tmp_path / "file.json"
    f.write_text("{}")
    for force in (False, True):
        with pytest.raises(InputError, match="not a folder"):
            D.generate("complexity", 1, 0, f, force=force)
    assert f.read_text() == "{}"


@pytest.mark.parametrize(
    "kind, per_level, seed",
    [
        ("maze", 1, 0),
        ("", 1, 0),
        (None, 1, 0),
        ("complexity", 0, 0),
        ("complexity", -3, 0),
        ("complexity", 10001, 0),
        ("complexity", 1.5, 0),
        ("complexity", True, 0),
        ("complexity", "3", 0),
        ("complexity", 1, "x"),
        ("complexity", 1, 1.0),
    ],
)
def test_bad_arguments(tmp_path, kind, per_level, seed):
    with pytest.raises(InputError):
        D.generate(kind, per_level, seed, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_crash_while_writing_leaves_nothing(tmp_path, monkeypatch):
    from mmp_astar import files as F

    calls = {"n": 0}
    real = F.atomic_write_text

    def flaky_write(path, text):
        calls["n"] += 1
        if calls["n"] == 7:
            raise OSError("disk full")
        return real(path, text)

    monkeypatch.setattr(F, "atomic_write_text", flaky_write)
    with pytest.raises(OSError, match="disk full"):
        D.generate("complexity", 2, 0, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_failed_rename_keeps_the_old_folder(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    real = W.os.rename

    def rename(src, dst):
        if Path(dst) == out and ".tmp-" in Path(src).name:  # moving the new build into place
            raise OSError("rename failed")
        return real(src, dst)

    monkeypatch.setattr(W.os, "rename", rename)
    with pytest.raises(OSError, match="rename failed"):
        D.generate("complexity", 2, 1, out)
    monkeypatch.undo()
    assert out.is_dir() and _files(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_failed_merge_keeps_the_users_files_and_no_temp_folder(tmp_path, monkeypatch):
    out = tmp_path / "out"
    D.generate("complexity", 1, 0, out)
    (out / "notes.txt").write_text("mine")
    real = W.os.replace
    calls = {"n": 0}

    def replace(src, dst):
        if Path(dst).parent.parent == out:  # a query file moved into out/<group>/
            calls["n"] += 1
        if calls["n"] == 3:
            raise OSError("replace failed")
        return real(src, dst)

    monkeypatch.setattr(W.os, "replace", replace)
    with pytest.raises(OSError, match="replace failed"):
        D.generate("complexity", 2, 1, out, force=True)
    monkeypatch.undo()
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "manifest.json").exists()  # an incomplete dataset is not marked complete
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# ------------------------------------------------------------------ difficulty


def test_difficulty_grows_with_level(complexity, irregular, scale):
    for name, (root, manifest) in (("complexity", complexity), ("irregular", irregular), ("scale", scale)):
        medians = []
        for g in manifest["groups"]:
            ops = [
                mmp_astar.search(s.grid, s.queries[0].start, s.queries[0].goal).operations
                for s in _scenes(root, g["dir"])
            ]
            medians.append(statistics.median(ops))
        print(
            f"\nA* operations median by group ({name}, seed {SEED}): "
            + ", ".join(f"{g['dir']}={m:g}" for g, m in zip(manifest["groups"], medians))
        )
        # weak trend only: the hardest group needs clearly more work than the easiest
        assert medians[-1] > 1.15 * medians[0], medians


def test_same_bytes_in_a_fresh_process(tmp_path):
    """No in-process cache or hash seed behind the determinism."""
    import subprocess
    import sys

    here = tmp_path / "here"
    D.generate("irregular", 2, 5, here)
    code = "import sys; from mmp_astar.bench import generate as D; D.generate('irregular', 2, 5, sys.argv[1])"
    there = tmp_path / "there"
    env = dict(os.environ, PYTHONHASHSEED="123")
    subprocess.run([sys.executable, "-c", code, str(there)], check=True, env=env)
    assert _files(here) == _files(there)
    for rel in _files(here):
        assert (here / rel).read_bytes() == (there / rel).read_bytes(), rel
