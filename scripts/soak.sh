#!/usr/bin/env bash
# The soak (issue 12; docs/reliability.md): `ccdrl-sitl --realtime` and `ccdrl serve` as a user
# runs them, a pymavlink ground station starting a mission every 25 s, sampled every 5 s
# (RSS, CPU, state-in -> actuator-out p99, rejected frames, missed ticks, flight-log size).
# Writes OUT/soak.csv, OUT/soak.png and OUT/summary.json; exits 1 on RSS growth, a missed
# mission, a p99 over the limit, a missed tick or uneven flight sizes.
#
#   scripts/soak.sh --minutes N [--out DIR] [--mission FILE] [--p99-max-us US] [--period S]
#                   [--rt PRIO] [--cpus LIST]
#
# --rt PRIO runs the SITL and the service under SCHED_FIFO priority PRIO (`chrt -f`), as a
# companion computer that also runs other work (training, logging) would deploy them; the
# ground station stays at normal priority. --cpus LIST pins the SITL and the service to those
# CPUs (`taskset -c`), as a companion computer keeps a core for its flight processes (other work
# then goes on the other CPUs). OUT/run.txt records the command line.
#
# Binaries: $CCDRL_BIN_DIR, else ${CARGO_TARGET_DIR:-target}/release (built here if missing).
# Python: $CCDRL_VENV/bin/python, else .venv-test/bin/python (scripts/install-test-deps.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

minutes=""
out="out/soak"
mission="config/missions/paper_asym.toml"
extra=()
rt=()
pin=()
args="$*"
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --mission) mission="$2"; shift 2 ;;
    --p99-max-us|--period|--sample|--warmup|--max-rss-growth-kb) extra+=("$1" "$2"); shift 2 ;;
    --rt) rt=(chrt -f "$2"); shift 2 ;;
    --cpus) pin=(taskset -c "$2"); shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -n "$minutes" ] || { echo "soak.sh: --minutes N is required" >&2; exit 2; }

bin="${CCDRL_BIN_DIR:-${CARGO_TARGET_DIR:-$root/target}/release}"
if [ ! -x "$bin/ccdrl" ] || [ ! -x "$bin/ccdrl-sitl" ]; then
  cargo build --release --workspace --bins
fi
py="${CCDRL_VENV:-$root/.venv-test}/bin/python"
[ -x "$py" ] || py=python3
"$py" -c "import pymavlink" 2>/dev/null || { echo "soak.sh: pymavlink missing; run scripts/install-test-deps.sh" >&2; exit 2; }

free_port() { "$py" -c 'import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
sitl_port=$(free_port)
gcs_port=$(free_port)

rm -rf "$out"
mkdir -p "$out"
out=$(cd "$out" && pwd)
mission_abs="$root/$mission"
[ -f "$mission_abs" ] || mission_abs="$mission"
echo "scripts/soak.sh $args" > "$out/run.txt"
cat > "$out/service.toml" <<TOML
# Written by scripts/soak.sh: config/service.toml with this run's ports and log folder.
mission = "$mission_abs"
vehicle = "$root/config/vehicle.toml"
autostart = false
[controller]
kind = "ccdrl"
policies = "$root/config/policies"
[sim]
address = "127.0.0.1:$sitl_port"
bind = "127.0.0.1:0"
lockstep = true
[gcs]
address = "127.0.0.1:$gcs_port"
bind = "127.0.0.1:0"
mode = "client"
[log]
dir = "flights"
TOML

"${pin[@]}" "${rt[@]}" "$bin/ccdrl-sitl" --realtime --mission "$mission_abs" --bind "127.0.0.1:$sitl_port" > "$out/sitl.out" 2> "$out/sitl.err" &
sitl_pid=$!
"${pin[@]}" "${rt[@]}" "$bin/ccdrl" serve --config "$out/service.toml" > "$out/serve.out" 2> "$out/serve.err" &
svc_pid=$!
cleanup() {
  kill -TERM "$svc_pid" 2>/dev/null || true
  wait "$svc_pid" 2>/dev/null || true
  kill -TERM "$sitl_pid" 2>/dev/null || true
  wait "$sitl_pid" 2>/dev/null || true
}
trap cleanup EXIT
sleep 1
kill -0 "$sitl_pid" && kill -0 "$svc_pid" || { echo "soak.sh: a process did not start" >&2; cat "$out"/*.err >&2; exit 1; }

set +e
"$py" "$root/scripts/soak.py" --port "$gcs_port" --svc-pid "$svc_pid" --sitl-pid "$sitl_pid" \
  --flights "$out/flights" --out "$out" --minutes "$minutes" "${extra[@]}" | tee "$out/samples.jsonl"
rc=${PIPESTATUS[0]}
set -e
cleanup
trap - EXIT
"$bin/ccdrl" logs list --dir "$out/flights" > "$out/logs_list.txt" 2>&1 || true
echo "soak.sh: $out/soak.csv, $out/soak.png, $out/summary.json (exit $rc)"
exit "$rc"
