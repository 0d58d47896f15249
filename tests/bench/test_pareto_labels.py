"""The Pareto plots' point names do not overlap: checked on the drawn
picture, not on the placement's own boxes. Each name is drawn alone (every
other name hidden) and its ink is the pixels that differ from the plot with
no name at all; no two names' ink may share a pixel, and every name must
show some ink (none is drawn outside the picture)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from mmp_astar.bench import pareto

pytest.importorskip("matplotlib")


def crowded_summary() -> dict:
    """The --pareto preset's kind of run: weighted A* rows and mmp-astar
    variants whose points lie close together, as on a real run."""
    rows = {"astar": (100.0, 100.0), "llm-astar": (96.0, 100.4)}
    for i, w in enumerate((1.1, 1.2, 1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0)):
        rows[f"wastar:{w:g}"] = (60.0 - 4.0 * i, 100.2 + 0.25 * i)
    for a in (0.5, 0.6, 0.7, 0.8, 0.9):
        for decay in ("per-switch", "normalised"):
            rows[f"mmp-astar@{a:g}/{decay}"] = (55.0 + 10 * a + (1.0 if decay == "normalised" else 0.0), 101.0 + a)
    return {
        m: {"overall": {"ops_total_geo": x, "storage_geo": x * 0.9, "ops_all_geo": x * 1.05, "length_geo": y}}
        for m, (x, y) in rows.items()
    }


def pixels(fig) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    return np.asarray(Image.open(buf).convert("RGB"), dtype=np.int16)


def name_ink(fig) -> dict:
    texts = list(fig.axes[0].texts)  # the names (annotations), one per point
    for t in texts:
        t.set_visible(False)
    base = pixels(fig)
    ink = {}
    for t in texts:
        t.set_visible(True)
        if t.arrow_patch is not None:
            t.arrow_patch.set_visible(False)  # the name alone, not its leader line
        ink[t.get_text()] = np.any(pixels(fig) != base, axis=2)
        t.set_visible(False)
    return ink


@pytest.mark.parametrize("effort", list(pareto.EFFORTS))
def test_no_two_names_share_a_pixel(effort):
    summary = crowded_summary()
    fig = pareto.figure(summary, effort)
    ink = name_ink(fig)
    assert set(ink) == set(pareto.points(summary, effort))
    for name, mask in ink.items():
        assert mask.sum() > 10, name
    names = sorted(ink)
    clashes = [(a, b) for i, a in enumerate(names) for b in names[i + 1 :] if (ink[a] & ink[b]).any()]
    assert clashes == []


def test_pareto_all_png_is_that_figure(tmp_path):
    summary = crowded_summary()
    assert "pareto_all.png" in pareto.write_plots(summary, tmp_path)
    drawn = np.asarray(Image.open(tmp_path / "pareto_all.png").convert("RGB"), dtype=np.int16)
    assert np.array_equal(drawn, pixels(pareto.figure(summary, "all")))
