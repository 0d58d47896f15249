"""The dry run's image tokens (bench/estimate.py): OpenAI's documented tile rule
for gpt-4o, checked against values worked out by hand, and the dry run's
wording: a figure that leaves the images out is never called "at most".
Real `mmp` processes; the dry run sends nothing."""

import re

import pytest

from mmp_astar.bench.estimate import gpt4o_image_tokens, image_rule
from mmp_astar.errors import InputError

from run_helpers import mmp


@pytest.mark.parametrize(
    "width, height, tokens",
    [
        # The two worked examples of OpenAI's guide: 1024 x 1024 -> 768 x 768, 4 tiles;
        # 2048 x 4096 -> 1024 x 2048 -> 768 x 1536, 6 tiles.
        (1024, 1024, 85 + 170 * 4),
        (2048, 4096, 85 + 170 * 6),
        # Already 768 on the short side: 768 x 768 is 2 x 2 tiles; 1536 x 768 is 3 x 2.
        (768, 768, 765),
        (1536, 768, 85 + 170 * 6),
        # One pixel more on the long side is one column of tiles more: 4 x 2.
        (1537, 768, 85 + 170 * 8),
        # Our VLM picture of a 2:1 map: 768 x 384 -> 1536 x 768 (short side up to 768), 3 x 2.
        (768, 384, 85 + 170 * 6),
        # 768 x 464 -> 1271.2 x 768: 3 x 2.
        (768, 464, 85 + 170 * 6),
        # 1000 x 700 -> 1097.1 x 768: 3 x 2.
        (1000, 700, 85 + 170 * 6),
        # 3000 x 500 -> 2048 x 341.3 (fit in 2048) -> 4608 x 768: 9 x 2.
        (3000, 500, 85 + 170 * 18),
        # 4096 x 8192 -> 1024 x 2048 -> 768 x 1536: 2 x 3.
        (4096, 8192, 85 + 170 * 6),
        # Small images are scaled up to 768 on the short side, as the rule reads: 2 x 2.
        (512, 512, 765),
    ],
)
def test_the_tile_rule_against_hand_worked_values(width, height, tokens):
    assert gpt4o_image_tokens(width, height) == tokens
    assert gpt4o_image_tokens(height, width) == tokens  # the rule has no orientation


def test_the_rule_is_only_for_the_models_it_documents():
    assert image_rule("openai", "gpt-4o") is not None
    assert image_rule("openai", "gpt-4o-2024-08-06") is not None
    for provider, model in [
        ("openai", "gpt-4o-mini"),
        ("openai", "gpt-4.1"),
        ("custom", "gpt-4o"),
        ("ollama", "llava"),
    ]:
        assert image_rule(provider, model) is None, (provider, model)
    with pytest.raises(InputError):
        gpt4o_image_tokens(0, 10)


@pytest.fixture(scope="module")
def dataset(complexity_set):
    return complexity_set(per_level=1, seed=11)


def dry_run(dataset, vlm, *extra):
    flags = ["--llm", "openai:gpt-4o", "--vlm", vlm, "--llm-price", "2.5,10", "--vlm-price", "2.5,10"]
    proc = mmp("bench", "--dataset", dataset, "--methods", "astar,mmp-astar", *flags, *extra, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_the_dry_run_counts_gpt4o_images_and_bounds_the_cost(dataset):
    out = dry_run(dataset, "openai:gpt-4o")
    line = next(x for x in out.splitlines() if "images (" in x)
    found = re.search(r"(\d+) images \(([^)]*)\), at most (\d+) tokens \(OpenAI's tile rule", line)
    assert found, line
    n, sizes, tokens = int(found.group(1)), found.group(2), int(found.group(3))
    [(w, h)] = [tuple(map(int, s.split(" px")[0].split(" x "))) for s in sizes.split(", ")]
    assert n == 10 and (w, h) == (768, 464)  # two pictures a query, the map's 50 x 30 drawn 768 wide
    assert tokens == n * (85 + 170 * 6)  # 768 x 464 -> 1271.2 x 768: 3 x 2 tiles, by hand
    assert "  cost: at most " in out and "images included" in out
    assert "text tokens only" not in out
    assert re.search(r"total: 10 calls to send \(no cache file yet\); cost at most \d+\.\d{4} USD$", out.strip())


def test_without_a_rule_the_dry_run_says_text_tokens_only(dataset):
    out = dry_run(dataset, "custom:v", "--vlm-base-url", "http://127.0.0.1:9/v1")
    assert "their tokens not counted (no documented rule for custom:v" in out
    vlm_cost = next(x for x in out.splitlines() if x.startswith("  cost:") and "images not included" in x)
    assert vlm_cost.startswith("  cost: text tokens only: ")
    total = out.strip().splitlines()[-1]
    assert "at most" not in total and total.endswith("text tokens only (images not counted)")
