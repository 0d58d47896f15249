"""Where the repository's own files are, for every test folder: the
checkout's root, the shipped examples and the LLM-A* benchmark file
(datasets/llm_astar/README.md: its source, licence and digest)."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
DEMO = EXAMPLES / "demo_scene.json"
DATASET = REPO / "datasets" / "llm_astar" / "environment_50_30.json"
