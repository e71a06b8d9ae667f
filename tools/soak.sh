#!/usr/bin/env bash
# Soak: cr10-teleop against cr10-sim (real processes, loopback TCP) with a seeded random fault
# schedule, for a bounded time in real time; then every tick of the run log is checked
# (cr10-soak check). docs/soak.md.
#
#   tools/soak.sh [--duration S] [--seed N] [--rate PER_MIN] [--port P] [--bin DIR] [--out DIR]
#
# Exit: 0 no violation, 1 violations or a process failed, 2 bad arguments.
set -euo pipefail

duration=120
seed=1
rate=6
port=39510
bin="$(cd "$(dirname "$0")/.." && pwd)/build/bin"
out=""
src="$(cd "$(dirname "$0")/.." && pwd)"
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --port) port="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -n "$out" ] || out="$(mktemp -d -t cr10-soak.XXXXXX)"
mkdir -p "$out"
for b in cr10-teleop cr10-sim cr10-soak; do
  [ -x "$bin/$b" ] || { echo "soak.sh: $bin/$b not built" >&2; exit 2; }
done

cat > "$out/soak.yaml" <<YAML
model_file: $src/config/cr10_model.yaml
link:
  dobot:
    dashboard_port: $port
    motion_port: $((port + 1))
    feedback_port: $((port + 2))
YAML
"$bin/cr10-soak" session --duration "$((duration + 5))" --seed "$seed" -o "$out/session.csv"

sim_pid=""
teleop_pid=""
cleanup() {
  [ -n "$teleop_pid" ] && kill "$teleop_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null || true
}
trap cleanup EXIT

"$bin/cr10-sim" --dashboard-port "$port" --motion-port "$((port + 1))" \
  --feedback-port "$((port + 2))" --q0 0,4.5,-117.64,23.14,90,0 --seed "$seed" \
  --chaos "$seed" --chaos-rate "$rate" --chaos-start 5 >"$out/sim.out" 2>"$out/sim.err" &
sim_pid=$!
for _ in $(seq 100); do
  (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null && break
  sleep 0.05
done

"$bin/cr10-teleop" --config "$out/soak.yaml" --link tcp:127.0.0.1 --allow-no-rt \
  --joystick "session:$out/session.csv" --duration "$duration" --seed "$seed" \
  --log "$out/log.csv" >"$out/teleop.out" 2>"$out/teleop.err" &
teleop_pid=$!

rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
# RSS after a warm-up (the first re-arms, reconnects and log buffers are behind it), and again
# shortly before the run ends.
warm=$((duration / 6)); [ "$warm" -gt 60 ] && warm=60; [ "$warm" -lt 10 ] && warm=10
sleep "$warm"
rss_start=$(rss_kb "$teleop_pid")
sleep "$((duration - warm - 2))"
rss_end=$(rss_kb "$teleop_pid")
status=0
wait "$teleop_pid" || status=$?
teleop_pid=""
kill "$sim_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true
sim_pid=""

echo "soak: seed $seed, $duration s, $rate faults/min, files in $out (cr10-teleop exit $status)"
check=0
"$bin/cr10-soak" check --log "$out/log.csv" --summary "$out/teleop.out" \
  --config "$out/soak.yaml" --chaos-log "$out/sim.err" \
  --rss-start-kb "$rss_start" --rss-end-kb "$rss_end" || check=$?
# Exit 3 is a run that ended in FAULT (the last injected fault had no re-arm after it): fine.
if [ "$status" -ne 0 ] && [ "$status" -ne 3 ]; then
  echo "soak: cr10-teleop failed (exit $status):" >&2
  tail -5 "$out/teleop.err" >&2
  exit 1
fi
[ "$check" -eq 0 ] || exit 1
