"""The command line's surface (``--version``: tests/project/test_version.py): a help line
for every flag (with its default where it has one), the flags grouped, the
method families and the dataset kinds named in the help."""

from __future__ import annotations

import argparse
import re

import pytest

from mmp_astar.cli.main import build_parser

from run_helpers import mmp


def commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def flags_of(parser):
    return [
        a
        for a in parser._actions
        if not isinstance(a, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction))
    ]


@pytest.mark.parametrize("command", ["", "plan", "bench", "render", "gen", "report"])
def test_every_flag_has_a_help_line_with_its_default(command):
    top, subs = commands()
    parser = subs[command] if command else top
    bare = [a.option_strings or [a.dest] for a in flags_of(parser) if not (a.help or "").strip()]
    assert bare == [], f"mmp {command}: flags without help: {bare}"
    # A flag with a value it takes when not given says which (a store_true's False needs no word).
    silent = [
        a.option_strings
        for a in flags_of(parser)
        if a.default not in (None, False, argparse.SUPPRESS) and "default" not in a.help.lower()
    ]
    assert silent == [], f"mmp {command}: flags whose help does not give the default: {silent}"


@pytest.mark.parametrize("command", ["plan", "bench", "render", "gen"])
def test_the_flags_are_grouped(command):
    """Only -h stays in argparse's catch-all group; every other flag is in a
    named group (map and query, method, models, robot, run, output)."""
    _, subs = commands()
    parser = subs[command]
    loose = [a.option_strings for a in parser._optionals._group_actions if not isinstance(a, argparse._HelpAction)]
    assert loose == []
    titles = {g.title for g in parser._action_groups} - {parser._optionals.title, parser._positionals.title}
    assert titles <= {"map and query", "method", "models", "robot", "run", "output"} and len(titles) >= 2


# Every family of the bench method grammar (SPEC section 9, docs/design.md's
# --methods row), one spelling each; parse_methods must accept it, so the
# list is the grammar's, not just this test's.
FAMILIES = {
    "astar": "astar",
    "llm-astar": "llm-astar",
    "mmp-astar": "mmp-astar",
    "wastar": "wastar:1.5",
    "corridor": "corridor:1.2",
    "llm-only": "llm-only",
    "llm-vlm-only": "llm-vlm-only",
}


def test_methods_help_names_every_family_and_the_default():
    from mmp_astar.bench.methods import parse_methods

    _, subs = commands()
    action = next(a for a in subs["bench"]._actions if a.dest == "methods")
    words = set(re.findall(r"[a-z][a-z-]*", action.help))
    for family, spelling in FAMILIES.items():
        assert parse_methods(spelling, alpha=0.7, sweep=False), spelling
        assert family in words, family
    assert f"default {action.default}" in action.help


def test_gen_help_describes_each_kind():
    proc = mmp("gen", "--help", timeout=60)
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())
    _, subs = commands()
    kinds = next(a for a in subs["gen"]._actions if a.dest == "kind").choices
    assert sorted(kinds) == ["complexity", "irregular", "scale"]
    # Each kind named with what it is: its groups (as bench/generate writes them).
    for kind, group in [("complexity", "level_1"), ("scale", "scale_1"), ("irregular", "level_1")]:
        assert re.search(rf"{kind}: {group}\b", text), kind


def test_plan_help_shows_the_groups_in_a_real_process():
    proc = mmp("plan", "--help", timeout=60)
    assert proc.returncode == 0, proc.stderr
    for title in ("map and query:", "method:", "models:", "run:", "output:"):
        assert f"\n{title}" in proc.stdout, title
    models = proc.stdout.split("\nmodels:")[1].split("\nrun:")[0]
    assert "--llm-base-url URL" in models and "--cache-mode" in models
