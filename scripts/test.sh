#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs every test: lint, format and type
# checks (ruff, mypy, stubtest, clang-format), the C++ suite under ctest
# (plain, under ASan + UBSan, under TSan), a consumer project built against
# the installed CMake package and through add_subdirectory, every fuzz
# harness's seed corpus replayed (when clang is installed; the timed fuzzing
# is scripts/fuzz.sh, by hand), the Python suite under pytest, and its tests
# that reach the native core again against the ASan + UBSan build. Fails if
# any of them fails. Each stage prints its wall time (`== NAME: N s`) and a
# summary of them all is printed at the end.
set -uo pipefail
cd "$(dirname "$0")/.."

status=0
SUMMARY=()
T_START=$SECONDS
# stage NAME CMD...: runs CMD, prints its wall time, records it for the summary.
stage() {
  local name="$1"; shift
  local t0=$SECONDS rc
  echo "== $name =="
  "$@"; rc=$?
  local dt=$((SECONDS - t0)) verdict=ok
  [ "$rc" = 0 ] || { verdict="FAILED (rc=$rc)"; status=1; }
  echo "== $name: $dt s"
  SUMMARY+=("$(printf '%-22s %5d s  %s' "$name" "$dt" "$verdict")")
}
summary() {
  echo "== stage times (wall clock) =="
  printf '%s\n' "${SUMMARY[@]}"
  printf '%-22s %5d s\n' total $((SECONDS - T_START))
}

stage bootstrap bash scripts/bootstrap.sh || true
if [ "$status" != 0 ]; then summary; exit 1; fi

lint() {
  local s=0
  .venv/bin/ruff check . || s=1
  .venv/bin/ruff format --check . || s=1
  .venv/bin/python -m mypy || s=1
  .venv/bin/python -m mypy.stubtest mmp_astar._core --allowlist python/mmp_astar/_core.stubtest-allowlist || s=1
  bash scripts/check_format.sh || s=1
  return $s
}
stage lint lint

# The plain C++ suite, on Debian's Eigen and nlohmann-json (-DMMP_PIP_DEPS=OFF,
# what a user of the CMake package builds with; the sanitizer trees below use
# the pip packages, as the wheel does). scripts/test_cmake_package.sh installs
# this same tree rather than building the core again. Every C++ build here
# fails on a compiler warning (MMP_WERROR; a user's build only shows them).
ctest_plain() {
  cmake -S . -B build/ctest -DCMAKE_BUILD_TYPE=Release -DMMP_PIP_DEPS=OFF -DMMP_WERROR=ON >/dev/null \
    && cmake --build build/ctest -j "$(nproc)" >/dev/null \
    && ctest --test-dir build/ctest --output-on-failure
}
stage ctest ctest_plain

# The sanitizer trees at -O1 with line tables only (-g1): the sanitizers'
# own advice (ASan and TSan find the same errors, their reports name file and
# line), and about half the compile time of -O2 -g on the heaviest files
# (the JSON loaders, the search, the binding; docs/reliability.md section 6).
SAN_FLAGS=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")

# One ASan + UBSan tree for both: the ctest binaries and the extension
# (MMP_BUILD_PYTHON=ON) that the pytest stage under ASan imports.
ctest_asan() {
  cmake -S . -B build/asan "${SAN_FLAGS[@]}" -DMMP_SANITIZE=ON -DMMP_BUILD_PYTHON=ON -DMMP_WERROR=ON \
      -DPython_EXECUTABLE="$PWD/.venv/bin/python" -Dpybind11_DIR="$(.venv/bin/python -m pybind11 --cmakedir)" \
      >/dev/null \
    && cmake --build build/asan -j "$(nproc)" >/dev/null \
    && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
       ctest --test-dir build/asan --output-on-failure
}
stage ctest-asan ctest_asan

ctest_tsan() {
  cmake -S . -B build/tsan "${SAN_FLAGS[@]}" -DMMP_TSAN=ON -DMMP_WERROR=ON \
      -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null \
    && cmake --build build/tsan -j "$(nproc)" >/dev/null \
    && TSAN_OPTIONS=halt_on_error=1 ctest --test-dir build/tsan --output-on-failure
}
stage ctest-tsan ctest_tsan

stage cmake-package env MMP_CORE_TREE=build/ctest bash scripts/test_cmake_package.sh

# Every seed of every harness replayed (the inputs that once found a bug
# keep checking their fix); the timed fuzzing is scripts/fuzz.sh SECONDS, by
# hand after a change to a parser or the search and before a release
# (docs/reliability.md section 6). MMP_FUZZ_SECONDS=N fuzzes N s each here too.
fuzz() {
  if command -v clang++ >/dev/null 2>&1; then
    MMP_WERROR=ON bash scripts/fuzz.sh "${MMP_FUZZ_SECONDS:-0}"
  else
    echo "fuzz: clang++ not installed; stage skipped"
  fi
}
stage fuzz fuzz

# Both pytest stages run on every core (pytest-xdist, from the package's test
# extra): -n auto starts one worker a core; --dist loadgroup keeps the tests
# marked cluster on one worker, one at a time (tests/conftest.py says why).
# MMP_PYTEST_WORKERS=0 runs them in this process, one at a time, as before.
XDIST=(-n "${MMP_PYTEST_WORKERS:-auto}" --dist loadgroup)
[ "${MMP_PYTEST_WORKERS:-}" = 0 ] && XDIST=()

# MMP_CHECK_NATIVE_RULE=1: a test the ASan stage leaves out (not marked native,
# tests/support/native_reach.py) fails here if it reaches the core all the same.
stage pytest env MMP_CHECK_NATIVE_RULE=1 .venv/bin/python -m pytest -q --durations=15 "${XDIST[@]}" tests

# The package's Python sources laid out as the wheel lays them (prompts/ and
# examples/ inside it), with build/asan's extension, first on PYTHONPATH; the
# sanitizer runtime (and libstdc++, so that ASan can intercept C++ throws) is
# preloaded into Python, and MMP_PLAN names build/asan's mmp_plan, so the
# tests that start it start the sanitized one. Leak checking is off: the
# interpreter itself does not free everything at exit. Only the tests marked
# native run (tests/support/native_reach.py: those that may reach the core); the
# cluster tests (Dask processes, orchestration only) and the pure-Python ones
# run once, in the plain stage above.
pytest_asan() {
  local site=build/asan-site ext
  ext=$(ls build/asan/_core*.so 2>/dev/null | head -n 1)
  [ -n "$ext" ] || { echo "build/asan has no _core extension (the ctest-asan stage builds it)"; return 1; }
  rm -rf "$site" && mkdir -p "$site" \
    && cp -r python/mmp_astar "$site/" && cp -r prompts examples "$site/mmp_astar/" && cp "$ext" "$site/mmp_astar/" \
    || return 1
  PRELOAD="$(g++ -print-file-name=libasan.so):$(g++ -print-file-name=libstdc++.so)"
  core=$(LD_PRELOAD="$PRELOAD" ASAN_OPTIONS=detect_leaks=0 PYTHONPATH="$PWD/$site" \
         .venv/bin/python -c "import mmp_astar._core as c; print(c.__file__)")
  case "$core" in
    "$PWD/$site"/*) echo "pytest-asan: mmp_astar._core from $core" ;;
    *) echo "the sanitized extension did not load (got: $core)"; return 1 ;;
  esac
  LD_PRELOAD="$PRELOAD" ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
    UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 PYTHONPATH="$PWD/$site" MMP_PLAN="$PWD/build/asan/mmp_plan" \
    .venv/bin/python -m pytest -q -p no:cacheprovider -m "native and not cluster" "${XDIST[@]}" tests
}
if [ "${MMP_SKIP_ASAN_PYTEST:-}" = 1 ]; then
  echo "== pytest-asan: skipped (MMP_SKIP_ASAN_PYTEST=1)"
else
  stage pytest-asan pytest_asan
fi
summary
exit $status
