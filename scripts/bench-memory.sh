#!/usr/bin/env bash
# Memory figures of issue 9: telerobotd's memory (VmRSS, RssAnon, smaps_rollup Private_Dirty)
# with 0, 100, 200, 400 idle WebSocket observers over TLS subscribed at the default rate and at
# the full rate (bytes per connection: the slope), after they disconnect (does it come back?),
# with slow readers that stop reading (the per-client send queue must bound it), and during a
# high-level motion of known duration (bytes of record per second of motion, RSS growth,
# extrapolated to one hour). Starts its own telerobotd on 127.0.0.1 with a temp config and data
# directory (the shipped config otherwise, records.retention_bytes included), and the load in
# one Node process (tests/bench/memory-load.mjs). Prints one JSON object.
#   scripts/bench-memory.sh                       (TELEROBOT_BUILD_DIR, default build)
# Environment: TELEROBOT_BENCH_LEVELS (100,200,400), TELEROBOT_BENCH_SLOW (100 slow readers),
# TELEROBOT_BENCH_SLOW_S (20), TELEROBOT_BENCH_MOTION_VELOCITY (0.015 m/s: the paper's 0.47 m
# path in about 31 s plus the approach, twice), TELEROBOT_BENCH_PHASES (default,full,slow,motion),
# TELEROBOT_BENCH_RT_PRIORITY (80 as root, as in production: SCHED_FIFO and mlockall; 0
# otherwise), TELEROBOT_BENCH_KEEP=1 keeps the temp dir.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${TELEROBOT_BUILD_DIR:-build}
telerobotd=${TELEROBOTD:-$build/bin/telerobotd}
levels=${TELEROBOT_BENCH_LEVELS:-100,200,400}
slow=${TELEROBOT_BENCH_SLOW:-100}
slow_s=${TELEROBOT_BENCH_SLOW_S:-20}
velocity=${TELEROBOT_BENCH_MOTION_VELOCITY:-0.015}
phases=${TELEROBOT_BENCH_PHASES:-default,full,slow,motion}
rt_priority=${TELEROBOT_BENCH_RT_PRIORITY:-$([ "$(id -u)" = 0 ] && echo 80 || echo 0)}
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ -n "${TELEROBOT_BENCH_KEEP:-}" ] || rm -rf "$tmp"
}
trap cleanup EXIT
[ -n "${TELEROBOT_BENCH_KEEP:-}" ] && echo "temp: $tmp" >&2
[ -d tests/integration/node_modules/ws ] || { echo "bench-memory: run npm ci in tests/integration" >&2; exit 1; }

wait_for_line() {  # FILE PATTERN PID
  for _ in $(seq 200); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    kill -0 "$3" 2>/dev/null || { echo "bench-memory: process $3 exited: $(cat "$1" "$1.err" 2>/dev/null)" >&2; exit 1; }
    sleep 0.1
  done
  echo "bench-memory: no '$2' in $1" >&2
  exit 1
}

max_level=$(echo "$levels" | tr , '\n' | sort -n | tail -1)
conns=$(( (max_level > slow ? max_level : slow) + 64 ))
observer=bench-observer-token-0123456789
operator=bench-operator-token-0123456789
# The shipped config's values but the paths, the connection limits (one address) and the log.
cat > "$tmp/telerobot.json" <<JSON
{"paths": {"robot_config": "$(pwd)/config/robot.json", "web_root": "$(pwd)/web"},
 "limits": {"max_connections_per_address": $conns, "max_connections": $conns},
 "server": {"log_level": "warn"},
 "realtime": {"priority": $rt_priority}}
JSON
# Each phase on a fresh telerobotd, so that one phase's heap (which the allocator keeps, and
# mlockall keeps resident) does not hide the next one's growth.
run_phase() {  # PHASE → the load's JSON in $tmp/PHASE.json
  local dir=$tmp/$1
  mkdir -p "$dir"
  TELEROBOT_OBSERVER_TOKEN=$observer TELEROBOT_OPERATOR_TOKEN=$operator \
    "$telerobotd" --config "$tmp/telerobot.json" --port 0 --data-dir "$dir/data" \
    > "$dir/telerobotd.out" 2> "$dir/telerobotd.out.err" &
  local daemon=$!; pids+=("$daemon")
  wait_for_line "$dir/telerobotd.out" '^ca: ' "$daemon"
  port=$(sed -n 's/^listening on https:\/\/[^:]*:\([0-9]*\)$/\1/p' "$dir/telerobotd.out")
  ca=$(sed -n 's/^ca: //p' "$dir/telerobotd.out")
  sleep 2
  node tests/bench/memory-load.mjs --port "$port" --pid "$daemon" --ca "$ca" --observer-token "$observer" \
    --operator-token "$operator" --data-dir "$dir/data" --levels "$levels" --slow "$slow" --slow-s "$slow_s" \
    --motion-velocity "$velocity" --phases "$1" > "$tmp/$1.json"
  mlock=$(curl -s --cacert "$ca" -H "Authorization: Bearer $observer" "https://127.0.0.1:$port/metrics" |
    awk '/^telerobot_control_realtime_scheduling / {print $2}')
  kill "$daemon"
  wait "$daemon" || true
}
results=()
for phase in ${phases//,/ }; do
  run_phase "$phase"
  results+=("$phase" "$(cat "$tmp/$phase.json")")
done

# The retention bound: the server's config as read (shipped defaults unless overridden).
retention=$(node -e '
  const c = JSON.parse(require("node:fs").readFileSync(process.argv[1], "utf8"));
  console.log(JSON.stringify({ retention: c.records?.retention ?? 200, retention_bytes: c.records?.retention_bytes ?? 2147483648 }));
' config/telerobot.json)
node -e '
  const [retention, rt, cpus, mlock, ...rest] = process.argv.slice(1);
  const out = { cpus: Number(cpus), realtime_priority: Number(rt), realtime_scheduling: mlock === "1",
    records: JSON.parse(retention) };
  for (let i = 0; i < rest.length; i += 2) out[rest[i]] = JSON.parse(rest[i + 1]);
  console.log(JSON.stringify(out));
' "$retention" "$rt_priority" "$(nproc)" "$mlock" "${results[@]}"
