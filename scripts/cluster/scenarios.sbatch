#!/usr/bin/env bash
# A scenario sweep as a Slurm job array: each array task flies one deterministic shard
# (flights with index % N == I) into $OUT/shards/flights.shard-I-of-N.jsonl; the merge step
# joins them into $OUT (flights.jsonl, table.md, summary.md, heat maps). From the repository
# root (the sweep's missions and the policies are found from there):
#
#   N=8 FILE=config/scenarios/robustness.toml
#   jid=$(sbatch --parsable --array=0-$((N-1)) scripts/cluster/scenarios.sbatch "$FILE")
#   sbatch --dependency=afterok:"$jid" scripts/cluster/scenarios.sbatch --merge "$FILE"
#
# Environment: CCDRL (the binary, default target/release/ccdrl), OUT (default
# out/scenarios/<file stem>). See scripts/cluster/README.md.
#SBATCH --job-name=ccdrl-scenarios
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail

merge=0
if [ "${1:-}" = "--merge" ]; then
    merge=1
    shift
fi
FILE=${1:?usage: scenarios.sbatch [--merge] SWEEP.toml}
CCDRL=${CCDRL:-target/release/ccdrl}
OUT=${OUT:-out/scenarios/$(basename "$FILE" .toml)}

if [ "$merge" = 1 ]; then
    exec "$CCDRL" scenarios merge "$OUT/shards" --out "$OUT"
fi
: "${SLURM_ARRAY_TASK_ID:?submit with sbatch --array=0-N-1}"
# --shard auto: I = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, N = SLURM_ARRAY_TASK_COUNT.
exec "$CCDRL" scenarios run "$FILE" --shard auto --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$OUT/shards"
