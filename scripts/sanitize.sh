#!/usr/bin/env bash
# The C++ tests under sanitizers (docs/reliability.md, "Sanitizers and allocations"), run by
# scripts/test.sh after scripts/setup.sh --tests:
#   asan  every C++ test (but the CGAL comparison and the package tests) under
#         AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer, in build/asan;
#   tsan  the multithreaded tests (parallel search, batch evaluation, assist sessions, hull
#         and contact regions per thread) under ThreadSanitizer, in build/tsan.
# Both are clang builds of just the library and the tests (-O1 -g, assertions and Eigen's
# index checks on) with LLVM's OpenMP runtime, whose Archer tool (libarcher, loaded by libomp
# when the program is built with TSan) tells TSan about OpenMP's synchronisation: GCC's
# libgomp is not instrumented and gives false races. No suppressions. Any finding stops its
# test (halt_on_error=1) and fails this script.
# Usage: bash scripts/sanitize.sh [asan] [tsan]   (default: both)
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
export PATH="$root/.venv/bin:$PATH"
log() { printf '[sanitize] %s\n' "$*" >&2; }

kinds=("$@")
((${#kinds[@]})) || kinds=(asan tsan)

cxx=$(command -v clang++) || { log "clang++ not found (scripts/setup.sh --tests installs clang)"; exit 1; }
# Archer, LLVM OpenMP's TSan tool: Debian's clang++ is a link to /usr/lib/llvm-N/bin/clang++ and
# its libomp-N-dev puts libarcher.so in /usr/lib/llvm-N/lib (Debian 12: N = 14, 13: N = 19).
# Beside clang first; else in the files of any installed libomp-*-dev of clang's major version
# (a layout that moved it); else none, and the TSan step fails with that reason (without
# Archer, TSan reports false races in every OpenMP loop).
find_archer() {
  local dir major f
  dir=$(dirname "$(readlink -f "$cxx")")/../lib
  [[ -f $dir/libarcher.so ]] && { readlink -f "$dir/libarcher.so"; return; }
  major=$("$cxx" -dumpversion 2>/dev/null | cut -d. -f1)
  for f in /usr/lib/llvm-"$major"/lib/libarcher.so \
           $(dpkg-query -L "libomp-$major-dev" 2>/dev/null | grep '/libarcher\.so$'); do
    [[ -f $f ]] && { readlink -f "$f"; return; }
  done
  return 1
}
archer=$(find_archer) || archer=""

# The tests that run threads (gtest filters; the rest of each binary is single-threaded, and
# contact regions are sequential beside the search they start from).
tsan_tests=(
  "test_search:SearchDefault.SameResultForOneAndTwoThreads:Search.*:SearchProblem.*"
  "test_quality:Batch.*"
  "test_assist_threads:*"
  "test_hull:Hull.OneWorkspacePerThread"
)

configure() {  # build dir, sanitizer flags
  cmake -S . -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER="$cxx" \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g -fno-omit-frame-pointer $2" \
    -DCMAKE_EXE_LINKER_FLAGS="$2" -DCMAKE_SHARED_LINKER_FLAGS="$2" \
    -DGRASP_TOOL_BUILD_TESTS=ON -DGRASP_TOOL_TEST_CGAL=OFF -DGRASP_TOOL_BUILD_BENCH=OFF \
    -DGRASP_TOOL_BUILD_PYTHON=OFF >/dev/null
}

status=0
for kind in "${kinds[@]}"; do
  start=$SECONDS
  case $kind in
    asan)
      log "AddressSanitizer + UndefinedBehaviorSanitizer: building build/asan"
      configure build/asan "-fsanitize=address,undefined -fno-sanitize-recover=all" || { status=1; continue; }
      cmake --build build/asan || { status=1; continue; }
      ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1" \
      UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
        ctest --test-dir build/asan -E '^package_' --output-on-failure -j2 --timeout 900 || status=1
      ;;
    tsan)
      if [[ -z $archer ]]; then
        log "FAILED: no libarcher.so for $(readlink -f "$cxx") (looked beside it, in /usr/lib/llvm-N/lib and in libomp-N-dev's files; scripts/setup.sh --tests installs libomp-dev)"
        status=1
        continue
      fi
      log "ThreadSanitizer (OpenMP through $archer): building build/tsan"
      configure build/tsan "-fsanitize=thread" || { status=1; continue; }
      targets=()
      for t in "${tsan_tests[@]}"; do targets+=("${t%%:*}"); done
      cmake --build build/tsan --target "${targets[@]}" || { status=1; continue; }
      for t in "${tsan_tests[@]}"; do
        exe=build/tsan/tests/cpp/${t%%:*}
        log "$exe --gtest_filter=${t#*:}"
        # verbose=1: Archer says it is active; without it OpenMP's runtime would give false races.
        out=$(cd build/tsan/tests/cpp && OMP_TOOL_LIBRARIES="$archer" ARCHER_OPTIONS="verbose=1" \
          TSAN_OPTIONS="halt_on_error=1 exitcode=66 ignore_noninstrumented_modules=1 second_deadlock_stack=1" \
          "$root/$exe" --gtest_filter="${t#*:}" 2>&1)
        rc=$?
        if ((rc)) || ! grep -q "Archer detected OpenMP application with TSan" <<<"$out"; then
          printf '%s\n' "$out" >&2
          log "FAILED: $exe (exit code $rc; Archer's start-up lines: $(grep -c 'Archer detected' <<<"$out"))"
          status=1
        else
          grep -E '^\[  (PASSED|SKIPPED) ' <<<"$out" | sed "s|^|[sanitize] ${t%%:*}: |" >&2
        fi
      done
      ;;
    *) log "unknown sanitizer '$kind' (expected asan or tsan)"; exit 2 ;;
  esac
  log "$kind done in $((SECONDS - start)) s"
done
exit $status
