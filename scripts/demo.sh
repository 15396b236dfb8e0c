#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh), then runs the main job on a built-in example.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash scripts/setup.sh
exec .venv/bin/python -m grasp_tool.demo "$@"
