#!/usr/bin/env bash
# scripts/train_policy.sh: installs what is missing, builds train_ppo (Release, preset demo) and trains
# the VQ2 rate-mode policy by PPO from scratch (docs/training.md): the training curve as CSV (and a
# PNG when matplotlib is there), a checkpoint every 10 iterations, the weights file at the end;
# then `scripts/evaluate_policy.sh --weights build/demo/ppo/ppo_policy.json` flies it.
#   scripts/train_policy.sh                      # tracks task, weights in build/demo/ppo/ppo_policy.json
#   scripts/train_policy.sh --task gate          # the quick one-gate task (about 100k env steps)
#   scripts/train_policy.sh --resume             # continue from build/demo/ppo/checkpoint.json
# Other options go to train_ppo, to every stage (--threads T, --envs N, ...).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}"
cd "$RACETICK_ROOT"
build_preset demo --target train_ppo

out_dir="$RACETICK_ROOT/build/demo/ppo"
mkdir -p "$out_dir"
task=tracks
args=()
resume=()
while [ $# -gt 0 ]; do
  case "$1" in
    --task) task="$2"; shift ;;
    --resume) resume=(--resume "$out_dir/checkpoint.json") ;;
    *) args+=("$1") ;;
  esac
  shift
done
# The tracks task as docs/training.md's run 9, the shipped data/weights/ppo_policy.json, in two
# stages of one checkpoint (about 40 min on 2 free cores): run 6 (the gate from the map and the drone
# state estimate, 60 % of the last stage on the shipped tracks), then 2,500 iterations of more random
# tracks (30 % shipped), half of them started from the track's start at rest. A stage the checkpoint
# has already done is skipped; an interrupted stage goes on from the checkpoint (bit for bit only
# uninterrupted: a resumed run starts its environments afresh). The gate task is quick.
base=(--gate-source map --envs 64 --minibatch 2048 --lr 5e-4 --curriculum 1500)
random_tracks=(--shipped-probability 0.3 --track-start-probability 0.5)
stage_ends=(3000 5500)
checkpoint="$out_dir/checkpoint.json"
[ ${#resume[@]} -gt 0 ] || rm -f "$checkpoint" "$out_dir/curve.csv"
done_iterations() { [ -f "$checkpoint" ] && grep -o '"iteration":[0-9]*' "$checkpoint" | head -n 1 | cut -d: -f2 || echo 0; }

log "PPO on the simulator's dynamics, task $task (progress per iteration below)"
if [ "$task" = gate ]; then
  build/demo/tools/train_ppo --task gate --iterations 100 --envs 32 --threads 2 --steps 128 \
    --csv "$out_dir/curve.csv" --checkpoint "$checkpoint" --out "$out_dir/ppo_policy.json" "${resume[@]}" "${args[@]}"
else
  for stage in 0 1; do
    end=${stage_ends[$stage]}
    [ "$(done_iterations)" -lt "$end" ] || continue
    stage_args=("${base[@]}")
    [ "$stage" -gt 0 ] && stage_args+=("${random_tracks[@]}")
    from=()
    [ -f "$checkpoint" ] && from=(--resume "$checkpoint")
    log "stage $((stage + 1)) of 2: to iteration $end"
    build/demo/tools/train_ppo --task tracks "${stage_args[@]}" --iterations "$end" --threads 2 --steps 128 \
      --seed 1 --csv "$out_dir/curve.csv" --checkpoint "$checkpoint" --out "$out_dir/ppo_policy.json" \
      "${from[@]}" "${args[@]}"
  done
fi
if python3 -c "import matplotlib" >/dev/null 2>&1; then
  python3 tools/train_ppo/plot_curve.py "$out_dir/curve.csv" "$out_dir/curve.png"
  log "curve:   $out_dir/curve.png"
else
  log "matplotlib not installed: no plot (the curve is $out_dir/curve.csv)"
fi
log "weights: $out_dir/ppo_policy.json (fly it: build/demo/tools/race_sim --controller ppo --telemetry vq2 --weights FILE)"
