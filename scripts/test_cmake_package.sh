#!/usr/bin/env bash
# Checks the C++ core as a CMake package, outside pip: with the system's
# Eigen, yaml-cpp and nlohmann-json (Debian: libeigen3-dev libyaml-cpp-dev
# nlohmann-json3-dev; scripts/bootstrap.sh installs them) and
# -DMMP_PIP_DEPS=OFF, it
#  (a) builds and installs the repository into a temporary prefix (the public
#      headers only, each of which must compile on its own), then builds
#      tests/cmake_consumer and the example examples/cpp against it
#      (find_package(mmp_astar CONFIG)) and runs the example on
#      examples/rooms.yaml: its length in metres must be the installed
#      mmp_plan's length_world for the same query;
#  (b) builds tests/cmake_consumer with the repository as its add_subdirectory;
# and runs the consumer (one planned query, path length checked) each time.
# Exits non-zero on any failure; prints a 'skipped' line and exits 0 when the
# system has no Eigen, yaml-cpp or nlohmann-json for CMake to find. Everything
# is built in a temporary directory (removed at exit; MMP_KEEP_TMP=1 keeps it).
#
#   scripts/test_cmake_package.sh        (extra cmake -D options via $MMP_CMAKE_ARGS)
#
# MMP_CORE_TREE=DIR installs (a) from that already built tree instead of
# building the core again, when it was configured as (a) would configure it
# (Release, -DMMP_PIP_DEPS=OFF, no sanitizer, no extension: scripts/test.sh's
# build/ctest, whose tests do not change the installed files); otherwise the
# core is built here.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$PWD"
JOBS="${MMP_JOBS:-2}"
# Word-split on purpose: a list of -D options.
# shellcheck disable=SC2206
EXTRA=(${MMP_CMAKE_ARGS:-})

TMP="$(mktemp -d "${TMPDIR:-/tmp}/mmp-cmake-package.XXXXXX")"
if [ "${MMP_KEEP_TMP:-}" = 1 ]; then
  echo "test_cmake_package: keeping $TMP"
else
  trap 'rm -rf "$TMP"' EXIT
fi
log() { echo "test_cmake_package: $*"; }
# Runs a step quietly; on failure shows its output and exits 1.
step() {
  local name="$1"; shift
  if ! "$@" >"$TMP/$name.log" 2>&1; then
    cat "$TMP/$name.log"
    log "FAILED: $name ($*)"
    exit 1
  fi
}

# Can CMake find the system's Eigen, yaml-cpp and nlohmann-json (no pip packages)?
mkdir -p "$TMP/probe"
cat >"$TMP/probe/CMakeLists.txt" <<'PROBE'
cmake_minimum_required(VERSION 3.18)
project(probe LANGUAGES CXX)  # CXX: the library architecture folder (Debian's yaml-cpp config) is searched
find_package(Eigen3 3.3 NO_MODULE)
find_package(nlohmann_json 3.10 CONFIG)
find_package(yaml-cpp 0.7 CONFIG)
if(NOT Eigen3_FOUND OR NOT nlohmann_json_FOUND OR NOT yaml-cpp_FOUND)
  message(FATAL_ERROR "missing: Eigen3=${Eigen3_FOUND} nlohmann_json=${nlohmann_json_FOUND} yaml-cpp=${yaml-cpp_FOUND}")
endif()
PROBE
if ! cmake -S "$TMP/probe" -B "$TMP/probe/build" "${EXTRA[@]}" >"$TMP/probe.log" 2>&1; then
  log "skipped (no system Eigen3 / nlohmann_json / yaml-cpp for CMake: apt-get install libeigen3-dev nlohmann-json3-dev libyaml-cpp-dev)"
  exit 0
fi

PREFIX="$TMP/prefix"
COMMON=(-DCMAKE_BUILD_TYPE=Release -DMMP_PIP_DEPS=OFF -DMMP_BUILD_PYTHON=OFF "${EXTRA[@]}")

# Whether DIR's cache holds the options (a) builds with: KEY=VALUE each.
same_options() {
  local tree="$1" kv; shift
  [ -f "$tree/CMakeCache.txt" ] || return 1
  for kv in "$@"; do
    grep -qE "^${kv%%=*}:[A-Z]+=${kv#*=}\$" "$tree/CMakeCache.txt" || return 1
  done
}
CORE="$TMP/core"
if [ -n "${MMP_CORE_TREE:-}" ] && [ ${#EXTRA[@]} -eq 0 ] \
   && same_options "$MMP_CORE_TREE" CMAKE_BUILD_TYPE=Release MMP_PIP_DEPS=OFF MMP_BUILD_PYTHON=OFF \
        MMP_SANITIZE=OFF MMP_TSAN=OFF MMP_FUZZ=OFF MMP_INSTALL=ON \
   && [ "$(grep -E '^CMAKE_HOME_DIRECTORY:' "$MMP_CORE_TREE/CMakeCache.txt" | cut -d= -f2-)" = "$REPO" ]; then
  CORE="$(cd "$MMP_CORE_TREE" && pwd)"
  log "(a) install $CORE (built with the same options) into $PREFIX, consumer via find_package"
  step build-core cmake --build "$CORE" -j "$JOBS" --target mmp_core mmp_plan
else
  [ -z "${MMP_CORE_TREE:-}" ] || log "$MMP_CORE_TREE was not configured as (a) needs: building the core here"
  log "(a) install into $PREFIX, consumer via find_package"
  step configure-core cmake -S "$REPO" -B "$CORE" "${COMMON[@]}" -DMMP_BUILD_TESTS=OFF
  step build-core cmake --build "$CORE" -j "$JOBS"
fi
step install-core cmake --install "$CORE" --prefix "$PREFIX"
for f in include/mmp/search.hpp include/mmp/grid.hpp include/mmp/io.hpp include/mmp/ros_map.hpp bin/mmp_plan; do
  [ -e "$PREFIX/$f" ] || { log "FAILED: $f not installed"; exit 1; }
done
# The readers' internals (cpp/src/internal) are not part of the package.
for f in message_text pgm result_json; do
  [ ! -e "$PREFIX/include/mmp/$f.hpp" ] || { log "FAILED: internal header mmp/$f.hpp installed"; exit 1; }
done
cfg="$(find "$PREFIX" -name mmp_astarConfig.cmake | head -n 1)"
[ -n "$cfg" ] && [ -f "$(dirname "$cfg")/mmp_astarConfigVersion.cmake" ] \
  || { log "FAILED: mmp_astarConfig.cmake / mmp_astarConfigVersion.cmake not installed"; exit 1; }
if grep -q nlohmann_json "$(dirname "$cfg")"/mmp_astarTargets*.cmake; then
  log "FAILED: the installed package names nlohmann-json (a private dependency)"; exit 1
fi
step configure-installed cmake -S "$REPO/tests/cmake_consumer" -B "$TMP/installed" "${COMMON[@]}" \
  -DCMAKE_PREFIX_PATH="$PREFIX"
step build-installed cmake --build "$TMP/installed" -j "$JOBS"
"$TMP/installed/app" || { log "FAILED: consumer against the installed package"; exit 1; }

# Every installed header on its own (one translation unit each): none may
# need a header that was not installed.
mkdir -p "$TMP/headers"
{
  echo 'cmake_minimum_required(VERSION 3.18)'
  echo 'project(headers LANGUAGES CXX)'
  echo 'find_package(mmp_astar CONFIG REQUIRED)'
  echo 'add_library(headers OBJECT)'
  echo 'target_link_libraries(headers PRIVATE mmp::core)'
} >"$TMP/headers/CMakeLists.txt"
for h in "$PREFIX"/include/mmp/*.hpp; do
  name="$(basename "$h" .hpp)"
  echo "#include \"mmp/$name.hpp\"" >"$TMP/headers/$name.cpp"
  echo "target_sources(headers PRIVATE $name.cpp)" >>"$TMP/headers/CMakeLists.txt"
done
step configure-headers cmake -S "$TMP/headers" -B "$TMP/headers/build" "${COMMON[@]}" -DCMAKE_PREFIX_PATH="$PREFIX"
step build-headers cmake --build "$TMP/headers/build" -j "$JOBS"

# The README's C++ example, against the installed package, on the shipped ROS map.
step configure-example cmake -S "$REPO/examples/cpp" -B "$TMP/example" "${COMMON[@]}" -DCMAKE_PREFIX_PATH="$PREFIX"
step build-example cmake --build "$TMP/example" -j "$JOBS"
"$TMP/example/plan_ros_map" "$REPO/examples/rooms.yaml" -1.7 -1.2 1.5 1.0 >"$TMP/example.out" \
  || { cat "$TMP/example.out"; log "FAILED: the example examples/cpp"; exit 1; }
example_m="$(sed -n 's/^length_m //p' "$TMP/example.out")"
native_m="$("$PREFIX/bin/mmp_plan" --map "$REPO/examples/rooms.yaml" --frame world --start=-1.7,-1.2 --goal=1.5,1.0 \
  --diagonal no-corner-cut --mode fast | sed -n 's/.*"length_world":\([^,}]*\).*/\1/p')"
awk -v a="$example_m" -v b="$native_m" 'BEGIN { d = a - b; exit !(a > 0 && d < 1e-9 && d > -1e-9) }' \
  || { log "FAILED: the example's length $example_m m is not mmp_plan's length_world $native_m m"; exit 1; }
log "example: $(head -n 1 "$TMP/example.out"), $example_m m (mmp_plan: $native_m m)"
"$PREFIX/bin/mmp_plan" --map "$REPO/examples/demo_scene.json" | grep -q '"found":true' \
  || { log "FAILED: installed mmp_plan"; exit 1; }

log "(b) consumer with the repository as add_subdirectory"
step configure-subdir cmake -S "$REPO/tests/cmake_consumer" -B "$TMP/subdir" "${COMMON[@]}" \
  -DMMP_SOURCE_DIR="$REPO"
step build-subdir cmake --build "$TMP/subdir" -j "$JOBS" --target app
"$TMP/subdir/app" || { log "FAILED: consumer through add_subdirectory"; exit 1; }

log "ok"
