#!/usr/bin/env bash
# scripts/bench.sh: installs what is missing, builds the benchmarks in Release (preset `bench`,
# build/bench) and runs bench_race_tick: every stage and the whole RaceTick on racetick::sim frames
# (near/mid/far, vq1/vq2) against the seed budgets, plus PnP / detection-scale / controller / SAMD
# alternatives as ratios. Progress on stderr, tables on stdout, JSON in build/bench/bench/.
#   scripts/bench.sh                  # table + build/bench/bench/bench_race_tick.json
#   scripts/bench.sh --check          # exit 1 if a stage's p99 exceeds its seed budget
#   scripts/bench.sh --check-targets  # exit 1 if the latency targets (docs/benchmarks.md) are missed (total p99 <= 1 ms,
#                                     # every stage p99 <= budget/10)
#   scripts/bench.sh --all            # also the other benchmarks (bench_estimation, bench_perception,
#                                     # bench_sim, bench_log): their output in build/bench/bench/*.txt
# As root (or with CAP_SYS_NICE) it runs bench_race_tick at SCHED_FIFO priority 10 pinned to the last
# CPU (--rt --cpu N), as a flight computer runs its race loop: on this shared 2-core machine an ordinary
# process is preempted for whole scheduler slices and the p99 becomes the scheduler's. --no-rt, or an
# explicit --rt / --cpu N, turns that default off.
# Other options go to bench_race_tick (--reps N, --frames N, --cpu N, --cv-threads N, --policy F).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

run_all=0
sched_default=1
args=()
for a in "$@"; do
  case "$a" in
    --all) run_all=1 ;;
    --no-rt) sched_default=0 ;;
    --rt | --cpu) sched_default=0; args+=("$a") ;;
    --json) die "bench.sh writes the JSON itself (build/bench/bench/bench_race_tick.json); run the binary for --json" ;;
    *) args+=("$a") ;;
  esac
done

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}"
cd "$RACETICK_ROOT"
targets=(--target bench_race_tick)
if [ "$run_all" = 1 ]; then
  # One benchmark per benchmarks/bench_*.cpp (bench_race_tick is built from benchmarks/race_tick/).
  for source in benchmarks/bench_*.cpp; do
    targets+=(--target "$(basename "$source" .cpp)")
  done
fi
build_preset bench "${targets[@]}"

if [ "$sched_default" = 1 ] && [ "$(id -u)" -eq 0 ]; then
  args+=(--rt --cpu "$(( $(nproc) - 1 ))")
fi

out_dir="$RACETICK_ROOT/build/bench/bench"
mkdir -p "$out_dir"
log "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
log "running bench_race_tick ${args[*]:-}"
status=0
build/bench/benchmarks/bench_race_tick "${args[@]}" --json "$out_dir/bench_race_tick.json" || status=$?

if [ "$run_all" = 1 ]; then
  for source in benchmarks/bench_*.cpp; do
    name=$(basename "$source" .cpp)
    extra=()
    # bench_log's sustained mode defaults to 30 s per rate; 10 s keeps --all to a few minutes.
    [ "$name" = bench_log ] && extra=(--seconds 10)
    log "running $name ${extra[*]:-} (output: $out_dir/$name.txt)"
    "build/bench/benchmarks/$name" "${extra[@]}" | tee "$out_dir/$name.txt" ||
      { log "warning: $name failed"; status=1; }
  done
fi
log "JSON: $out_dir/bench_race_tick.json"
[ "$status" = 0 ] || log "bench_race_tick exit status $status (1 = --check / --check-targets failed)"
exit "$status"
