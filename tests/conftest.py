import json
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Shipped with the repo (datasets/llm_astar/README.md: source, licence, digest).
DATASET = REPO / "datasets" / "llm_astar" / "environment_50_30.json"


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


WALL_START, WALL_GOAL = (2, 2), (17, 9)


# 20 x 12 (the border walled), a wall at x = 9 from y = 0 to 8, so the only
# way through is the gap at y = 9, 10; one query (2, 2) -> (17, 9).
WALL_ENV = {
    "range_x": [0, 20],
    "range_y": [0, 12],
    "horizontal_barriers": [],
    "vertical_barriers": [[9, 0, 8]],
    "start": list(WALL_START),
    "goal": list(WALL_GOAL),
}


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
