#!/usr/bin/env bash
# Sets everything up (with the browser-test tools), then runs the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
exec .venv/bin/python -m pytest "$@"
