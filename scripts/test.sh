#!/usr/bin/env bash
# The project's test command (README "Tests"; .ci/run calls it): installs what the tests need,
# then runs the whole workspace's tests in release mode (the flight tests simulate minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -x scripts/install-test-deps.sh ]; then scripts/install-test-deps.sh; fi
cargo test --workspace --release --locked "$@"
# The README's and docs/results.md's generated tables still match what the code produces.
scripts/readme.sh --check
