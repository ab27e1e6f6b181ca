#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine (run as root):
#   scripts/setup.sh run    install what is missing, build, start telerobotd on the simulated arm
#   scripts/setup.sh test   install what is missing, build, run every test (also the
#                           sanitizer builds and the fuzz targets: scripts/sanitize.sh, fuzz.sh)
#   scripts/setup.sh build  install what is missing and build
# Packages come from Debian (scripts/deps/apt-*.txt) and npm (web/package-lock.json,
# tests/integration/package-lock.json); nothing else is downloaded.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
action=${1:-build}
shift || true
build_dir=${TELEROBOT_BUILD_DIR:-build}
jobs=${TELEROBOT_JOBS:-2}

log() { printf '\033[1m[setup]\033[0m %s\n' "$*" >&2; }

install_debian_packages() {
  local wanted=() missing=()
  mapfile -t wanted < <(cat scripts/deps/apt-*.txt | sed 's/#.*//' | tr -s ' \t' '\n' | sed '/^$/d' | sort -u)
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  # Node.js and npm may come from another packaging of the same programs; only the commands matter.
  command -v node >/dev/null || missing+=(nodejs)
  command -v npm >/dev/null || missing+=(npm)
  if ((${#missing[@]})); then
    log "installing Debian packages: ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
}

install_npm_packages() {
  local dir
  for dir in web tests/integration; do
    [ -f "$dir/package.json" ] || continue
    if [ ! -d "$dir/node_modules" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules/.package-lock.json" ]; then
      log "installing npm packages in $dir"
      if [ -f "$dir/package-lock.json" ]; then (cd "$dir" && npm ci --no-audit --no-fund); else (cd "$dir" && npm install --no-audit --no-fund); fi
    fi
  done
}

build() {
  log "building in $build_dir"
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$build_dir" -j "$jobs"
}

install_debian_packages
install_npm_packages
build

case "$action" in
  build) ;;
  run)
    log "starting telerobotd (Ctrl-C brings the arm to rest and stops it)"
    exec "$build_dir/bin/telerobotd" --config config/telerobot.json "$@"
    ;;
  test)
    # Every test: the normal build's suite (unit, fuzz regressions, integration, browser),
    # then the sanitizer builds (ASan+UBSan, TSan) and every fuzz target for a while.
    log "running every test"
    status=0
    (cd "$build_dir" && ctest --output-on-failure -j "$jobs" "$@") || status=1
    log "sanitizer builds (scripts/sanitize.sh all)"
    TELEROBOT_BUILD_DIR="$build_dir" scripts/sanitize.sh all || status=1
    log "fuzzing each target for ${TELEROBOT_FUZZ_SECONDS:-20} s (scripts/fuzz.sh)"
    scripts/fuzz.sh "${TELEROBOT_FUZZ_SECONDS:-20}" || status=1
    if ((status)); then log "some tests FAILED (see above)"; else log "every test passed"; fi
    exit $status
    ;;
  *)
    echo "usage: scripts/setup.sh run|test|build" >&2
    exit 2
    ;;
esac
