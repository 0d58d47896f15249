"""The LLM-A* benchmark file shipped in datasets/llm_astar/ is the authors'
file, byte for byte, with their licence beside it.

The digest below was taken from the authors' repository
(SilinMeng0510/llm-astar, dataset/environment_50_30.json at commit c1d045c),
not from our copy; datasets/llm_astar/README.md names the same one."""

import hashlib
import json

from repo_paths import DATASET, REPO

AUTHORS_SHA256 = "856705d9c27eef8d457c5d79ba33ecd0eb2230835d36a20836376c6f64c6efdc"
FOLDER = REPO / "datasets" / "llm_astar"


def test_the_shipped_file_is_the_authors_file(dataset_path):
    # dataset_path: the file every test of the LLM-A* queries reads.
    assert hashlib.sha256(dataset_path.read_bytes()).hexdigest() == AUTHORS_SHA256
    assert AUTHORS_SHA256 in (FOLDER / "README.md").read_text()


def test_the_authors_licence_and_attribution_sit_beside_it():
    licence = (FOLDER / "LICENSE").read_text()
    assert licence.startswith("MIT License\n")
    assert "Copyright (c) 2024 Silin Meng" in licence
    assert "The above copyright notice and this permission notice shall be included" in licence
    readme = (FOLDER / "README.md").read_text()
    assert "https://github.com/SilinMeng0510/llm-astar" in readme
    assert "c1d045c98f44e83fca8b5a0ea7aa938f40761763" in readme


def test_the_shipped_file_holds_the_published_benchmark():
    maps = json.loads(DATASET.read_text())
    assert len(maps) == 100
    assert all(m["range_x"] == [0, 51] and m["range_y"] == [0, 31] for m in maps)
    assert sum(len(m["start_goal"]) for m in maps) == 1000
