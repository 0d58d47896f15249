#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, -DMMP_FUZZ=ON) in build/fuzz; for
# each, replays its whole seed corpus (cpp/fuzz/corpus/<harness>/, every input
# once: -runs=0), then fuzzes for N seconds (default 20; 0: the replay only)
# from a copy of it. Fails if any harness finds a crash, leak, UB or timeout;
# the reproducer is left in build/fuzz/artifacts/<harness>/.
#
#   scripts/fuzz.sh [SECONDS] [HARNESS...]      e.g. scripts/fuzz.sh 300 search
#
# scripts/test.sh (every change) runs it with 0: the seed replay only; the
# timed runs (minutes per harness) are by hand after a change to a parser or
# the search, and before a release (docs/reliability.md section 6).
#
# MMP_WERROR=ON (scripts/test.sh sets it) fails the build on a compiler warning.
#
# Per-harness libFuzzer statistics (executions, coverage, features) go to
# build/fuzz/logs/<harness>.log; a summary line per harness is printed.
set -uo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-20}"
shift || true
HARNESSES=("$@")
[ ${#HARNESSES[@]} -gt 0 ] || HARNESSES=(query_json llm_astar_env movingai_map movingai_scen search ros_yaml pgm block_abstraction inflation npy_costs)
CXX_CLANG="${CXX_CLANG:-$(command -v clang++ || true)}"
if [ -z "$CXX_CLANG" ]; then
  echo "fuzz: clang++ not found (apt-get install clang libclang-rt-dev)" >&2
  exit 2
fi
PY="$PWD/.venv/bin/python"
[ -x "$PY" ] || PY="$(command -v python3)"
B=build/fuzz
cmake -S . -B "$B" -DCMAKE_CXX_COMPILER="$CXX_CLANG" -DMMP_FUZZ=ON -DMMP_BUILD_TESTS=OFF \
  -DMMP_BUILD_PYTHON=OFF -DMMP_WERROR="${MMP_WERROR:-OFF}" -DPython_EXECUTABLE="$PY" >/dev/null || exit 1
targets=()
for h in "${HARNESSES[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$B" -j "$(nproc)" --target "${targets[@]}" >/dev/null || exit 1

mkdir -p "$B/logs"
# one HARNESS: its seed replay, then SECONDS_EACH of fuzzing; prints its
# summary line (and the first error lines), returns non-zero on a finding.
one() {
  local h="$1" work="$B/corpus/$1" art="$B/artifacts/$1/" log="$B/logs/$1.log" rc execs last cov ft crashes
  mkdir -p "$work" "$art"
  cp -n cpp/fuzz/corpus/"$h"/* "$work"/ 2>/dev/null || true
  # Every seed, once, from the repository's own folder (nothing is written
  # there with -runs=0): a seed that once found a bug keeps checking its fix.
  if ! "$B/cpp/fuzz/fuzz_$h" cpp/fuzz/corpus/"$h" -runs=0 -rss_limit_mb=2048 -timeout=10 \
      -artifact_prefix="$art" >"$B/logs/$h.replay.log" 2>&1; then
    printf 'fuzz %-14s seed replay FAILED (%s seeds)\n' "$h" "$(ls cpp/fuzz/corpus/"$h" | wc -l)"
    grep -E 'ERROR|SUMMARY|check failed|runtime error' "$B/logs/$h.replay.log" | head -5
    return 1
  fi
  [ "$SECONDS_EACH" = 0 ] && { printf 'fuzz %-14s seed replay ok (%s seeds)\n' "$h" "$(ls "$work" | wc -l)"; return 0; }
  # rss 2 GB, 10 s per input; detect_leaks is on by default under ASan.
  "$B/cpp/fuzz/fuzz_$h" "$work" -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 \
    -max_len=4096 -seed="${MMP_FUZZ_SEED:-1}" -print_final_stats=1 -artifact_prefix="$art" >"$log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*$')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*$')
  crashes=$(ls "$art" 2>/dev/null | wc -l)
  printf 'fuzz %-14s %4ss  execs=%s cov=%s ft=%s corpus=%s artifacts=%s rc=%s\n' \
    "$h" "$SECONDS_EACH" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$(ls "$work" | wc -l)" "$crashes" "$rc"
  [ "$rc" -eq 0 ] || grep -E 'ERROR|SUMMARY|check failed|runtime error' "$log" | head -5
  return "$rc"
}

# The harnesses run side by side, one a core (MMP_FUZZ_JOBS to choose): a
# libFuzzer run is one thread, and each still fuzzes SECONDS_EACH of wall
# time from its own corpus with the same seed, so on an idle machine each
# gets the executions it got alone; the lines are printed in harness order.
JOBS="${MMP_FUZZ_JOBS:-$(nproc)}"
for h in "${HARNESSES[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n; done
  rm -f "$B/logs/$h.rc"
  { one "$h"; echo $? >"$B/logs/$h.rc"; } >"$B/logs/$h.summary" 2>&1 &
done
wait
status=0
for h in "${HARNESSES[@]}"; do
  cat "$B/logs/$h.summary"
  [ "$(cat "$B/logs/$h.rc" 2>/dev/null)" = 0 ] || status=1
done
exit $status
