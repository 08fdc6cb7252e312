#!/usr/bin/env bash
# Installs everything aersom-twin needs on a Debian machine: the Debian libraries open3d and
# MuJoCo load, a virtual environment at .venv and the package (editable). Idempotent: a second
# run checks and returns in about a second. `--test` also installs the browser-test tools.
set -euo pipefail
cd "$(dirname "$0")/.."

want_test=0
[ "${1:-}" = "--test" ] && want_test=1

debs=(libusb-1.0-0 libgl1 libegl1 libx11-6 libudev1 libgomp1)
[ "$want_test" = 1 ] && debs+=(chromium)
missing=()
for d in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$d" 2>/dev/null | grep -q "install ok installed" || missing+=("$d")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -c 'import sys; assert sys.version_info >= (3, 11), "aersom-twin needs Python >= 3.11"'
  echo "setup: creating .venv" >&2
  "$PY" -m venv .venv
fi

extras=""; [ "$want_test" = 1 ] && extras="[test]"
stamp=".venv/.aersom-installed${extras}"
digest=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
  echo "setup: installing aersom-twin${extras} into .venv" >&2
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip >&2 2>/dev/null || true
  .venv/bin/python -m pip install -q --disable-pip-version-check -e ".${extras}" >&2
  # compile the twin's plant and flight-control kernels once (numba caches them next to the sources)
  echo "setup: compiling the twin's plant and controller kernels" >&2
  .venv/bin/python -c "from aersom_twin.control.flight import FlightController
from aersom_twin.sim import TwinConfig, build_twin
build_twin(TwinConfig(), flight=FlightController()).step(0.01)" >&2
  echo "$digest" > "$stamp"
fi
