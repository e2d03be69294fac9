#!/usr/bin/env bash
# Regenerates the generated blocks of README.md and docs/results.md from the code (see
# scripts/readme.py); `--check` writes nothing and exits 1 naming each block that no longer
# matches what the code produces. CI runs the check (scripts/test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked --quiet -p ccdrl --bin ccdrl
exec python3 scripts/readme.py "$@"
