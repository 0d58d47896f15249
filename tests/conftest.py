import json
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASET = REPO.parent / "shared" / "datasets" / "llm_astar" / "environment_50_30.json"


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
