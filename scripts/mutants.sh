#!/usr/bin/env bash
# Mutation testing of the core (issue 22 item 3; docs/reliability.md "Mutation testing"):
# cargo-mutants over the physics, reward, metrics, weights, compensation, observer, recovery and
# autopilot, each group with the tests that hold it, and the missed fraction over all of them.
#
#   scripts/mutants.sh [--group NAME]... [--file FILE]... [-j N] [--timeout S] [--out DIR]
#                      [--list] [--no-baseline] [--shard K/N] [--sample N [--offset K]]
#
# Groups (default: all), each run as its own cargo-mutants run:
#   physics    sitl/src/dynamics.rs sitl/src/reward.rs sitl/src/metrics.rs
#              tested by the ccdrl-sitl package (its unit tests and sitl/tests/*)
#   observer   sitl/src/compensate.rs sitl/src/state_filter.rs sitl/src/recovery.rs
#              tested by the ccdrl-sitl package (its unit tests and sitl/tests/*: cargo takes
#              one --test list for every package, so the root's tests/compensation.rs cannot
#              join them)
#   weights    src/weights/*.rs
#              tested by the root crate's unit tests and tests/weights_*.rs
#   autopilot  src/autopilot/*.rs
#              tested by the root crate's unit tests, tests/faults_controller.rs,
#              tests/state_age.rs, tests/controller_reuse.rs, tests/scheduler_plans.rs and
#              tests/scheduler_laws.rs
# --file FILE runs the named file(s) only, with the tests of the group that holds them (e.g.
# `--file sitl/src/reward.rs -j 1` to try the script on one small file). --shard K/N runs the
# K-th of N slices of each group's mutants (cargo-mutants' own sharding), to split a long run.
# --sample N runs every N-th mutant of each group (`--shard 0/N --sharding round-robin`: a
# systematic sample spread over every file and function, for a missed-fraction estimate when
# the whole run does not fit; docs/reliability.md gives the one it reported). --offset K
# (0 <= K < N, default 0) draws the K-th such sample instead (`--shard K/N`): a fresh sample,
# disjoint from the others, to measure tests written after an earlier sample without the bias
# of tests written for the mutants it drew.
#
# Builds use Cargo.toml's `mutants` profile (release at opt-level 1, incremental, no debuginfo;
# dependencies optimised), in target/mutants.
# With -j 1 (the default) the mutants are applied in place (`--in-place`: the build in
# target/ is reused, no copy of the tree is built from scratch), so do not edit the tree while
# it runs; cargo-mutants puts each file back after its mutant. With -j N > 1 each job builds in
# a copy of the tree (cargo-mutants does not run in place with several jobs). Results: OUT/<group>/mutants.out/ (outcomes.json,
# caught.txt, missed.txt, timeout.txt, unviable.txt) and OUT/summary.txt, whose last line is
# the missed fraction: missed / (caught + missed + timeout), unviable mutants (that do not
# build) left out. The goal is under 10 %; every missed mutant is killed by a new test or
# justified in docs/reliability.md.
#
# Needs cargo-mutants (`CARGO_BUILD_JOBS=1 cargo install cargo-mutants --locked`).
set -euo pipefail
cd "$(dirname "$0")/.."

groups=()
files=()
jobs=1
timeout=""
out="out/mutants"
list=false
baseline=()
shard=()
sample=""
offset=0
while [ $# -gt 0 ]; do
  case "$1" in
    --group) groups+=("$2"); shift 2 ;;
    --file) files+=("$2"); shift 2 ;;
    -j|--jobs) jobs="$2"; shift 2 ;;
    --timeout) timeout="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --list) list=true; shift ;;
    --no-baseline) baseline=(--baseline skip); shift ;;
    --shard) shard=(--shard "$2"); shift 2 ;;
    --sample) sample="$2"; shift 2 ;;
    --offset) offset="$2"; shift 2 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "mutants.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ -n "$sample" ]; then
  [ "$offset" -ge 0 ] && [ "$offset" -lt "$sample" ] || { echo "mutants.sh: --offset $offset is not in 0..$sample" >&2; exit 2; }
  shard=(--shard "$offset/$sample" --sharding round-robin)
elif [ "$offset" != 0 ]; then
  echo "mutants.sh: --offset needs --sample" >&2; exit 2
fi
cargo mutants --version >/dev/null 2>&1 || {
  echo "mutants.sh: cargo-mutants missing; CARGO_BUILD_JOBS=1 cargo install cargo-mutants --locked" >&2
  exit 2
}

# The files of each group, and the cargo-mutants arguments that choose its tests.
group_files() {
  case "$1" in
    physics) echo sitl/src/dynamics.rs sitl/src/reward.rs sitl/src/metrics.rs ;;
    observer) echo sitl/src/compensate.rs sitl/src/state_filter.rs sitl/src/recovery.rs ;;
    weights) ls src/weights/*.rs ;;
    autopilot) ls src/autopilot/*.rs ;;
    *) echo "mutants.sh: unknown group $1" >&2; exit 2 ;;
  esac
}
group_tests() {
  case "$1" in
    physics) echo "--test-package ccdrl-sitl" ;;
    observer) echo "--test-package ccdrl-sitl" ;;
    weights) echo "--test-package ccdrl -- --lib --test weights_properties --test weights_continuity --test weights_global_optimality --test weights_cli" ;;
    autopilot) echo "--test-package ccdrl -- --lib --test faults_controller --test state_age --test controller_reuse --test scheduler_plans --test scheduler_laws" ;;
  esac
}
group_of() {
  for g in physics observer weights autopilot; do
    for f in $(group_files "$g"); do
      [ "$f" = "$1" ] && { echo "$g"; return; }
    done
  done
  echo "mutants.sh: $1 is in no group" >&2
  exit 2
}

# What to run: (group, files) pairs.
declare -A run
if [ ${#files[@]} -gt 0 ]; then
  for f in "${files[@]}"; do
    g=$(group_of "$f")
    run[$g]="${run[$g]:-} $f"
  done
else
  [ ${#groups[@]} -gt 0 ] || groups=(physics observer weights autopilot)
  for g in "${groups[@]}"; do
    run[$g]=$(group_files "$g" | tr '\n' ' ')
  done
fi

mkdir -p "$out"
summary="$out/summary.txt"
: > "$summary"
tot_caught=0; tot_missed=0; tot_timeout=0; tot_unviable=0
for g in "${!run[@]}"; do
  # In place for one job (cargo-mutants refuses --in-place with --jobs); with more, each job
  # builds in its own copy of the tree (a full build each the first time).
  if [ "$jobs" -le 1 ]; then
    args=(mutants --workspace --in-place --profile mutants --no-shuffle --output "$out/$g")
  else
    args=(mutants --workspace --profile mutants --no-shuffle -j "$jobs" --output "$out/$g")
  fi
  for f in ${run[$g]}; do args+=(--file "$f"); done
  [ -n "$timeout" ] && args+=(--timeout "$timeout")
  args+=("${baseline[@]}" "${shard[@]}")
  read -r -a tests <<< "$(group_tests "$g")"
  if $list; then
    echo "== $g: cargo ${args[*]} --list"
    cargo "${args[@]}" --list
    continue
  fi
  echo "== $g: cargo ${args[*]} ${tests[*]}" | tee -a "$summary"
  set +e
  cargo "${args[@]}" "${tests[@]}"
  rc=$?
  set -e
  d="$out/$g/mutants.out"
  count() { if [ -f "$d/$1.txt" ]; then grep -c . "$d/$1.txt" || true; else echo 0; fi; }
  c=$(count caught); m=$(count missed); t=$(count timeout); u=$(count unviable)
  echo "$g: exit $rc; caught $c, missed $m, timeout $t, unviable $u" | tee -a "$summary"
  [ "$m" -gt 0 ] && sed 's/^/  missed: /' "$d/missed.txt" | tee -a "$summary"
  tot_caught=$((tot_caught + c)); tot_missed=$((tot_missed + m))
  tot_timeout=$((tot_timeout + t)); tot_unviable=$((tot_unviable + u))
done
$list && exit 0
viable=$((tot_caught + tot_missed + tot_timeout))
if [ "$viable" -gt 0 ]; then
  pct=$(awk -v m="$tot_missed" -v v="$viable" 'BEGIN { printf "%.1f", 100 * m / v }')
else
  pct="n/a"
fi
echo "missed $tot_missed of $viable viable mutants ($pct %); caught $tot_caught, timeout $tot_timeout, unviable $tot_unviable" | tee -a "$summary"
