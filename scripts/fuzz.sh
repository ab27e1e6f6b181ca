#!/usr/bin/env bash
# Builds the libFuzzer targets with clang under ASan and UBSan (a build folder of its own,
# build-asan, shared with scripts/sanitize.sh) and runs each for SECONDS, printing libFuzzer's
# own summary lines. A crash, a sanitizer report or a broken invariant fails the run and
# leaves the input in $out/crash-*: copy it into tests/fuzz/regressions/<target>/ so that the
# normal suite replays it (CTest fuzz_regressions_<target>).
#   scripts/fuzz.sh SECONDS [TARGET...]     targets: http stream motion frames paths
# Environment: TELEROBOT_FUZZ_BUILD_DIR (default build-asan), TELEROBOT_FUZZ_OUT (default
# <build>/fuzz-out), TELEROBOT_JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:?usage: scripts/fuzz.sh SECONDS [TARGET...]}
shift
targets=("$@")
((${#targets[@]})) || targets=(http stream motion frames paths)
build=${TELEROBOT_FUZZ_BUILD_DIR:-build-asan}
out=${TELEROBOT_FUZZ_OUT:-$build/fuzz-out}
jobs=${TELEROBOT_JOBS:-2}

scripts/sanitize.sh configure asan "$build"
cmake --build "$build" -j "$jobs" --target $(printf 'fuzz_%s ' "${targets[@]}")

status=0
for t in "${targets[@]}"; do
  corpus="$out/corpus/$t"   # grows across runs; the seeds stay in the repository
  mkdir -p "$corpus" "$out/artifacts/$t"
  echo "== fuzz_$t: ${seconds} s"
  # Keep the summary lines (#N DONE / stat::) and any report; the progress lines go to the log.
  if ! "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 -max_len=16384 \
      -dict=tests/fuzz/telerobot.dict -print_final_stats=1 -artifact_prefix="$out/artifacts/$t/" \
      "$corpus" "tests/fuzz/corpus/$t" "tests/fuzz/regressions/$t" >"$out/$t.log" 2>&1; then
    status=1
    echo "fuzz_$t FAILED; the input is in $out/artifacts/$t/:"
    grep -E "ERROR|==[0-9]+==|runtime error|fuzz invariant|SUMMARY|Test unit written" "$out/$t.log" | head -40
  fi
  grep -E "^#[0-9]+\s+(DONE|INITED)|^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb|new_units_added)|cov: " \
    "$out/$t.log" | grep -vE "(NEW|REDUCE|pulse)" | tail -8
done
exit $status
