#!/usr/bin/env bash
# Mutation testing, a developer tool (not run in CI): mutmut mutates the
# Python layer's failure policy, parsers, metrics and client one small change
# at a time and reruns the tests that reach the changed function; a mutant
# that no test kills ("survived") marks code whose behaviour no test pins.
#
#   scripts/mutation.sh [FILE.py ...]     default: guidance/planner.py guidance/parsing.py guidance/selection.py
#                                         guidance/replies.py bench/metrics.py guidance/client.py guidance/presets.py
#
# mutmut needs its own environment (it is no dependency of the package):
#   python3 -m venv /work/venv-mutmut && /work/venv-mutmut/bin/pip install mutmut
#   plus the test dependencies (numpy, pillow, requests, pytest, hypothesis, scipy, networkx),
#   e.g. a .pth file pointing at the project's .venv site-packages; then
#   MMP_MUTMUT=/work/venv-mutmut/bin/mutmut scripts/mutation.sh guidance/parsing.py
# The native extension must be built and copied into python/mmp_astar/ first.
# Work happens in build/mutation/ (a copy: the tree is never mutated in place).
# MMP_MUTMUT_JOBS sets the parallel children (default 2); MMP_MUTATION_WORK
# another work folder, so that two files can be run side by side; MMP_MUTANTS
# a subset of mutants (names or globs, see below). Subprocess-based tests
# (the CLI run as `python -m mmp_astar.cli`) do not count as reaching a
# function, so mutants covered only by them are run against no test and
# reported as "no tests" rather than survived.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
MUTMUT=${MMP_MUTMUT:-mutmut}
JOBS=${MMP_MUTMUT_JOBS:-2}
WORK=${MMP_MUTATION_WORK:-$ROOT/build/mutation}
if [ "$#" -gt 0 ]; then FILES=("$@"); else
  FILES=(guidance/planner.py guidance/parsing.py guidance/selection.py guidance/replies.py bench/metrics.py
    guidance/client.py guidance/presets.py)
fi

command -v "$MUTMUT" >/dev/null || { echo "mutation.sh: $MUTMUT not found (set MMP_MUTMUT)" >&2; exit 2; }
ls "$ROOT"/python/mmp_astar/_core*.so >/dev/null 2>&1 || { echo "mutation.sh: build the native extension first" >&2; exit 2; }
for f in "${FILES[@]}"; do
  [ -f "$ROOT/python/mmp_astar/$f" ] || { echo "mutation.sh: no python/mmp_astar/$f" >&2; exit 2; }
done

# The work folder is replaced whole, so only one this script made (it holds
# the marker) or an empty or missing one: MMP_MUTATION_WORK=$HOME must not
# delete a home folder.
MARKER=.mmp-mutation-work
made_here() { [ -e "$WORK/$MARKER" ] || grep -qs '^\[mutmut\]' "$WORK/setup.cfg"; }  # marker, or an older run's layout
if [ -e "$WORK" ] && ! made_here && [ -n "$(ls -A "$WORK" 2>/dev/null)" ]; then
  echo "mutation.sh: $WORK is not empty and was not made by this script; pick another MMP_MUTATION_WORK" >&2
  exit 2
fi
rm -rf "$WORK"
mkdir -p "$WORK/src"
touch "$WORK/$MARKER"
cp -r "$ROOT/python/mmp_astar" "$WORK/src/"
find "$WORK/src" -name __pycache__ -prune -exec rm -rf {} +
cp -r "$ROOT/tests" "$ROOT/examples" "$ROOT/prompts" "$ROOT/scripts" "$ROOT/perf" "$WORK/"
{
  echo "[mutmut]"
  echo "source_paths = src"
  echo "only_mutate ="
  for f in "${FILES[@]}"; do echo "    src/mmp_astar/$f"; done
  # The cluster tests start Dask clusters and subprocesses per test (seconds
  # each); they check the runner, which no file here is, and rerunning them
  # for every mutant made one file take hours.
  # A mutant that loops forever is stopped after 5x the covering tests' own
  # time (mutmut's default, 15x, spent most of parsing.py's run on a handful
  # of such loops); it counts as a timeout, not as a kill or a survivor.
  echo "timeout_multiplier = 5"
  echo "pytest_add_cli_args ="
  echo "    -m"
  echo "    not cluster"
  echo "also_copy ="
  echo "    examples"
  echo "    prompts"
  echo "    scripts"
  echo "    perf"
} > "$WORK/setup.cfg"

cd "$WORK"
# MMP_MUTANTS: mutant names or globs (e.g. 'mmp_astar.guidance.guiding.x*guide_query*')
# to run only those, as after new tests aimed at one function's survivors.
# shellcheck disable=SC2086
"$MUTMUT" run --max-children "$JOBS" ${MMP_MUTANTS:-} || true
"$MUTMUT" results --all true > results.txt 2>&1 || "$MUTMUT" results > results.txt 2>&1 || true
# Score per file: killed / (killed + survived), from mutmut's per-mutant status.
python3 - "${FILES[@]}" <<'PY'
import collections, re, sys
counts = collections.defaultdict(collections.Counter)
alive = collections.defaultdict(collections.Counter)  # survivors per function
for line in open("results.txt", encoding="utf-8", errors="replace"):
    m = re.match(r"\s*mmp_astar\.(\w+)\.(\S+?)__mutmut_\d+:\s*(\w[\w ]*)", line)
    if m:
        counts[m.group(1) + ".py"][m.group(3).strip()] += 1
        if m.group(3).strip() == "survived":
            name = m.group(2)  # mutmut's x_function or x\u01c1Class\u01c1method
            name = name[2:].replace("\u01c1", ".") if name.startswith("x\u01c1") else name[2:]
            alive[m.group(1) + ".py"][name] += 1
for f in sys.argv[1:]:
    c = counts.get(f, collections.Counter())
    killed, survived = c["killed"], c["survived"]
    rest = ", ".join(f"{k} {v}" for k, v in sorted(c.items()) if k not in ("killed", "survived"))
    score = f"{100.0 * killed / (killed + survived):.1f}%" if killed + survived else "n/a"
    print(f"{f}: score {score} (killed {killed}, survived {survived}{', ' + rest if rest else ''})")
    for name, n in alive[f].most_common():
        print(f"    {n:4d} survived in {name}")
PY
echo "details: $WORK/results.txt (mutmut show NAME in $WORK for a mutant's diff)"
