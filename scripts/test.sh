#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs every test: lint, format and type
# checks (ruff, mypy, stubtest, clang-format), the C++ suite under
# ctest (plain, under ASan + UBSan, under TSan), a consumer project built
# against the installed CMake package and through add_subdirectory, a short libFuzzer run of every
# harness (when clang is installed) and the Python suite under pytest. Fails
# if any of them fails.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh || exit 1

status=0
echo "== lint and types: ruff check, ruff format --check, mypy, stubtest of _core, clang-format =="
.venv/bin/ruff check . || status=1
.venv/bin/ruff format --check . || status=1
.venv/bin/python -m mypy || status=1
.venv/bin/python -m mypy.stubtest mmp_astar._core --allowlist python/mmp_astar/_core.stubtest-allowlist || status=1
bash scripts/check_format.sh || status=1

echo "== ctest (C++ core) =="
cmake -S . -B build/ctest -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null \
  && cmake --build build/ctest -j "$(nproc)" >/dev/null \
  && ctest --test-dir build/ctest --output-on-failure || status=1

echo "== ctest under ASan + UBSan (build/asan, -DMMP_SANITIZE=ON) =="
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMMP_SANITIZE=ON \
    -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null \
  && cmake --build build/asan -j "$(nproc)" >/dev/null \
  && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --test-dir build/asan --output-on-failure || status=1

echo "== ctest under ThreadSanitizer (build/tsan, -DMMP_TSAN=ON) =="
cmake -S . -B build/tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMMP_TSAN=ON \
    -DPython_EXECUTABLE="$PWD/.venv/bin/python" >/dev/null \
  && cmake --build build/tsan -j "$(nproc)" >/dev/null \
  && TSAN_OPTIONS=halt_on_error=1 ctest --test-dir build/tsan --output-on-failure || status=1

echo "== the core as a CMake package: install + find_package, add_subdirectory (scripts/test_cmake_package.sh) =="
bash scripts/test_cmake_package.sh || status=1

echo "== fuzz (libFuzzer, ${MMP_FUZZ_SECONDS:-15} s per harness; scripts/fuzz.sh) =="
if command -v clang++ >/dev/null 2>&1; then
  bash scripts/fuzz.sh "${MMP_FUZZ_SECONDS:-15}" || status=1
else
  echo "fuzz: clang++ not installed; stage skipped"
fi

# Both pytest stages run on every core (pytest-xdist, from the package's test
# extra): -n auto starts one worker a core; --dist loadgroup keeps the tests
# marked cluster on one worker, one at a time (tests/conftest.py says why).
# MMP_PYTEST_WORKERS=0 runs them in this process, one at a time, as before.
XDIST=(-n "${MMP_PYTEST_WORKERS:-auto}" --dist loadgroup)
[ "${MMP_PYTEST_WORKERS:-}" = 0 ] && XDIST=()

echo "== pytest (Python layer, against the installed package) =="
.venv/bin/python -m pytest -q --durations=15 "${XDIST[@]}" tests || status=1

echo "== pytest against an ASan + UBSan build of the extension (build/asan-site) =="
# The same package built with -DMMP_SANITIZE=ON into its own folder, put first
# on PYTHONPATH; the sanitizer runtime (and libstdc++, so that ASan can
# intercept C++ throws) is preloaded into Python. Leak checking is off: the
# interpreter itself does not free everything at exit. The cluster tests
# (Dask processes, orchestration only) run once, in the plain stage above.
if [ "${MMP_SKIP_ASAN_PYTEST:-}" = 1 ]; then
  echo "skipped (MMP_SKIP_ASAN_PYTEST=1)"
else
  rm -rf build/asan-site
  if .venv/bin/python -m pip install -q --disable-pip-version-check --no-build-isolation --no-deps \
       --target build/asan-site . -Ccmake.define.MMP_SANITIZE=ON -Cbuild-dir=build/asan-py >/dev/null; then
    PRELOAD="$(g++ -print-file-name=libasan.so):$(g++ -print-file-name=libstdc++.so)"
    core=$(LD_PRELOAD="$PRELOAD" ASAN_OPTIONS=detect_leaks=0 PYTHONPATH="$PWD/build/asan-site" \
           .venv/bin/python -c "import mmp_astar._core as c; print(c.__file__)")
    case "$core" in
      "$PWD"/build/asan-site/*)
        LD_PRELOAD="$PRELOAD" ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
          UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 PYTHONPATH="$PWD/build/asan-site" \
          .venv/bin/python -m pytest -q -p no:cacheprovider -m "not cluster" "${XDIST[@]}" tests || status=1 ;;
      *) echo "the sanitized extension did not load (got: $core)"; status=1 ;;
    esac
  else
    echo "building the sanitized extension failed"; status=1
  fi
fi
exit $status
