#!/usr/bin/env bash
# scripts/demo.sh: installs what is missing, builds, and runs the main job: a simulated race flown by
# the whole race loop, its log (every frame as PNG, written by the AsyncLogger off the control path),
# then the pictures of that log (overlay video + PNGs, plots) and a replay of it.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" python3-matplotlib
cd "$RACETICK_ROOT"
build_preset demo

run_dir="$RACETICK_ROOT/build/demo/runs/circuit_pid_s1"
pictures="$run_dir/pictures"
log "flying data/tracks/circuit.json in the simulator with the whole race loop (renderer -> colour detector ->"
log "corner model -> square PnP -> SAMD -> IGPP -> state machine -> PID pilot -> simulated flight controller);"
log "the run log (ticks.jsonl + one PNG per frame, ~300 KB each) is written by the AsyncLogger"
build/demo/tools/race_sim --track circuit --controller pid --look vq1 --seed 1 --max-time 90 --out "$run_dir"

log "validating the log (schema, seq gaps, dropouts; every frame decoded)"
build/demo/tools/racetick_log validate "$run_dir" --decode

# The overlay is drawn for every tick of the race (~1400 at 30 Hz, ~20 s on 2 cores): the video shows the
# whole race; every 30th tick (one per second) is also written as a PNG.
log "overlay video and PNGs (bbox, corners, gate axes, state, command bars, latency against the budgets)"
build/demo/tools/racetick_log overlay "$run_dir" --out "$pictures/overlay" --png-every 30
log "plots (trajectory top + side view from the simulator's truth, state timeline, latency, commands)"
if ! build/demo/tools/racetick_log plots "$run_dir" --out "$pictures/plots"; then
  log "warning: racetick_log plots failed for $run_dir (see the message above)"
fi

log "replays of the log: the full vision pipeline on the logged frames (race_sim --replay), then the"
log "decision layer alone (racetick_log replay); both diff the commands against the log"
build/demo/tools/race_sim --replay "$run_dir" || log "warning: the full-pipeline replay differs from the log"
build/demo/tools/racetick_log replay "$run_dir" || log "warning: the decision replay differs from the log"

log "the same race with truth-fed perception and fusion (the controller's reference, no log written)"
build/demo/tools/race_sim --track circuit --controller pid --pipeline truth --seed 1 --no-log

ppo_dir="$RACETICK_ROOT/build/demo/runs/circuit_ppo_vq2_s1"
log "the VQ2 host: the shipped PPO policy (data/weights/ppo_policy.json) on accelerometer and gyro only"
log "(no attitude, position or velocity: the ESKF estimates them against the map), the same vision pipeline"
build/demo/tools/race_sim --track circuit --controller ppo --telemetry vq2 --seed 1 --no-frames --out "$ppo_dir"

vq2_dir="$RACETICK_ROOT/build/demo/runs/circuit_trajectory_vq2look_s1"
log "the real VQ2 host's conditions: plain gates among distractors (the vq2 look) found by the learned"
log "gate network (data/models/gate_net.onnx), camera + IMU only (the ESKF, the model's fix noise from"
log "data/models/gate_net.eskf.json), the minimum-time trajectory pilot"
build/demo/tools/race_sim --track circuit --controller trajectory --look vq2 --seed 1 --no-frames --out "$vq2_dir"

log "run log:  $run_dir (ticks.jsonl, frames/NNNNNN.png, meta.json, summary.json)"
log "PPO run:  $ppo_dir (ticks.jsonl without frames)"
log "VQ2 run:  $vq2_dir (ticks.jsonl without frames)"
log "overlay:  $pictures/overlay/overlay.avi and $pictures/overlay/overlay_NNNNNN.png"
log "plots:    $pictures/plots/{trajectory,states,latency,commands}.png"
