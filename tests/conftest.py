import json
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATASET = REPO.parent / "shared" / "datasets" / "llm_astar" / "environment_50_30.json"


@pytest.fixture(scope="session")
def dataset_path():
    if not DATASET.exists():
        pytest.skip(f"LLM-A* dataset not found at {DATASET}")
    return DATASET


@pytest.fixture(scope="session")
def dataset_raw(dataset_path):
    with open(dataset_path) as fh:
        return json.load(fh)
