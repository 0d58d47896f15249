"""How the reports draw plots: matplotlib (a dependency, not an extra: every
run's report has its plots) on the Agg backend, imported when a run plots,
not when the package loads, so that a command's start-up does not pay for it.
"""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed); a broken
    install is one line naming the missing dependency, never a report without plots."""
    try:
        import matplotlib
    except ImportError:
        from ..errors import MMPError

        raise MMPError(
            "matplotlib is not installed, and every report has its plots: it is a dependency of mmp-astar "
            "(pip install . again, or pip install matplotlib); the rows are kept, rebuild with mmp report OUT"
        ) from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> None:
    """The figure as a PNG at ``path`` (atomically; no Software tag, so equal plots give equal bytes)."""
    import io

    from ..files import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())
