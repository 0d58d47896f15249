#!/usr/bin/env bash
# Sets up a fresh machine (a bare Debian included): system packages for the
# build and the C++ tests, a virtual environment in .venv, and the package
# itself built by `pip install .`. Safe to run again; it only installs what
# is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"

# System packages, from the distribution's default versions (no pinned
# compiler major): whatever is missing is installed by one `apt-get update`
# and one `apt-get install` (needs root or sudo; CI and dev machines have it).
#   required: cmake, g++, python3 with its headers (CMake's Development.Module
#     needs Python.h) and venv, Eigen, yaml-cpp and nlohmann-json (the CMake
#     package test builds against Debian's), doctest (the C++ unit tests);
#   optional: clang with its runtime (libFuzzer and the sanitizers: the fuzz
#     stage) and clang-format (the C++ format check), MMP_NO_CLANG=1 skips
#     them; chromium (the headless-browser test of report.html, failed under
#     CI=true without it), MMP_NO_CHROMIUM=1 skips it. Without them those
#     checks are skipped with a warning.
required=() optional=()
have() { command -v "$1" >/dev/null 2>&1; }
have cmake || required+=(cmake)
have g++ || required+=(g++)
if ! have "$PYTHON"; then
  required+=(python3 python3-dev python3-venv)
else
  "$PYTHON" -c 'import os, sysconfig; assert os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' \
    2>/dev/null || required+=(python3-dev)
  "$PYTHON" -c 'import ensurepip, venv' 2>/dev/null || required+=(python3-venv)
fi
[ -f /usr/include/doctest/doctest.h ] || required+=(doctest-dev)
[ -f /usr/include/eigen3/Eigen/Core ] || required+=(libeigen3-dev)
[ -f /usr/include/yaml-cpp/yaml.h ] || required+=(libyaml-cpp-dev)
[ -f /usr/include/nlohmann/json.hpp ] || required+=(nlohmann-json3-dev)
if [ -z "${MMP_NO_CLANG:-}" ]; then
  # libclang-rt-dev: the runtime of the default clang (Debian's llvm-defaults),
  # which clang itself does not pull in; without it -fsanitize=fuzzer cannot link.
  if ! have clang++; then
    optional+=(clang libclang-rt-dev)
  elif ! echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' \
      | clang++ -x c++ -fsanitize=fuzzer,address - -o /dev/null 2>/dev/null; then
    optional+=(libclang-rt-dev)
  fi
  have clang-format || optional+=(clang-format)
fi
[ -n "${MMP_NO_CHROMIUM:-}" ] || have chromium || optional+=(chromium)

if [ ${#required[@]} -gt 0 ] || [ ${#optional[@]} -gt 0 ]; then
  if have apt-get; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "bootstrap: apt-get install ${required[*]} ${optional[*]}"
    $SUDO apt-get update -qq
    apt_install() { DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null; }
    if ! apt_install "${required[@]}" "${optional[@]}"; then
      # An optional package this release does not have must not stop the rest.
      echo "bootstrap: could not install ${optional[*]}; the checks that need them will be skipped" >&2
      [ ${#required[@]} -eq 0 ] || apt_install "${required[@]}"
    fi
  elif [ ${#required[@]} -gt 0 ]; then
    echo "bootstrap: missing ${required[*]} and no apt-get: install them (or their equivalents) first" >&2
    exit 1
  else
    echo "bootstrap: no apt-get; ${optional[*]} missing, the checks that need them will be skipped" >&2
  fi
fi

if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
# Build requirements also go into the venv so that the sanitizer CMake trees
# (build/asan, build/tsan) and the fuzz tree find the same Eigen, yaml-cpp and
# nlohmann-json as the wheel.
.venv/bin/python -m pip install -q --disable-pip-version-check \
  "cmeel-eigen==3.4.1" "cmeel-yaml-cpp==0.8.0" "nlohmann-json==3.12.0" "pybind11==3.1.0" "scikit-build-core==1.2.0"
# The real user path: an isolated `pip install .` through scikit-build-core.
.venv/bin/python -m pip install -q --disable-pip-version-check ".[test,dask]"
# The lint and type checkers scripts/test.sh runs, pinned: a new release must
# not turn CI red on unchanged code.
.venv/bin/python -m pip install -q --disable-pip-version-check "ruff==0.17.7" "mypy==2.4.1"
