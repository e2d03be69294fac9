#!/usr/bin/env bash
# Installs the Python test dependencies (pymavlink for the ground-station client, safetensors
# and numpy for the policy-file check) into a project venv at .venv-test
# (override with CCDRL_VENV). CI calls this before `cargo test`; tests/mav_pymavlink.rs uses
# $CCDRL_VENV/bin/python if it exists, else `python3`.
set -euo pipefail
VENV="${CCDRL_VENV:-$(cd "$(dirname "$0")/.." && pwd)/.venv-test}"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "pymavlink>=2.4.40" safetensors numpy
"$VENV/bin/python" -c "import pymavlink, safetensors, numpy, sys; print('pymavlink', pymavlink.__version__, 'safetensors', safetensors.__version__, 'numpy', numpy.__version__, 'in', sys.prefix)"
