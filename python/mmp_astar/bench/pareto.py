"""The Pareto view of a benchmark: search effort against path length.

Works on the summary dict that ``bench.summarize`` builds from one results
stream (``{method: {group: stats, "overall": stats}}``), so a report rebuilt
from the same rows gives the same front. Each method is one point per
effort measure, both coordinates lower-is-better geometric means of
per-query ratios against A*:

- ``ops + guide``: the main search's operations plus the guide's per-query
  work (``ops_total_geo``), against relative path length (``length_geo``);
- ``storage``: the storage ratio (``storage_geo``) against the same length.

- ``all work``: ops + guide plus the guide's one-off build per map divided
  by this run's queries on that map (``ops_all_geo``): the front for a user
  who plans as many queries per map as the dataset has.

A method is dominated when another has an effort no higher and a path no
longer, one of the two strictly.
Methods without a search (the polyline baselines) have no effort and are
left out.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, List, Optional, Tuple

EFFORTS = {
    "ops": ("ops_total_geo", "ops + guide"),
    "storage": ("storage_geo", "storage"),
    # ops + guide + the guide's one-off map build shared by this run's queries on the map:
    # what this run really spent (a map planned on once pays its whole build).
    "all": ("ops_all_geo", "all work"),
}


def points(summary: dict, effort: str = "ops") -> Dict[str, Tuple[float, float]]:
    """method -> (effort, relative path length) for the methods that have both."""
    key = EFFORTS[effort][0]
    out = {}
    for method, by_group in summary.items():
        s = by_group.get("overall", {})
        if s.get(key) is not None and s.get("length_geo") is not None:
            out[method] = (float(s[key]), float(s["length_geo"]))
    return out


def dominates(a: Tuple[float, float], b: Tuple[float, float]) -> bool:
    """Is ``a`` at least as good as ``b`` in both coordinates and better in one?"""
    return a[0] <= b[0] and a[1] <= b[1] and (a[0] < b[0] or a[1] < b[1])


def front(summary: dict, effort: str = "ops") -> Dict[str, List[str]]:
    """method -> the methods that dominate it (empty: on the Pareto front)."""
    pts = points(summary, effort)
    return {m: [o for o in pts if o != m and dominates(pts[o], p)] for m, p in pts.items()}


def best_wastar_against(summary: dict, method: str, effort: str = "ops") -> Optional[str]:
    """The weighted-A* row that dominates ``method`` with the least effort, if any."""
    pts = points(summary, effort)
    if method not in pts:
        return None
    rivals = [o for o in front(summary, effort)[method] if o.startswith("wastar:")]
    return min(rivals, key=lambda o: pts[o][0]) if rivals else None


def markdown(summary: dict) -> str:
    """The report's Pareto section: per effort measure, every method's point,
    whether it is on the front, and what dominates it."""
    lines = [
        "## Pareto front: effort against path length",
        "",
        "Each method is a point (effort, relative path length), both geometric means of per-query "
        "ratios vs A* (lower is better). A row is dominated when another row has an effort no higher "
        "and a path no longer (one of them strictly). `ops + guide` counts the guide's per-query work "
        "(a map reused for many queries); `all work` adds the guide's one-off map build shared by this "
        "run's queries on the map (a map planned on as often as in this dataset).",
    ]
    for effort, (_, label) in EFFORTS.items():
        pts = points(summary, effort)
        if not pts:
            continue
        dom = front(summary, effort)
        lines += [
            "",
            f"### {label} vs relative path length",
            "",
            f"| method | {label} | relative path length | on the front | dominated by |",
            "|---|---|---|---|---|",
        ]
        for m, (x, y) in sorted(pts.items(), key=lambda kv: (kv[1][0], kv[1][1])):
            by = dom[m]
            shown = ", ".join(sorted(by, key=lambda o: pts[o][0])[:4]) + (f" (+{len(by) - 4})" if len(by) > 4 else "")
            lines.append(f"| {m} | {x:.1f} | {y:.2f} | {'yes' if not by else 'no'} | {shown or '-'} |")
    pts = points(summary, "ops")
    wastar = {m: p for m, p in pts.items() if m.startswith("wastar:")}
    guided = [m for m in pts if m.startswith("mmp-astar")]
    if wastar and guided:
        lines += [
            "",
            "### Guided rows against weighted A* (ops + guide)",
            "",
            "| method | ops + guide | path | dominated by a weighted A* | cheapest weighted A* with a path no longer |",
            "|---|---|---|---|---|",
        ]
        for m in guided:
            x, y = pts[m]
            rival = best_wastar_against(summary, m)
            no_longer = [w for w, p in wastar.items() if p[1] <= y]
            cheapest = min(no_longer, key=lambda w: wastar[w][0]) if no_longer else None
            c = "-" if cheapest is None else f"{cheapest} ({wastar[cheapest][0]:.1f}, {wastar[cheapest][1]:.2f})"
            lines.append(f"| {m} | {x:.1f} | {y:.2f} | {rival or 'no'} | {c} |")
    return "\n".join(lines) + "\n"


def _label_boxes(renderer, ax, pts: Dict[str, Tuple[float, float]], fontsize: float):
    """Each name's place beside its point, in display pixels: ``(x0, y0, w,
    h, far)``, the lower-left corner of the name's box, its size, and whether
    it stands away from its point (a leader line then joins them).

    Greedy, from the lowest effort: the first of the places on rings ever
    farther from the point whose box meets no name placed before, no point's
    marker and stays inside the axes; failing all, the place that overlaps
    least."""
    from matplotlib.text import Text

    frame = ax.get_window_extent(renderer)
    marks = [tuple(ax.transData.transform(p)) for p in pts.values()]
    mark_r = 4.0  # pixels: the marker's half size and a little room
    placed: List[Tuple[float, float, float, float]] = []
    out = {}

    def overlap(b, c) -> float:
        return max(0.0, min(b[2], c[2]) - max(b[0], c[0])) * max(0.0, min(b[3], c[3]) - max(b[1], c[1]))

    for m in sorted(pts, key=lambda k: (pts[k][0], pts[k][1], k)):
        probe = Text(0, 0, m, fontsize=fontsize, figure=ax.figure)
        ext = probe.get_window_extent(renderer)
        w, h = ext.width, ext.height
        x, y = ax.transData.transform(pts[m])
        best = None
        for ring in (3.0, 8.0, 14.0, 22.0, 32.0, 46.0, 64.0):
            for k in range(16):
                a = 2 * math.pi * k / 16 + math.pi / 4  # up and to the right first
                cx = x + math.cos(a) * (ring + w / 2)
                cy = y + math.sin(a) * (ring + h / 2)
                box = (cx - w / 2 - 1, cy - h / 2 - 1, cx + w / 2 + 1, cy + h / 2 + 1)
                cost = sum(overlap(box, o) for o in placed)
                cost += sum(overlap(box, (u - mark_r, v - mark_r, u + mark_r, v + mark_r)) for u, v in marks)
                inside = frame.x0 <= box[0] and box[2] <= frame.x1 and frame.y0 <= box[1] and box[3] <= frame.y1
                cost += 0.0 if inside else 1e9
                if best is None or cost < best[0]:
                    best = (cost, box, ring)
                if cost == 0:
                    break
            if best is not None and best[0] == 0:
                break
        assert best is not None
        _, box, ring = best
        placed.append(box)
        out[m] = (box[0] + 1, box[1] + 1, w, h, ring > 8.0)
    return out


def figure(summary: dict, effort: str):
    """The Pareto plot of one effort measure (None when no method has the
    point): each method a point, its name beside it where no name overlaps
    another (``_label_boxes``; a grey leader line to a name set apart)."""
    from .plots import pyplot

    pts = points(summary, effort)
    if not pts:
        return None
    plt = pyplot()
    label = EFFORTS[effort][1]
    dom = front(summary, effort)
    fig, ax = plt.subplots(figsize=(7, 5))
    for m, (x, y) in pts.items():
        colour = "C0" if m.startswith("wastar") else "C3" if m.startswith("mmp-astar") else "C2"
        ax.scatter([x], [y], color=colour, marker="o" if not dom[m] else "x", s=30)
    on = sorted(p for m, p in pts.items() if not dom[m])
    ax.plot([p[0] for p in on], [p[1] for p in on], color="gray", lw=0.8, ls="--", label="Pareto front")
    ax.set_xlabel(f"{label} (% of A*, geometric mean)")
    ax.set_ylabel("relative path length (% of A*)")
    # Above the axes, so that no name has to go round it.
    ax.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    ax.margins(0.12)
    fig.tight_layout()
    fig.canvas.draw()  # fixes the axes' limits and place: the names go in pixels
    renderer = fig.canvas.get_renderer()
    to_points = 72.0 / fig.dpi
    for m, (x0, y0, w, h, far) in _label_boxes(renderer, ax, pts, LABEL_FONTSIZE).items():
        px, py = ax.transData.transform(pts[m])
        ax.annotate(
            m,
            pts[m],
            xytext=((x0 - px) * to_points, (y0 - py) * to_points),
            textcoords="offset points",
            fontsize=LABEL_FONTSIZE,
            ha="left",
            va="bottom",
            arrowprops=dict(arrowstyle="-", color="0.6", lw=0.5, shrinkA=0, shrinkB=3) if far else None,
        )
    return fig


LABEL_FONTSIZE = 6


def write_plots(summary: dict, out) -> List[str]:
    """pareto_ops.png, pareto_storage.png and pareto_all.png (front marked)."""
    from .plots import pyplot, save_figure

    written = []
    for effort in EFFORTS:
        fig = figure(summary, effort)
        if fig is None:
            continue
        fname = f"pareto_{effort}.png"
        save_figure(fig, Path(out) / fname)
        pyplot().close(fig)
        written.append(fname)
    return written
