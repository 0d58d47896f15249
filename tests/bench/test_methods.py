"""The benchmark's method grammar and its own path check, pinned case by case.

``--methods`` is a small language (docs/design.md section 10): a misread name runs a
different planner under the asked-for label, so every accepted spelling is
checked here against the Method it must give, written out by hand, and every
refused spelling against its exact one-line message. ``path_valid`` is the
check that a reported path really is one (no wall, no jump, start to goal):
each way a path can be wrong is built by hand on a 4 x 3 map.
"""

import numpy as np
import pytest

from mmp_astar.bench.methods import ALL_WAYPOINTS, Method, guide_waypoint_counts, parse_methods, refuse_name_clashes
from mmp_astar.bench.query import path_valid
from mmp_astar.errors import InputError
from mmp_astar.guidance.planner import DEFAULT_DECAY  # the field of methods without a decaying alpha

ALPHAS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)  # docs/design.md section 10's sweep


def parse(text, alpha=0.7, sweep=False, pareto=False, decay=None):
    return parse_methods(text, alpha=alpha, sweep=sweep, pareto=pareto, decay=decay)


ACCEPTED = [
    ("astar", {}, [Method("astar", "astar", 1.0, 1.0, DEFAULT_DECAY, None)]),
    ("llm-astar", {}, [Method("llm-astar", "llm-astar", 1.0, 1.0, DEFAULT_DECAY, None)]),
    ("llm-astar/wp3", {}, [Method("llm-astar/wp3", "llm-astar", 1.0, 1.0, DEFAULT_DECAY, 3)]),
    ("llm-astar/wpall", {}, [Method("llm-astar/wpall", "llm-astar", 1.0, 1.0, DEFAULT_DECAY, 1_000_000)]),
    ("mmp-astar", {}, [Method("mmp-astar", "mmp-astar", 0.7, 1.0, "per-switch", None)]),
    ("mmp-astar", {"alpha": 0.5}, [Method("mmp-astar", "mmp-astar", 0.5, 1.0, "per-switch", None)]),
    ("mmp-astar@1", {}, [Method("mmp-astar@1", "mmp-astar", 1.0, 1.0, "per-switch", None)]),
    (
        "mmp-astar@0.25:0.5",
        {},
        [
            Method("mmp-astar@0.25", "mmp-astar", 0.25, 1.0, "per-switch", None),
            Method("mmp-astar@0.5", "mmp-astar", 0.5, 1.0, "per-switch", None),
        ],
    ),
    ("mmp-astar/normalized", {}, [Method("mmp-astar@0.7/normalized", "mmp-astar", 0.7, 1.0, "normalised", None)]),
    ("mmp-astar/per-switch/wp2", {}, [Method("mmp-astar@0.7/per-switch/wp2", "mmp-astar", 0.7, 1.0, "per-switch", 2)]),
    ("mmp-astar@0.9/wpall", {}, [Method("mmp-astar@0.9/wpall", "mmp-astar", 0.9, 1.0, "per-switch", 1_000_000)]),
    # --decay names the schedule of an mmp-astar that names none, first in the name.
    (
        "mmp-astar/wp2",
        {"decay": "progress"},
        [Method("mmp-astar@0.7/progress/wp2", "mmp-astar", 0.7, 1.0, "progress", 2)],
    ),
    (
        "mmp-astar/normalized",
        {"decay": "progress"},
        [Method("mmp-astar@0.7/normalized", "mmp-astar", 0.7, 1.0, "normalised", None)],
    ),
    (
        "mmp-astar/per-switch",
        {"decay": "progress"},
        [Method("mmp-astar@0.7/per-switch", "mmp-astar", 0.7, 1.0, "per-switch", None)],
    ),
    ("wastar:1", {}, [Method("wastar:1", "wastar", 1.0, 1.0, DEFAULT_DECAY, None)]),
    (
        "wastar:1.5:2",
        {},
        [
            Method("wastar:1.5", "wastar", 1.0, 1.5, DEFAULT_DECAY, None),
            Method("wastar:2", "wastar", 1.0, 2.0, DEFAULT_DECAY, None),
        ],
    ),
    ("llm-only", {}, [Method("llm-only", "llm-only", 1.0, 1.0, DEFAULT_DECAY, None)]),
    ("llm-vlm-only", {}, [Method("llm-vlm-only", "llm-vlm-only", 1.0, 1.0, DEFAULT_DECAY, None)]),
    # Names carry the full value (shortest round trip): {:g} gave these pairs one name.
    (
        "mmp-astar@0.1:0.10000001",
        {},
        [Method("mmp-astar@0.1", "mmp-astar", 0.1), Method("mmp-astar@0.10000001", "mmp-astar", 0.10000001)],
    ),
    (
        "wastar:1.0000001:1.0000002",
        {},
        [Method("wastar:1.0000001", "wastar", 1.0, 1.0000001), Method("wastar:1.0000002", "wastar", 1.0, 1.0000002)],
    ),
    ("wastar:1234567.5", {}, [Method("wastar:1234567.5", "wastar", 1.0, 1234567.5)]),
    ("mmp-astar@1e-7", {}, [Method("mmp-astar@1e-07", "mmp-astar", 1e-7)]),
    # Ordinary values keep their short names; one value spelt two ways is one method.
    (
        "mmp-astar@0.5:1.0,mmp-astar@.5,wastar:1.5:2.0:3",
        {},
        [
            Method("mmp-astar@0.5", "mmp-astar", 0.5),
            Method("mmp-astar@1", "mmp-astar", 1.0),
            Method("wastar:1.5", "wastar", 1.0, 1.5),
            Method("wastar:2", "wastar", 1.0, 2.0),
            Method("wastar:3", "wastar", 1.0, 3.0),
        ],
    ),
    # Spaces around names and empty items are ignored; a repeat is listed once.
    (" astar , ,astar,wastar:2,wastar:2.0", {}, [Method("astar", "astar"), Method("wastar:2", "wastar", 1.0, 2.0)]),
]


@pytest.mark.parametrize("text,kwargs,expected", ACCEPTED, ids=[a[0].strip() + str(a[1]) for a in ACCEPTED])
def test_accepted_method_names(text, kwargs, expected):
    assert parse(text, **kwargs) == expected


def test_the_alpha_sweep_is_the_papers_and_keeps_the_decay():
    got = parse("mmp-astar", sweep=True, decay="per-switch")
    assert got == [Method(f"mmp-astar@{a:g}", "mmp-astar", a, 1.0, "per-switch", None) for a in ALPHAS]
    assert got[0].name == "mmp-astar@0.1" and got[-1].name == "mmp-astar@1"
    # The sweep is for the bare name only; a named alpha is not swept.
    assert parse("mmp-astar@0.3", sweep=True) == [Method("mmp-astar@0.3", "mmp-astar", 0.3)]


def test_the_alpha_sweep_also_sweeps_other_mmp_names_that_name_no_alpha():
    # It was silently ignored for mmp-astar/wp2: one row at --alpha instead of ten.
    got = parse("astar,mmp-astar/wp2", sweep=True, decay="progress")
    assert got == [Method("astar", "astar")] + [
        Method(f"mmp-astar@{a:g}/progress/wp2", "mmp-astar", a, 1.0, "progress", 2) for a in ALPHAS
    ]
    assert parse("mmp-astar/per-switch", sweep=True)[0] == Method(
        "mmp-astar@0.1/per-switch", "mmp-astar", 0.1, 1.0, "per-switch", None
    )
    # Still only where no alpha is named.
    assert parse("mmp-astar@0.3/wp2", sweep=True) == [
        Method("mmp-astar@0.3/wp2", "mmp-astar", 0.3, 1.0, "per-switch", 2)
    ]


def test_two_different_methods_under_one_name_are_refused():
    # parse_methods names every value exactly, so this guards any later naming slip:
    # the summary groups rows by name and would merge the two.
    a, b = Method("wastar:1.5", "wastar", 1.0, 1.5), Method("wastar:1.5", "wastar", 1.0, 1.5000001)
    with pytest.raises(InputError) as err:
        refuse_name_clashes([a, b])
    assert str(err.value) == "two different methods are both named 'wastar:1.5'; drop one of them"
    refuse_name_clashes([a, a, Method("astar", "astar")])  # the same method twice is no clash


def test_pareto_adds_its_set_in_front_of_the_named_methods():
    got = parse("astar,wastar:7", pareto=True)
    names = [m.name for m in got]
    assert names[:4] == ["astar", "llm-astar", "llm-astar/wp1", "wastar:1.1"]
    assert names[-1] == "wastar:7" and names.count("astar") == 1
    assert Method("llm-astar/wp1", "llm-astar", 1.0, 1.0, DEFAULT_DECAY, 1) in got
    assert [m.weight for m in got if m.kind == "wastar"][:5] == [1.1, 1.2, 1.25, 1.3, 1.35]
    assert parse("", pareto=True) == got[:-1]


REFUSED = [
    ("", "methods lists no method"),
    (" , ", "methods lists no method"),
    (
        "dijkstra",
        "unknown method 'dijkstra' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
        "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
    ),
    ("mmp-astarx", "unknown method 'mmp-astarx'"),
    ("mmp-astar@0", "method 'mmp-astar@0': alpha 0 is outside (0, 1]"),
    ("mmp-astar@1.5", "method 'mmp-astar@1.5': alpha 1.5 is outside (0, 1]"),
    ("mmp-astar@0.5:0", "method 'mmp-astar@0.5:0': alpha 0 is outside (0, 1]"),
    ("mmp-astar@0.5@0.3", "method 'mmp-astar@0.5@0.3': alpha must be numbers (a sweep: A:B:C)"),
    ("mmp-astar@", "method 'mmp-astar@': alpha must be numbers (a sweep: A:B:C)"),
    (
        "mmpastar@0.5",
        "unknown method 'mmpastar@0.5' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
        "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
    ),
    ("mmp-astarx@0.5", "unknown method 'mmp-astarx@0.5'"),
    ("mmp-astar@x", "method 'mmp-astar@x': alpha must be numbers (a sweep: A:B:C)"),
    (
        "mmp-astar/wp0",
        "method 'mmp-astar/wp0': 'wp0' is neither a decay schedule "
        "(per-switch, normalised, progress) nor a waypoint count (wpN, wpall)",
    ),
    (
        "mmp-astar/fast",
        "method 'mmp-astar/fast': 'fast' is neither a decay schedule "
        "(per-switch, normalised, progress) nor a waypoint count (wpN, wpall)",
    ),
    (
        "llm-astar/wpx",
        "method 'llm-astar/wpx': llm-astar takes one waypoint count (llm-astar/wpN, "
        "llm-astar/wpall) and no decay schedule (it is alpha 1)",
    ),
    # LLM-A* is alpha 1: a decay schedule would change nothing, so naming one is a mistake.
    (
        "llm-astar/wp2/per-switch",
        "method 'llm-astar/wp2/per-switch': llm-astar takes one waypoint count "
        "(llm-astar/wpN, llm-astar/wpall) and no decay schedule (it is alpha 1)",
    ),
    (
        "llm-astar/",
        "method 'llm-astar/': llm-astar takes one waypoint count (llm-astar/wpN, "
        "llm-astar/wpall) and no decay schedule (it is alpha 1)",
    ),
    ("wastar", "method 'wastar': use wastar:W with a number W >= 1"),
    ("wastar:0.5", "method 'wastar:0.5': the weight must be >= 1"),
    # Non-finite numbers pass float() but would fail every row: refused when parsed.
    ("wastar:nan", "method 'wastar:nan': the weight nan is not a finite number"),
    ("wastar:inf", "method 'wastar:inf': the weight inf is not a finite number"),
    ("wastar:1e309", "method 'wastar:1e309': the weight inf is not a finite number"),
    ("wastar:1.5:inf", "method 'wastar:1.5:inf': the weight inf is not a finite number"),
    ("mmp-astar@inf", "method 'mmp-astar@inf': alpha inf is not a finite number"),
    ("mmp-astar@0.5:nan/wp2", "method 'mmp-astar@0.5:nan/wp2': alpha nan is not a finite number"),
    # The head must be exactly wastar (item 19): wastarXYZ:2 used to run as wastar:2.
    (
        "wastarXYZ:2",
        "unknown method 'wastarXYZ:2' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
        "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
    ),
    (
        "wastar2",
        "unknown method 'wastar2' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
        "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
    ),
    # Two schedules or two counts used to mean the last one.
    (
        "mmp-astar/normalised/progress",
        "method 'mmp-astar/normalised/progress': two decay schedules ('normalised', 'progress'); name one",
    ),
    (
        "mmp-astar@0.5/normalized/normalised",
        "method 'mmp-astar@0.5/normalized/normalised': two decay schedules ('normalized', 'normalised'); name one",
    ),
    ("mmp-astar/wp2/wp4", "method 'mmp-astar/wp2/wp4': two waypoint counts ('wp2', 'wp4'); name one"),
    (
        "mmp-astar/wp2/progress/wpall",
        "method 'mmp-astar/wp2/progress/wpall': two waypoint counts ('wp2', 'wpall'); name one",
    ),
    ("wastar:2:heavy", "method 'wastar:2:heavy': the weight must be numbers (a sweep: A:B:C)"),
]


@pytest.mark.parametrize("text,message", REFUSED, ids=[r[0] or "empty" for r in REFUSED])
def test_refused_method_names_say_why_in_one_line(text, message):
    with pytest.raises(InputError) as err:
        parse(text)
    assert str(err.value) == message


def test_an_unknown_decay_option_is_refused_before_any_method_is_built():
    with pytest.raises(InputError) as err:
        parse("mmp-astar", decay="linear")
    assert str(err.value) == "decay schedule 'linear' is not one of per-switch, normalised, progress"


def test_guide_waypoint_counts_lists_each_count_once_in_order():
    # A* and weighted A* need no guidance; the rest one per waypoint count.
    ms = parse("astar,wastar:2,mmp-astar/wp2,llm-astar,llm-astar/wp2,mmp-astar/wpall,llm-only")
    assert guide_waypoint_counts(ms) == [2, None, ALL_WAYPOINTS]
    assert guide_waypoint_counts(parse("astar,wastar:1.5")) == []


# ------------------------------------------------------------------ path_valid

# 4 x 3 map, x to the right, y down; '#' blocked.
#   . . # .
#   . # . .
#   . . . .
OCC = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]], dtype=bool)


def test_a_free_path_of_single_steps_is_valid_under_every_rule():
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (3, 2)]
    for rule in ("always", "never", "no-corner-cut"):
        assert path_valid(OCC, path, rule, start=(0, 0), goal=(3, 2))
    assert path_valid(OCC, [(3, 0)], "always", start=(3, 0), goal=(3, 0))  # start == goal


@pytest.mark.parametrize(
    "path,why",
    [
        ([], "empty"),
        ([(0, 0), (1, 1), (2, 2)], "through the wall at (1, 1)"),
        ([(0, 0), (1, 0), (2, 0)], "ends on the wall at (2, 0)"),
        ([(0, 0), (0, 2)], "a jump of two cells"),
        ([(0, 0), (0, 0), (0, 1)], "a step of zero cells"),
        ([(0, 2), (-1, 2)], "off the map on the left (numpy would read the last column)"),
        ([(3, 2), (4, 2)], "off the map on the right"),
        ([(0, 0), (0, -1)], "off the map at the top (numpy would read the last row)"),
        ([(0, 1), (0, 2), (0, 3)], "off the map at the bottom"),
    ],
)
def test_paths_that_are_not_paths(path, why):
    for rule in ("always", "never", "no-corner-cut"):
        assert not path_valid(OCC, path, rule), (why, rule)


def test_diagonal_rules():
    # (1, 0) -> (2, 1): one of its corner cells, (2, 0), is blocked.
    cut = [(1, 0), (2, 1)]
    assert path_valid(OCC, cut, "always")
    assert not path_valid(OCC, cut, "no-corner-cut")
    assert not path_valid(OCC, cut, "never")
    # (0, 1) -> (1, 2): the corner (1, 1) blocked, (0, 2) free: still a cut.
    assert not path_valid(OCC, [(0, 1), (1, 2)], "no-corner-cut")
    # (2, 1) -> (3, 2): both corners free; a diagonal is a diagonal for "never".
    free_diagonal = [(2, 1), (3, 2)]
    assert path_valid(OCC, free_diagonal, "always")
    assert path_valid(OCC, free_diagonal, "no-corner-cut")
    assert not path_valid(OCC, free_diagonal, "never")
    with pytest.raises(InputError, match="diagonal rule 'NEVER'"):
        path_valid(OCC, free_diagonal, "NEVER")


def test_a_path_must_join_the_querys_start_and_goal():
    path = [(0, 0), (0, 1), (0, 2)]
    assert path_valid(OCC, path, start=(0, 0), goal=(0, 2))
    assert path_valid(OCC, path, start=[0, 0], goal=np.array([0, 2]))  # any point type
    assert not path_valid(OCC, path, start=(0, 1), goal=(0, 2))
    assert not path_valid(OCC, path, start=(0, 0), goal=(1, 2))
    assert not path_valid(OCC, list(reversed(path)), start=(0, 0), goal=(0, 2))
