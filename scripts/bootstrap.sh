#!/usr/bin/env bash
# Sets up a fresh machine: system packages for the C++ tests, a virtual
# environment in .venv, and the package itself built by `pip install .`.
# Safe to run again; it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -f /usr/include/doctest/doctest.h ] || [ ! -f /usr/include/eigen3/Eigen/Core ] || [ ! -f /usr/include/nlohmann/json.hpp ]; then
  # doctest (C++ unit tests). Debian package; needs root (CI and dev machines are).
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq doctest-dev libeigen3-dev nlohmann-json3-dev >/dev/null
  else
    echo "bootstrap: doctest not found and no apt-get; C++ tests will be skipped" >&2
  fi
fi

# clang + its runtime (libFuzzer, sanitizers) for the fuzz stage of
# scripts/test.sh; optional: without it that stage is skipped. MMP_NO_CLANG=1
# skips the install. (About 15-60 s on a fresh Debian machine.)
if [ -z "${MMP_NO_CLANG:-}" ] && ! command -v clang++ >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq clang libclang-rt-14-dev >/dev/null; } \
    || echo "bootstrap: could not install clang; the fuzz stage will be skipped" >&2
fi

# clang-format for the C++ format check (scripts/check_format.sh; skipped
# without it, or with MMP_NO_CLANG=1).
if [ -z "${MMP_NO_CLANG:-}" ] && ! command -v clang-format >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq clang-format >/dev/null; } \
    || echo "bootstrap: could not install clang-format; the C++ format check will be skipped" >&2
fi

# Debian's chromium for the headless-browser test of report.html
# (tests/test_report_html.py: skipped without it, failed under CI=true);
# optional: MMP_NO_CHROMIUM=1 skips the install.
if [ -z "${MMP_NO_CHROMIUM:-}" ] && ! command -v chromium >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null; } \
      || echo "bootstrap: could not install chromium; the report.html browser test will be skipped" >&2
  else
    echo "bootstrap: chromium not found and no apt-get; the report.html browser test will be skipped" >&2
  fi
fi

PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
# Build requirements also go into the venv so that the plain CMake build (ctest)
# finds the same Eigen and nlohmann-json as the wheel build.
.venv/bin/python -m pip install -q --disable-pip-version-check \
  "cmeel-eigen==3.4.1" "nlohmann-json==3.12.0" "pybind11==3.1.0" "scikit-build-core==1.2.0"
# The real user path: an isolated `pip install .` through scikit-build-core.
.venv/bin/python -m pip install -q --disable-pip-version-check ".[test,dask]"
# The lint and type checkers scripts/test.sh runs, pinned: a new release must
# not turn CI red on unchanged code.
.venv/bin/python -m pip install -q --disable-pip-version-check "ruff==0.17.7" "mypy==2.4.1"
