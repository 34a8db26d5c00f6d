#!/usr/bin/env bash
# scripts/train_policy.sh: installs what is missing, builds train_ppo (Release, preset demo) and trains
# the VQ2 rate-mode policy by PPO from scratch (docs/training.md): the training curve as CSV (and a
# PNG when matplotlib is there), a checkpoint every 10 iterations, the weights file at the end.
#   scripts/train_policy.sh                      # tracks task, weights in build/demo/ppo/ppo_policy.json
#   scripts/train_policy.sh --task gate          # the quick one-gate task (about 100k env steps)
#   scripts/train_policy.sh --resume             # continue from build/demo/ppo/checkpoint.json
# Other options go to train_ppo (--iterations K, --envs N, --threads T, --seed S, --curriculum K ...).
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
# The tracks task as docs/training.md's run 6, the shipped data/weights/ppo_policy.json (about 20 min
# on 2 free cores): the gate from the map and the drone state estimate; the gate task is quick.
iterations=(--gate-source map --iterations 3000 --envs 64 --minibatch 2048 --lr 5e-4 --curriculum 1500)
[ "$task" = gate ] && iterations=(--iterations 100 --envs 32)

log "PPO on the simulator's dynamics, task $task (progress per iteration below)"
build/demo/tools/train_ppo --task "$task" "${iterations[@]}" --threads 2 --steps 128 \
  --csv "$out_dir/curve.csv" --checkpoint "$out_dir/checkpoint.json" --out "$out_dir/ppo_policy.json" \
  "${resume[@]}" "${args[@]}"
if python3 -c "import matplotlib" >/dev/null 2>&1; then
  python3 tools/train_ppo/plot_curve.py "$out_dir/curve.csv" "$out_dir/curve.png"
  log "curve:   $out_dir/curve.png"
else
  log "matplotlib not installed: no plot (the curve is $out_dir/curve.csv)"
fi
log "weights: $out_dir/ppo_policy.json (fly it: build/demo/tools/race_sim --controller ppo --telemetry vq2 --weights FILE)"
