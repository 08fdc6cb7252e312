#!/usr/bin/env bash
# Sets everything up, then runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The main job: the browser dashboard on http://127.0.0.1:8080 (robot hovering beside the blade, sample cloud shown).
exec .venv/bin/aersom-twin serve "$@"
