#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh --tests), then runs every test: ctest and pytest.
# Exits non-zero if either fails.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash scripts/setup.sh --tests || exit 1
status=0
.venv/bin/ctest --test-dir build/cpp --output-on-failure -j2 || status=1
.venv/bin/python -m pytest "$@" || status=1
exit $status
