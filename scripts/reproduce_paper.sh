#!/usr/bin/env bash
# Regenerates the README's Table IV analogue and the headline comparison from the shipped
# policies (config/policies/), into out/paper/ (override with OUT=...):
#   table4.md                 mode, arm lengths, nominal reward, random starts, PID (ccdrl eval)
#   <mission>.md / .json      every controller on each mission (ccdrl fly --compare)
#   <mission>/*.svg           the plots (analogues of the paper's Figs. 4 and 9-12)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-out/paper}"
mkdir -p "$OUT"
cargo build --release --locked --quiet
CCDRL=target/release/ccdrl

{
  echo "| mode | L1 L2 L3 L4 (m) | nominal reward | crashes in 20 random starts | mean random-start reward | PID reward |"
  echo "|---|---|---|---|---|---|"
  for k in $(seq -w 1 16); do
    "$CCDRL" eval --policy "config/policies/mode$k.safetensors" --json | python3 -c '
import json, sys
d = json.load(sys.stdin)
r = d["random_starts"]
print("| %d | %s | %.2f | %d | %.2f | %.2f |" % (d["mode"], " ".join("%.2f" % a for a in d["arms"]),
      d["nominal_reward"], r["crashes"], r["mean_reward"], d["pid_nominal_reward"]))'
  done
} > "$OUT/table4.md"
cat "$OUT/table4.md"

for m in paper_asym paper_sym interior_asym morph_sweep; do
  echo
  "$CCDRL" fly "config/missions/$m.toml" --compare --out "$OUT/$m" | tee "$OUT/$m.md"
  "$CCDRL" fly "config/missions/$m.toml" --compare --json --out "$OUT/$m" > "$OUT/$m.json"
done
echo
echo "tables and plots in $OUT"
