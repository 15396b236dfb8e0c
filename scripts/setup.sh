#!/usr/bin/env bash
# Sets up grasp-tool on a fresh Debian 12/13 machine, idempotently and incrementally:
# Debian packages (only the missing ones), a virtual environment in .venv, the Python
# package (scikit-build-core, persistent build folder) and, with --tests, the C++ tests.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

with_tests=0
[[ "${1:-}" == "--tests" ]] && with_tests=1

log() { printf '[setup] %s\n' "$*" >&2; }

# 1. Debian packages. Libraries the C++ core links against, and for the tests and
#    benchmarks the references (CGAL with GMP/MPFR, libqhull_r) and GoogleTest.
apt_packages=(g++ make libeigen3-dev libassimp-dev)
# Headless rendering of the target-grasp PNGs: VTK's EGL window with Mesa (no display needed).
apt_packages+=(libegl1 libegl-mesa0 libgl1-mesa-dri)
if ((with_tests)); then
  apt_packages+=(libcgal-dev libgmp-dev libmpfr-dev libqhull-dev libgtest-dev)
  # The sanitizer builds (scripts/sanitize.sh): clang with its sanitizer runtimes and
  # llvm-symbolizer (readable reports), LLVM's OpenMP runtime with its Archer tool for
  # ThreadSanitizer. Unversioned names: clang 14 on Debian 12, 19 on Debian 13.
  apt_packages+=(clang libclang-rt-dev llvm libomp-dev)
  # A real browser for the web-page tests (headless, software WebGL; the live view's test
  # drives it through chromium-driver, the offline viewer's uses its --screenshot).
  apt_packages+=(chromium chromium-driver)
  # libFuzzer for fuzz/run.sh (the hull fuzzer): Debian's default clang and its runtimes.
  apt_packages+=(clang libclang-rt-dev)
fi
python_bin=${PYTHON:-python3}
if ! "$python_bin" -c 'import venv, ensurepip' >/dev/null 2>&1; then
  apt_packages+=(python3-venv python3-dev)
fi
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""
  [[ $(id -u) -ne 0 ]] && sudo=sudo
  log "installing Debian packages: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# 2. Virtual environment with the Python requirements (re-installed only when the list changes).
if [[ ! -x .venv/bin/python ]]; then
  log "creating .venv"
  "$python_bin" -m venv .venv
fi
req_hash=$(sha256sum requirements-dev.txt | cut -d' ' -f1)
if [[ "$(cat .venv/.requirements-hash 2>/dev/null)" != "$req_hash" ]]; then
  log "installing Python requirements"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -r requirements-dev.txt
  echo "$req_hash" > .venv/.requirements-hash
fi
export PATH="$root/.venv/bin:$PATH"

# 3. The Python package (the persistent build folder in pyproject.toml keeps this incremental).
log "building the Python package"
.venv/bin/python -m pip install -q --no-build-isolation --no-deps .

# 4. The C++ library, tests and benchmarks, built with the same cmake and ninja.
if ((with_tests)); then
  log "building the C++ tests"
  cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DGRASP_TOOL_BUILD_TESTS=ON -DGRASP_TOOL_BUILD_BENCH=ON >/dev/null
  cmake --build build/cpp
fi
