#!/usr/bin/env bash
# scripts/test.sh: installs what is missing, builds, and runs the whole ctest suite.
#   RACETICK_SANITIZERS=0  skip the ASan+UBSan pass (default: run it after the main pass)
#   RACETICK_TSAN=0        skip the ThreadSanitizer pass over the threaded tests (runtime, log, the simulated race's
#                          logger) (default: run it)
# Each pass prints the time its build and its tests took; the last line the total.
# Exits non-zero on any failure.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" catch2
cd "$RACETICK_ROOT"

# run_ctest WHAT CTEST-ARGS...: one ctest pass, timed.
run_ctest() {
  local what="$1" pass_start
  shift
  log "running $what"
  pass_start=$(date +%s)
  ctest --output-on-failure --parallel "$(nproc)" "$@"
  log "$what passed in $(( $(date +%s) - pass_start )) s"
}

start=$(date +%s)
build_preset default
run_ctest "the test suite (default preset)" --test-dir build/default --timeout 900

if [ "${RACETICK_SANITIZERS:-1}" != "0" ]; then
  # The whole suite but the consumer projects (they build their own programs, without the flags).
  build_preset asan
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    run_ctest "the test suite under ASan+UBSan" --test-dir build/asan --timeout 1800 --label-exclude consumer
fi

if [ "${RACETICK_TSAN:-1}" != "0" ]; then
  # The tsan preset builds only the threaded areas (runtime, log, harness); of the harness, only the
  # simulated race's logger is threaded.
  build_preset tsan
  TSAN_OPTIONS=halt_on_error=1 \
    run_ctest "the threaded tests under ThreadSanitizer" --test-dir build/tsan --timeout 1800 \
      --tests-regex '^(runtime|log)/|^harness/sim_race_logger:'
fi
log "all tests passed in $(( $(date +%s) - start )) s"
