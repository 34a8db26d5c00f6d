#!/usr/bin/env bash
# scripts/test.sh: installs what is missing, builds, and runs the whole ctest suite.
#   RACETICK_SANITIZERS=0  skip the ASan+UBSan pass (default: run it after the main pass)
#   RACETICK_TSAN=0        skip the ThreadSanitizer pass over the threaded tests (runtime, log, the simulated race's
#                          logger) (default: run it)
# Exits non-zero on any failure.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" catch2
cd "$RACETICK_ROOT"

start=$(date +%s)
build_preset default
log "running the test suite (default preset)"
ctest --test-dir build/default --output-on-failure --parallel "$(nproc)" --timeout 900

if [ "${RACETICK_SANITIZERS:-1}" != "0" ]; then
  build_preset asan
  log "running the test suite under ASan+UBSan"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir build/asan --output-on-failure --parallel "$(nproc)" --timeout 1800 \
      --label-exclude 'consumer|slow' --exclude-regex 'vision_race:'
fi

if [ "${RACETICK_TSAN:-1}" != "0" ]; then
  # Only the threaded areas run under TSan, so only their test executables are built.
  tsan_targets=()
  for source in tests/runtime/test_*.cpp tests/log/test_*.cpp tests/harness/test_sim_race_logger.cpp; do
    [ -e "$source" ] || continue
    area=$(basename "$(dirname "$source")")
    thing=$(basename "$source" .cpp)
    tsan_targets+=(--target "test_${area}_${thing#test_}")
  done
  build_preset tsan "${tsan_targets[@]}"
  log "running the threaded tests under ThreadSanitizer"
  TSAN_OPTIONS=halt_on_error=1 \
    ctest --test-dir build/tsan --output-on-failure --parallel "$(nproc)" --timeout 1800 \
      --label-regex 'runtime|log|harness'
fi
log "all tests passed in $(( $(date +%s) - start )) s"
