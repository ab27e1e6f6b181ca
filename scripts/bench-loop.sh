#!/usr/bin/env bash
# Wake-up latency of the control loop against cyclictest on the same machine, back to back:
#   scripts/bench-loop.sh [SECONDS] [BUILD_DIR]
# Prints cyclictest's and telerobot-bench-loop's p99 wake-up latency and their ratio
# (the target is a ratio of at most 1.5). Needs root for SCHED_FIFO (Debian rt-tests).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
build=${2:-build}
hist=$(mktemp)
trap 'rm -f "$hist"' EXIT
cyclictest -m -p 80 -i 1000 -D "${seconds}s" -q -h 4000 > "$hist" 2>/dev/null
# Histogram lines: "<us> <count>"; p99 is the first bin where the running count reaches 99 %.
read -r cyc_p50 cyc_p99 cyc_max < <(awk '/^[0-9]/ { n[$1 + 0] = $2; total += $2 } /# Max Latencies/ { max = $4 }
  END { run = 0; p50 = -1; p99 = -1
        for (us = 0; us <= 4000; us++) { run += n[us]; if (p50 < 0 && run >= 0.5 * total) p50 = us; if (p99 < 0 && run >= 0.99 * total) p99 = us }
        print p50, p99, max + 0 }' "$hist")
bench=$("$build/bin/telerobot-bench-loop" --seconds "$seconds")
loop_p99=$(printf '%s' "$bench" | tr -d ' \n' | sed 's/.*"wake_latency_us":{[^}]*"p99":\([0-9.e+-]*\).*/\1/')
echo "cyclictest: {\"p50\": $cyc_p50, \"p99\": $cyc_p99, \"max\": $cyc_max}"
echo "telerobot-bench-loop: $(printf '%s' "$bench" | tr -d '\n' | tr -s ' ')"
awk -v a="$loop_p99" -v b="$cyc_p99" 'BEGIN { printf "p99 ratio (loop / cyclictest): %.2f\n", (b > 0 ? a / b : 0) }'
