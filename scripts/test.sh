#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh --tests), then runs every test: ctest (static and shared
# builds of the library, and the sanitizer builds of scripts/sanitize.sh unless
# GRASP_TOOL_SANITIZE=0) and pytest.
# Exits non-zero if either fails.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash scripts/setup.sh --tests || exit 1
status=0
.venv/bin/ctest --test-dir build/cpp --output-on-failure -j2 || status=1
# The library again as shared libraries (BUILD_SHARED_LIBS=ON, only the public API exported):
# every C++ test but the CGAL comparison (slow to compile; the hull code is the same), and the
# package tests (install, find_package, add_subdirectory) against the shared build.
printf '[test] building the shared-library C++ tests in build/cpp-shared\n' >&2
{ .venv/bin/cmake -S . -B build/cpp-shared -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_MAKE_PROGRAM="$root/.venv/bin/ninja" -DBUILD_SHARED_LIBS=ON \
    -DGRASP_TOOL_BUILD_TESTS=ON -DGRASP_TOOL_TEST_CGAL=OFF >/dev/null &&
  .venv/bin/cmake --build build/cpp-shared &&
  .venv/bin/ctest --test-dir build/cpp-shared --output-on-failure -j2; } || status=1
# The C++ tests under ASan + UBSan, the multithreaded ones under TSan (build/asan, build/tsan;
# docs/reliability.md, "Sanitizers and allocations"): part of every run, so CI runs them.
# GRASP_TOOL_SANITIZE=0 skips them (a quick local run); anything else runs them.
if [[ "${GRASP_TOOL_SANITIZE:-1}" != 0 ]]; then
  bash scripts/sanitize.sh || status=1
else
  printf '[test] sanitizer step skipped (GRASP_TOOL_SANITIZE=0)\n' >&2
fi
.venv/bin/python -m pytest "$@" || status=1
exit $status
