#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh), then runs the main job on a built-in example:
# `grasp-tool optimize` on the built-in screwdriver, writing result.json, PNG/GLB visuals,
# viewer.html and report.html into build/demo-output (replaced on each run: --force).
# Extra arguments go to `grasp-tool optimize` (e.g. --grasp both --mu 0.3,0.5).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash scripts/setup.sh
exec .venv/bin/grasp-tool optimize --object screwdriver --out build/demo-output --force "$@"
