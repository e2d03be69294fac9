#!/usr/bin/env bash
# Installs the Python test dependencies into a project venv at .venv-test (override with
# CCDRL_VENV): pymavlink (the ground-station clients of tests/mav_pymavlink.rs and
# tests/gcs_*.rs), the real ground stations MAVProxy (tests/gcs_mavproxy.rs) and MAVSDK
# (`mavsdk`, the native binding with the asyncio API; tests/gcs_mavsdk.rs), safetensors and numpy
# for the policy-file check. CI calls this before `cargo test`; the tests use
# $CCDRL_VENV/bin/python if it exists, else `python3`, and fail (not skip) without a client.
set -euo pipefail
VENV="${CCDRL_VENV:-$(cd "$(dirname "$0")/.." && pwd)/.venv-test}"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
  "pymavlink>=2.4.40" "MAVProxy>=1.8.70" "mavsdk>=4.0" safetensors numpy
"$VENV/bin/python" -c "import pymavlink, safetensors, numpy, sys; print('pymavlink', pymavlink.__version__, 'safetensors', safetensors.__version__, 'numpy', numpy.__version__, 'in', sys.prefix)"
# From outside the package folder (its types.py would shadow the standard module).
(cd / && "$VENV/bin/python" -c "import mavsdk, MAVProxy; print('mavsdk', mavsdk.__version__, 'MAVProxy ok')")
test -x "$VENV/bin/mavproxy.py"
