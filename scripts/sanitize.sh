#!/usr/bin/env bash
# Sanitizer builds as tests (issue 7), each in a build folder of its own, with clang 14:
#   scripts/sanitize.sh asan   ASan+UBSan: every integration suite against an instrumented
#                              telerobotd (and the fuzz targets, which scripts/fuzz.sh runs)
#   scripts/sanitize.sh tsan   TSan: the suites of the controller and the stream (threads meet
#                              there) against an instrumented telerobotd, and the unit tests
#                              that run threads of their own
#   scripts/sanitize.sh all    both
#   scripts/sanitize.sh configure asan|tsan DIR   configure only (scripts/fuzz.sh uses it)
# The integration suites use telerobotctl from the normal build (build/, or
# TELEROBOT_BUILD_DIR): it is a client, and the server is what the sanitizers watch.
# Any sanitizer report ends the instrumented process with an error, which fails the suite.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
jobs=${TELEROBOT_JOBS:-2}
normal=${TELEROBOT_BUILD_DIR:-build}

log() { printf '\033[1m[sanitize]\033[0m %s\n' "$*" >&2; }

configure() {  # kind dir
  local kind=$1 dir=$2 flags
  case "$kind" in
    asan) flags=(-DTELEROBOT_SANITIZE=address,undefined -DTELEROBOT_BUILD_FUZZERS=ON) ;;
    tsan) flags=(-DTELEROBOT_SANITIZE=thread) ;;
    *) echo "unknown sanitizer build: $kind" >&2; exit 2 ;;
  esac
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    "${flags[@]}" >/dev/null
}

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:history_size=4}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/sanitizers/lsan.supp}

# Each suite is bounded (10 min): a hung suite fails, it never holds CI past its limit.
integration() {  # dir suites...
  local dir=$1; shift
  [ -x "$normal/bin/telerobotctl" ] || { echo "build $normal first (scripts/setup.sh build)" >&2; exit 2; }
  local failed=0
  for suite in "$@"; do
    log "integration $suite against $dir/bin/telerobotd"
    rm -f "$dir/server-$suite.log"
    local ubsan=$UBSAN_OPTIONS  # estop_reach runs telerobotd out of descriptors: see the file
    [ "$suite" = estop_reach ] && ubsan="$ubsan:suppressions=$root/tests/sanitizers/ubsan-fd-exhaustion.supp"
    local stall="$root/$normal/tests/telerobot-test-stall-file"  # disk.test.mjs's hung disk
    [ -x "$stall" ] || stall=
    local deny="$root/$normal/tests/telerobot-test-deny-syscall"  # stream_writes.test.mjs
    UBSAN_OPTIONS=$ubsan TELEROBOTD="$root/$dir/bin/telerobotd" TELEROBOTCTL="$root/$normal/bin/telerobotctl" TELEROBOT_SOURCE_DIR="$root" \
      TELEROBOT_STALL_FILE="$stall" TELEROBOT_DENY_SYSCALL="$deny" \
      TELEROBOT_SERVER_LOG="$root/$dir/server-$suite.log" timeout -k 10 600 node --test "tests/integration/$suite.test.mjs" >"$dir/integration-$suite.log" 2>&1 \
      || { failed=1; log "FAILED: $suite (log: $dir/integration-$suite.log)"; tail -60 "$dir/integration-$suite.log"
        grep -E -A30 "ERROR: |runtime error|WARNING: ThreadSanitizer|SUMMARY: " "$dir/server-$suite.log" | head -80; }
    grep -E "^# (pass|fail) " "$dir/integration-$suite.log" | tr '\n' ' ' >&2; echo >&2
  done
  return $failed
}

run() {  # kind
  local kind=$1 dir=build-$1 status=0
  log "$kind: configuring and building in $dir"
  configure "$kind" "$dir"
  # What each build is for (the normal build runs every unit test already):
  #   asan: telerobotd for the integration suites, and the fuzz targets (scripts/fuzz.sh);
  #   tsan: telerobotd for the suites where the controller's, the stream's and the network's
  #         threads meet, and the unit tests with threads of their own.
  local targets=(telerobotd) units=()
  if [ "$kind" = asan ]; then
    targets+=(fuzz_http fuzz_stream fuzz_motion fuzz_frames fuzz_paths)
  else
    units=(test_fifo test_supervision test_motion_start test_control_loop test_record test_motion_history test_disk_pool)
    targets+=("${units[@]}")
  fi
  cmake --build "$dir" -j "$jobs" --target "${targets[@]}"
  if ((${#units[@]})); then
    log "$kind: unit tests ${units[*]}"
    for u in "${units[@]}"; do
      "$dir/tests/$u" --gtest_brief=1 || { status=1; log "FAILED: $u"; }
    done
  fi
  if [ "$kind" = asan ]; then
    integration "$dir" routes bad_input motion stream stream_writes records limits hostile estop_reach authz bounded network \
      operator_motion disk || status=1
  else
    integration "$dir" stream stream_writes estop_reach authz disk || status=1
  fi
  return $status
}

case "${1:-all}" in
  configure) configure "${2:?asan or tsan}" "${3:?build dir}" ;;
  asan | tsan) run "$1" ;;
  all) s=0; run asan || s=1; run tsan || s=1; exit $s ;;
  *) echo "usage: scripts/sanitize.sh asan|tsan|all | configure asan|tsan DIR" >&2; exit 2 ;;
esac
