#!/usr/bin/env bash
# scripts/demo.sh: installs what is missing, builds, and runs the main job.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" python3-matplotlib
cd "$RACETICK_ROOT"
build_preset demo

run_dir="$RACETICK_ROOT/build/demo/runs/circuit_pid_s1"
log "flying data/tracks/circuit.json in the simulator with the whole race loop (renderer -> colour detector ->"
log "corner model -> square PnP -> SAMD -> IGPP -> state machine -> PID pilot -> simulated flight controller)"
# Frames are ~300 KB of PNG each (30 per second); the demo keeps the log small with --no-frames:
# drop it to get frames/NNNNNN.png as well.
build/demo/examples/race_sim --track circuit --controller pid --look vq1 --seed 1 --max-time 90 --no-frames \
  --out "$run_dir"
log "run log: $run_dir (ticks.jsonl, meta.json; frames with race_sim --out DIR and no --no-frames)"
log "plots of the run (state timeline, per-stage latency against the budgets, command traces):"
if build/demo/tools/racetick_log plots "$run_dir" --out "$run_dir/plots"; then
  log "plots: $run_dir/plots"
else
  log "warning: racetick_log plots failed for $run_dir (see the message above)"
fi
log "the same race with truth-fed perception and fusion (the controller's reference, no log written)"
build/demo/examples/race_sim --track circuit --controller pid --pipeline truth --seed 1 --no-log
