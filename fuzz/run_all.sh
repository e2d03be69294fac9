#!/usr/bin/env bash
# Fuzzes every target for SECONDS (default 600) in turn, from fuzz/seeds/<target> into
# fuzz/corpus/<target>; libFuzzer's output in fuzz/logs/<target>.log.
#   fuzz/run_all.sh [SECONDS] [TARGET ...]
set -uo pipefail
cd "$(dirname "$0")"
secs="${1:-600}"; shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(datagram state_assembler params_commands mission_fence toml_configs)
td="${CARGO_TARGET_DIR:-target}"
mkdir -p logs
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t"
  echo "== $t: $secs s ($(date -u +%H:%M:%S))"
  nice -n 19 cargo +nightly fuzz run "$t" "corpus/$t" "seeds/$t" --target-dir "$td" -O -- \
    -max_total_time="$secs" -max_len=8192 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    > "logs/$t.log" 2>&1
  echo "   exit $? ; corpus $(ls "corpus/$t" | wc -l) files; $(grep -E '^#[0-9]+.*(DONE|pulse)' "logs/$t.log" | tail -1)"
done
