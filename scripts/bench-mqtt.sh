#!/usr/bin/env bash
# Scale figure of issue 10: one telerobotd publishing to one mosquitto on this machine at the
# default rate (50 telemetry messages/s), N MQTT subscribers of it (build/bin/telerobot-mqtt-load)
# for SECONDS; then N WebSocket observers of telerobotd directly (scripts/bench-mqtt-ws.mjs) for
# as long. Prints one JSON object: messages received and lost, and the CPU (% of one core, user +
# system, over the counting window) of telerobotd, mosquitto and the load client.
#   scripts/bench-mqtt.sh N SECONDS          (TELEROBOT_BUILD_DIR, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:?usage: scripts/bench-mqtt.sh N SECONDS}
seconds=${2:-20}
build=${TELEROBOT_BUILD_DIR:-build}
telerobotd=${TELEROBOTD:-$build/bin/telerobotd}
load=${TELEROBOT_MQTT_LOAD:-$build/bin/telerobot-mqtt-load}
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; [ -n "${TELEROBOT_BENCH_KEEP:-}" ] || rm -rf "$tmp"; }
trap cleanup EXIT
[ -n "${TELEROBOT_BENCH_KEEP:-}" ] && echo "temp: $tmp" >&2

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
hz=$(getconf CLK_TCK)
cpu_pct() { echo "$1 $2 $hz $3" | awk '{printf "%.1f", ($2 - $1) * 100 / $3 / $4}'; }

port=$(free_port)
{
  echo "listener $port 127.0.0.1"
  echo "allow_anonymous true"
  echo "persistence false"
  echo "max_connections -1"
  [ "$(id -u)" = 0 ] && echo "user root"
} > "$tmp/mosquitto.conf"
mosquitto -c "$tmp/mosquitto.conf" 2> "$tmp/mosquitto.log" &
mosq=$!; pids+=("$mosq")

token=bench-observer-token-0123456789
cat > "$tmp/telerobot.json" <<JSON
{"paths": {"robot_config": "$(pwd)/config/robot.json", "web_root": "$(pwd)/web"},
 "limits": {"max_connections_per_address": $((n + 64)), "max_connections": $((n + 64))},
 "realtime": {"priority": 0}}
JSON
TELEROBOT_OBSERVER_TOKEN=$token "$telerobotd" --config "$tmp/telerobot.json" --port 0 --data-dir "$tmp/data" \
  --mqtt "mqtt://127.0.0.1:$port" --robot-id bench > "$tmp/telerobotd.out" 2> "$tmp/telerobotd.err" &
daemon=$!; pids+=("$daemon")
for _ in $(seq 100); do grep -q '^listening on' "$tmp/telerobotd.out" 2>/dev/null && break; sleep 0.1; done
https_port=$(sed -n 's/^listening on https:\/\/[^:]*:\([0-9]*\)$/\1/p' "$tmp/telerobotd.out")
sleep 2

# Idle: telerobotd publishing, nobody subscribed.
t0=$(ticks "$daemon"); m0=$(ticks "$mosq"); sleep 5
idle_d=$(cpu_pct "$t0" "$(ticks "$daemon")" 5); idle_m=$(cpu_pct "$m0" "$(ticks "$mosq")" 5)

# MQTT: N subscribers through the broker. The CPU window is the counting window (after 3 s of set-up).
"$load" --port "$port" --robot-id bench --subscribers "$n" --seconds "$seconds" > "$tmp/load.json" &
lp=$!
sleep 3.5
t0=$(ticks "$daemon"); m0=$(ticks "$mosq"); l0=$(ticks "$lp"); s0=$(date +%s.%N)
sleep "$(echo "$seconds - 1" | bc)"
t1=$(ticks "$daemon"); m1=$(ticks "$mosq"); l1=$(ticks "$lp"); s1=$(date +%s.%N)
wait "$lp"
span=$(echo "$s1 - $s0" | bc)
mqtt_d=$(cpu_pct "$t0" "$t1" "$span"); mqtt_m=$(cpu_pct "$m0" "$m1" "$span"); mqtt_l=$(cpu_pct "$l0" "$l1" "$span")

# WebSocket: N observers of telerobotd itself (the MQTT publisher keeps running, as above).
node scripts/bench-mqtt-ws.mjs "$https_port" "$token" "$n" "$seconds" > "$tmp/ws.json" &
wp=$!
sleep 3.5
t0=$(ticks "$daemon"); w0=$(ticks "$wp"); s0=$(date +%s.%N)
sleep "$(echo "$seconds - 1" | bc)"
t1=$(ticks "$daemon"); w1=$(ticks "$wp"); s1=$(date +%s.%N)
wait "$wp"
span=$(echo "$s1 - $s0" | bc)
ws_d=$(cpu_pct "$t0" "$t1" "$span"); ws_l=$(cpu_pct "$w0" "$w1" "$span")
drops=$(curl -sk -H "Authorization: Bearer $token" "https://127.0.0.1:$https_port/metrics" |
  awk '/^telerobot_mqtt_messages_dropped_total/ {s += $2} END {print s + 0}')

printf '{"n": %s, "seconds": %s, "cpus": %s, "idle": {"telerobotd_cpu_pct": %s, "mosquitto_cpu_pct": %s},\n' \
  "$n" "$seconds" "$(nproc)" "$idle_d" "$idle_m"
printf ' "mqtt": {"load": %s, "telerobotd_cpu_pct": %s, "mosquitto_cpu_pct": %s, "load_client_cpu_pct": %s, "telerobotd_dropped": %s},\n' \
  "$(cat "$tmp/load.json")" "$mqtt_d" "$mqtt_m" "$mqtt_l" "$drops"
printf ' "websocket": {"load": %s, "telerobotd_cpu_pct": %s, "load_client_cpu_pct": %s}}\n' \
  "$(cat "$tmp/ws.json")" "$ws_d" "$ws_l"
