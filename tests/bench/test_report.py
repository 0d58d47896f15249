"""report.md says what the metrics say: every table cell read back and
compared with the value computed by hand from six rows (docs/design.md section 10).

A column shifted, a group dropped or a mean printed in the wrong table would
make a report disagree with results.csv; this reads each table by its header
names, so it checks the cells, not the layout.
"""

import math

import pytest

from mmp_astar.bench.metrics import summarize
from mmp_astar.bench.reports import _pct, report_markdown

from run_helpers import bench_row


def row(group, query, method, ops, storage, length, valid):
    return bench_row(group, query, method, ops, storage, length, valid, model_ms=2.0)


ROWS = [
    row("A", "q1", "astar", 100, 200, 10.0, True),
    row("A", "q1", "m", 50, 100, 11.0, True),
    row("A", "q2", "astar", 100, 100, 20.0, True),
    row("A", "q2", "m", 200, 100, 20.0, True),
    row("B", "q3", "astar", 10, 10, 5.0, True),
    row("B", "q3", "m", 40, 20, "", False),
]


def tables(md):
    """{section title: [{column: cell}, ...]} for every table of the report."""
    out, title, header = {}, None, None
    for line in md.splitlines():
        if line.startswith("## "):
            title, header = line[3:], None
        elif line.startswith("|") and title is not None:
            cells = [c.strip() for c in line.strip("|").split("|")]
            if header is None:
                header = cells
            elif not set(line) <= set("|-"):
                out.setdefault(title, []).append(dict(zip(header, cells)))
    return out


def test_every_cell_of_the_report_by_hand():
    md = report_markdown(summarize(ROWS), title="Run", command="mmp bench x", machine="2 cores")
    assert md.startswith("# Run\n\nCommand: `mmp bench x`\n\nMachine: 2 cores\n\nCompat mode: off (")
    t = tables(md)
    overall = {r["method"]: r for r in t["Overall"]}
    m = overall["m"]
    # Per-query ratios of m: operations 50, 200, 400; storage 50, 100, 200; length 110, 100 (q3 not valid).
    assert m["operation ratio (geo)"] == f"{(50 * 200 * 400) ** (1 / 3):.1f}" == "158.7"
    assert m["storage ratio (geo)"] == "100.0"
    assert m["relative path length (geo)"] == f"{math.sqrt(110 * 100):.1f}"
    assert m["valid path ratio"] == "66.7" and m["failures"] == "1/3"
    assert m["operation ratio (mean of groups)"] == f"{((50 + 200) / 2 + 400) / 2:.1f}"
    assert m["storage ratio (mean of groups)"] == f"{((50 + 100) / 2 + 200) / 2:.1f}"
    assert (m["search ms"], m["model ms"]) == ("1.00", "2.0")
    assert overall["astar"]["operation ratio (geo)"] == "100.0" and overall["astar"]["failures"] == "0/3"
    by_group = {
        "Operation ratio (geo) by group": {"m": {"A": "100.0", "B": "400.0"}, "astar": {"A": "100.0", "B": "100.0"}},
        "Storage ratio (geo) by group": {"m": {"A": f"{math.sqrt(50 * 100):.1f}", "B": "200.0"}},
        "Relative path length (geo) by group": {"m": {"A": f"{math.sqrt(110 * 100):.1f}", "B": "n/a"}},
        "Valid path ratio by group": {"m": {"A": "100.0", "B": "0.0"}, "astar": {"A": "100.0", "B": "100.0"}},
    }
    for title, expected in by_group.items():
        got = {r["method"]: r for r in t[title]}
        assert list(got) == ["astar", "m"], title
        for method, cells in expected.items():
            assert {g: got[method][g] for g in cells} == cells, (title, method)


def test_the_compat_mode_is_named():
    md = report_markdown(summarize(ROWS), title="t", command="c", machine="m", compat="llm-astar")
    assert "\nCompat mode: llm-astar (docs/design.md section 5; off = our one cell model)\n" in md


@pytest.mark.parametrize("value,shown", [(None, "n/a"), (0.0, "0.0"), (99.95, "100.0"), (12.345, "12.3")])
def test_percentages_have_one_decimal(value, shown):
    assert _pct(value) == shown
