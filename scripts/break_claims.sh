#!/usr/bin/env bash
# Breaks the code where the README makes a claim, one break at a time, and runs the tests that
# should catch it; each break must make at least one test fail (docs/reliability.md, "Tests that
# hold the claims"). Works in a temporary git worktree, so the checkout is never touched.
#   scripts/break_claims.sh            # all breaks; a summary line per break
set -uo pipefail
cd "$(dirname "$0")/.."
WT=$(mktemp -d /tmp/ccdrl-breaks-XXXX)
git worktree add -q --detach "$WT" HEAD || exit 2
trap 'git worktree remove --force "$WT"' EXIT
[ -d target ] && cp -a target "$WT/target"   # reuse the compiled dependencies
cd "$WT"
status=0
run() { # name file sed-expression test-args...
  local name=$1 file=$2 expr=$3; shift 3
  sed -i "$expr" "$file"
  if git diff --quiet "$file"; then echo "$name: the break did not apply to $file"; status=2; return; fi
  cargo test --release --workspace --locked --no-fail-fast "$@" > "/tmp/ccdrl-break-$name.log" 2>&1
  local rc=$? failed
  failed=$(grep -E '^test .* FAILED$' "/tmp/ccdrl-break-$name.log" | sed 's/^test //; s/ \.\.\. FAILED$//' | tr '\n' ' ')
  if [ $rc -eq 0 ]; then echo "$name: NOT CAUGHT (every test passed)"; status=1; else echo "$name: caught by $failed"; fi
  git checkout -q -- "$file"
}
run reward_crash_term sitl/src/reward.rs 's/crash_penalty: -150.0,/crash_penalty: 0.0,/' \
  --lib --test readme_check --test compensation
run compensation_prediction sitl/src/compensate.rs \
  's/let v = self.on_model(m, self.sent\[..d\].iter().rev(), m.arms, tau);/let v = self.on_model(m, self.sent[..0].iter().rev(), m.arms, tau);/' \
  --lib --test compensation --test scenario_mavlink
run recovery_attitude_law sitl/src/recovery.rs \
  's|(2.0 / t \* (1.0 - z) / (1.0 + z), gn.brake \* gn.alpha_max)|(1.0 / t * (1.0 - z) / (1.0 + z), gn.brake * gn.alpha_max)|' \
  --lib --test recovery_any_attitude --test recovery_motor_lag
exit $status
