"""How a dataset folder becomes the benchmark's list of queries (docs/design.md section 4).

Every field of every Item is written out by hand for a folder built to hold
each case at once: groups from sub-folders, natural order (query_2 before
query_10), files with several queries and several maps, files that are not
queries (hidden, gen's manifest, a benchmark's own output folder), broken and
empty files, and queries whose start or goal cannot be planned. A wrong group,
id or map id silently merges or splits rows in the report and in --resume.
"""

import json
import os

import pytest

from mmp_astar.bench.datasets import load_dataset
from mmp_astar.errors import InputError
from mmp_astar.search import cell_problem


def query_map(start, goal, barriers=()):
    # 8 x 8 cells; the loader walls the border, so x and y 1..6 are free.
    return {
        "range_x": [0, 8],
        "range_y": [0, 8],
        "horizontal_barriers": [list(b) for b in barriers],
        "vertical_barriers": [],
        "start": list(start),
        "goal": list(goal),
    }


def env_map(*pairs):
    return {
        "range_x": [0, 8],
        "range_y": [0, 8],
        "horizontal_barriers": [],
        "vertical_barriers": [],
        "start_goal": [[list(s), list(g)] for s, g in pairs],
    }


def write(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else json.dumps(data))


@pytest.fixture
def dataset(tmp_path):
    root = tmp_path / "ds"
    write(root / "level_1" / "query_10.json", query_map((1, 1), (6, 6)))
    write(root / "level_1" / "query_2.json", query_map((2, 1), (6, 5)))
    write(root / "level_1" / "deep" / "query_1.json", query_map((1, 2), (5, 6)))
    write(root / "level_2" / "multi.json", env_map(((1, 1), (6, 1)), ((1, 6), (6, 6))))
    write(root / "level_2" / "two_maps.json", [env_map(((1, 1), (2, 2))), env_map(((3, 3), (4, 4)))])
    write(root / "level_3" / "broken.json", "{not json")
    write(root / "level_3" / "empty.json", env_map())
    write(root / "level_3" / "wall.json", query_map((2, 3), (6, 6), barriers=[(3, 1, 6)]))
    write(root / "level_3" / "far.json", query_map((1, 1), (9, 2)))
    os.symlink(root / "nowhere.json", root / "level_3" / "dead.json")
    write(root / "top.json", query_map((1, 1), (2, 2)))
    # Not queries: hidden, gen's manifest, a benchmark's output folder, a
    # folder whose name ends in .json (its files are found on their own).
    write(root / ".hidden.json", query_map((1, 1), (2, 2)))
    write(root / ".git" / "x.json", query_map((1, 1), (2, 2)))
    write(root / "manifest.json", {"queries": 3})
    write(root / "run.json", {"alpha": 0.5})
    write(root / "bench_out" / "run.json", {"alpha": 0.5})
    write(root / "bench_out" / "summary.json", {})
    write(root / "bench_out" / "plans" / "q.json", query_map((1, 1), (2, 2)))
    write(root / "odd.json" / "inner.json", query_map((3, 1), (3, 6)))
    return root


def test_every_item_of_a_dataset_folder(dataset):
    items = load_dataset(str(dataset))
    got = [
        (it.index, it.group, it.name, it.qid, it.map_id, it.start, it.goal, it.problem and it.problem[0])
        for it in items
    ]
    assert got == [
        (0, "level_1", "query_1", "level_1/deep/query_1", "level_1/deep/query_1", (1, 2), (5, 6), None),
        (1, "level_1", "query_2", "level_1/query_2", "level_1/query_2", (2, 1), (6, 5), None),
        (2, "level_1", "query_10", "level_1/query_10", "level_1/query_10", (1, 1), (6, 6), None),
        (3, "level_2", "multi_q0", "level_2/multi#0", "level_2/multi", (1, 1), (6, 1), None),
        (4, "level_2", "multi_q1", "level_2/multi#1", "level_2/multi", (1, 6), (6, 6), None),
        (5, "level_2", "two_maps_q0", "level_2/two_maps#0", "level_2/two_maps@0", (1, 1), (2, 2), None),
        (6, "level_2", "two_maps_q1", "level_2/two_maps#1", "level_2/two_maps@1", (3, 3), (4, 4), None),
        (7, "level_3", "broken", "level_3/broken", "", None, None, "malformed file"),
        (8, "level_3", "dead", "level_3/dead", "", None, None, "unreadable file"),
        (9, "level_3", "empty", "level_3/empty", "", None, None, "malformed file"),
        (10, "level_3", "far", "level_3/far", "level_3/far", (1, 1), (9, 2), "goal outside the map"),
        (11, "level_3", "wall", "level_3/wall", "level_3/wall", (2, 3), (6, 6), "start blocked"),
        (12, "odd.json", "inner", "odd.json/inner", "odd.json/inner", (3, 1), (3, 6), None),
        (13, "ds", "top", "top", "top", (1, 1), (2, 2), None),
    ]
    by_qid = {it.qid: it for it in items}
    # The messages name the file or the cell, in one line.
    broken = by_qid["level_3/broken"].problem[1]
    assert broken.startswith(f"{dataset / 'level_3' / 'broken.json'}: invalid JSON") and "\n" not in broken
    assert by_qid["level_3/dead"].problem[1] == (
        f"{dataset / 'level_3' / 'dead.json'}: cannot read file (No such file or directory)"
    )
    assert by_qid["level_3/empty"].problem[1] == "level_3/empty.json: holds no query"
    assert by_qid["level_3/far"].problem[1] == "goal (9, 2) is outside the 8 x 8 map"
    assert by_qid["level_3/wall"].problem[1] == "start (2, 3) is on a blocked cell"
    # Each map is its own object; the two maps of one file are not one map.
    assert by_qid["level_2/multi#0"].scene is by_qid["level_2/multi#1"].scene
    assert by_qid["level_2/two_maps#0"].scene is not by_qid["level_2/two_maps#1"].scene
    assert all(it.scene is None for it in items if it.problem and it.problem[0].endswith("file"))


def test_endpoint_problems_on_every_side_of_the_map(tmp_path):
    root = tmp_path / "edges"
    for name, start, goal in [
        ("left", (-1, 3), (3, 3)),
        ("top", (3, -1), (3, 3)),
        ("right", (3, 3), (8, 3)),
        ("bottom", (3, 3), (3, 8)),
        ("corner", (7, 7), (3, 3)),
        ("inside", (1, 1), (6, 6)),
    ]:
        write(root / f"{name}.json", query_map(start, goal))
    got = {it.qid: it.problem for it in load_dataset(str(root))}
    assert got == {
        "left": ("start outside the map", "start (-1, 3) is outside the 8 x 8 map"),
        "top": ("start outside the map", "start (3, -1) is outside the 8 x 8 map"),
        "right": ("goal outside the map", "goal (8, 3) is outside the 8 x 8 map"),
        "bottom": ("goal outside the map", "goal (3, 8) is outside the 8 x 8 map"),
        "corner": ("start blocked", "start (7, 7) is on a blocked cell"),  # the border wall
        "inside": None,
    }


def test_a_single_file_dataset(tmp_path):
    f = tmp_path / "envs.json"
    write(f, [env_map(((1, 1), (2, 2)), ((3, 3), (4, 4))), env_map(((5, 5), (6, 6)))])
    got = [
        (it.index, it.group, it.name, it.qid, it.map_id, it.start, it.goal, it.problem) for it in load_dataset(str(f))
    ]
    assert got == [
        (0, "envs", "map0_q0", "map0_q0", "map0", (1, 1), (2, 2), None),
        (1, "envs", "map0_q1", "map0_q1", "map0", (3, 3), (4, 4), None),
        (2, "envs", "map1_q0", "map1_q0", "map1", (5, 5), (6, 6), None),
    ]
    one = tmp_path / "one.json"
    write(one, env_map(((1, 1), (2, 2)), ((1, 1), (7, 7))))
    got = [(it.name, it.qid, it.map_id, it.problem and it.problem[0]) for it in load_dataset(str(one))]
    assert got == [("q0", "q0", "map0", None), ("q1", "q1", "map0", "goal blocked")]


def test_datasets_that_hold_nothing_say_so_in_one_line(tmp_path):
    cases = {}
    cases["missing"] = (tmp_path / "missing", "no such file or folder")
    (tmp_path / "no_json").mkdir()
    (tmp_path / "no_json" / "readme.txt").write_text("x")
    write(tmp_path / "no_json" / ".hidden.json", query_map((1, 1), (2, 2)))
    cases["no_json"] = (tmp_path / "no_json", "no .json query files in this folder")
    write(tmp_path / "all_bad" / "a.json", "[")
    write(tmp_path / "all_bad" / "b.json", env_map())
    cases["all_bad"] = (tmp_path / "all_bad", "the dataset holds no query that can be read")
    for name, (path, why) in cases.items():
        with pytest.raises(InputError) as err:
            load_dataset(str(path))
        assert str(err.value) == f"{path}: {why}", name


def test_the_root_folders_own_run_json_does_not_hide_its_queries(dataset):
    # Only a sub-folder holding a run.json is a benchmark output; the root may
    # hold one (a dataset that a bench --out was written next to).
    assert (dataset / "run.json").is_file()
    assert len(load_dataset(str(dataset))) == 14


def test_endpoints_on_a_map_without_a_border():
    import numpy as np

    from mmp_astar.maps import Scene

    scene = Scene.from_array(np.zeros((3, 4), bool))  # an array map has no border: every cell can be an end
    assert [cell_problem(scene, p, "start") for p in [(0, 0), (3, 2), (0, 2), (3, 0)]] == [None] * 4
    assert cell_problem(scene, (4, 0), "goal") == ("goal outside the map", "goal (4, 0) is outside the 4 x 3 map")


def test_compat_reaches_every_loader(dataset, tmp_path):
    folder = load_dataset(str(dataset), compat="llm-astar")
    assert {it.scene.compat for it in folder if it.scene is not None} == {"llm-astar"}
    assert {it.scene.compat for it in load_dataset(str(dataset)) if it.scene is not None} == {"off"}
    f = tmp_path / "envs.json"
    write(f, [env_map(((1, 1), (2, 2)))])
    assert [it.scene.compat for it in load_dataset(str(f), compat="llm-astar")] == ["llm-astar"]


def test_two_files_that_would_share_a_query_id_are_refused_naming_both(tmp_path):
    # g/a.json's queries are g/a#0 and g/a#1; a file g/a#0.json would also be
    # g/a#0, and results.jsonl and --resume know a query by its id alone.
    root = tmp_path / "ds"
    write(root / "g" / "a.json", env_map(((1, 1), (6, 6)), ((2, 1), (6, 5))))
    write(root / "g" / "a#0.json", query_map((1, 2), (5, 6)))
    with pytest.raises(InputError) as err:
        load_dataset(str(root))
    assert str(err.value) == f"{root}: g/a#0.json and g/a.json both give query id 'g/a#0'; rename one of the files"
    # An unreadable file keeps its id too, so it clashes the same way.
    (root / "g" / "a#0.json").unlink()
    write(root / "g" / "a#1.json", "{broken")
    with pytest.raises(InputError) as err:
        load_dataset(str(root))
    assert "g/a#1.json and g/a.json both give query id 'g/a#1'" in str(err.value)


def test_ids_that_only_look_alike_are_no_clash(tmp_path):
    # One query in g/a.json is g/a (not g/a#0), so g/a#0.json is free to be g/a#0.
    root = tmp_path / "ds"
    write(root / "g" / "a.json", query_map((1, 1), (6, 6)))
    write(root / "g" / "a#0.json", query_map((1, 2), (5, 6)))
    assert [it.qid for it in load_dataset(str(root))] == ["g/a#0", "g/a"]


def test_a_list_of_query_objects_is_read_as_a_list_of_queries(tmp_path):
    """A JSON list of query files' objects (start and goal each): each
    element's map and query, as the same objects read one per file; their
    start and goal were ignored and the list read as holding no query."""
    objects = [
        query_map((1, 1), (6, 6), barriers=[(3, 1, 4)]),
        query_map((2, 5), (5, 2)),
        {**env_map(((1, 6), (6, 1))), "start": [1, 2], "goal": [6, 5]},  # both kinds at once
    ]
    folder = tmp_path / "one_per_file"
    for i, obj in enumerate(objects):
        write(folder / f"q{i}.json", obj)
    write(tmp_path / "list.json", objects)
    listed = load_dataset(str(tmp_path / "list.json"))
    single = load_dataset(str(folder))
    expected = [(tuple(o["start"]), tuple(o["goal"])) for o in objects]
    expected.insert(3, ((1, 6), (6, 1)))  # the third object's start_goal after its start and goal
    assert [(tuple(it.start), tuple(it.goal)) for it in listed] == expected
    assert [(tuple(it.start), tuple(it.goal)) for it in single] == expected
    for a, b in zip(listed, single):
        assert (a.scene.occupancy == b.scene.occupancy).all() and a.problem is None
    half = query_map((1, 1), (6, 6))
    del half["goal"]
    write(tmp_path / "half.json", [half])
    with pytest.raises(InputError, match=r"half\.json: map 0: start and goal must be given together"):
        load_dataset(str(tmp_path / "half.json"))
