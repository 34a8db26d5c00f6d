#!/usr/bin/env bash
# scripts/fuzz.sh [target|all] [seconds]: long coverage-guided runs of the fuzz targets (fuzz/) with
# clang 14's libFuzzer + ASan + UBSan, built in build/fuzz (not part of CI: ctest runs every target
# briefly with the standalone driver, label fuzz). Targets: track_map quad_config vehicle_preset
# pid_pilot_config trajectory_pilot_config sim_host_config policy_weights run_log race_tick (default:
# all, 60 s each). The seed corpus fuzz/corpus/<target> is read, never written; new inputs go to
# build/fuzz/corpus/<target>, crashes to build/fuzz/artifacts/<target>/. A crash found is fixed in
# the library and its input added to fuzz/corpus/<target>/ as a regression case.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

targets=(track_map quad_config vehicle_preset pid_pilot_config trajectory_pilot_config sim_host_config policy_weights run_log race_tick)
which="${1:-all}"
seconds="${2:-60}"
if [ "$which" != "all" ]; then
  [[ " ${targets[*]} " == *" $which "* ]] || die "unknown fuzz target '$which' (one of: ${targets[*]})"
  targets=("$which")
fi

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" clang-14
cd "$RACETICK_ROOT"
build=build/fuzz
log "configuring $build (clang++-14, libFuzzer + ASan + UBSan)"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer" \
  -DRACETICK_LIBFUZZER=ON -DRACETICK_BUILD_FUZZERS=ON -DRACETICK_BUILD_TESTS=OFF -DRACETICK_BUILD_EXAMPLES=OFF \
  -DRACETICK_BUILD_BENCHMARKS=OFF -DRACETICK_INSTALL=OFF -DRACETICK_WARNINGS_AS_ERRORS=OFF >/dev/null ||
  die "configure ($build) failed"
build_targets=()
for t in "${targets[@]}"; do build_targets+=(--target "fuzz_$t"); done
log "building ${targets[*]}"
cmake --build "$build" --parallel "$(nproc)" "${build_targets[@]}" || die "build ($build) failed"

status=0
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t" "$build/artifacts/$t"
  log "fuzzing $t for $seconds s"
  if ! ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$t/" "$build/corpus/$t" "fuzz/corpus/$t"; then
    log "fuzz_$t FOUND A FAILURE: see $build/artifacts/$t/"
    status=1
  fi
done
exit $status
