#!/usr/bin/env bash
# scripts/train_gate_net.sh: installs what is missing (python3-torch, python3-opencv), builds
# gate_dataset (Release, preset demo), renders the shipped model's dataset (12,000 training frames,
# 600 validation frames, seeded) and trains GateNet from scratch on the CPU (docs/perception.md,
# "Learned gate perception"), then exports and checks the ONNX model through OpenCV's dnn.
#   scripts/train_gate_net.sh                     # about 60 min: data 2 min, training 55 min
#   scripts/train_gate_net.sh --budget-min 10     # a shorter run (the schedule follows the budget)
#   scripts/train_gate_net.sh --resume            # continue from build/demo/gate_net/run/ckpt_last.pt
# Other options go to tools/train_gate_net/train.py. The model lands in
# build/demo/gate_net/gate_net.onnx; fly it with
#   build/demo/tools/race_sim --look vq2 --telemetry vq1 --model build/demo/gate_net/gate_net.onnx
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}" python3 python3-numpy python3-opencv python3-torch
cd "$RACETICK_ROOT"
build_preset demo --target gate_dataset --target race_sim

out_dir="$RACETICK_ROOT/build/demo/gate_net"
data="$out_dir/data"
run="$out_dir/run"
budget=55
resume=()
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --budget-min) budget="$2"; shift ;;
    --resume) resume=(--resume "$run/ckpt_last.pt") ;;
    *) args+=("$1") ;;
  esac
  shift
done

# The shipped model's data (data/models/gate_net.md): both looks, 75 % domain-randomised, the shipped
# tracks and 16 random ones; validation on 4 other random tracks. Rendered once: delete $data to redo.
if [ ! -f "$data/.complete" ]; then
  rm -rf "$data"
  log "rendering the dataset into $data (about 2 min)"
  build/demo/tools/gate_dataset --out "$data" --split train --frames 6000 --seed 1 --tracks shipped
  build/demo/tools/gate_dataset --out "$data" --split train --frames 6000 --first 6000 --seed 2 \
    --tracks random --random-tracks 16
  build/demo/tools/gate_dataset --out "$data" --split val --frames 600 --seed 3 --tracks random --random-tracks 4
  touch "$data/.complete"
fi

[ ${#resume[@]} -gt 0 ] || rm -rf "$run"
mkdir -p "$run"
log "training GateNet for at most $budget min (one torch thread; progress below)"
start=$(date +%s)
nice -n 5 /usr/bin/python3 tools/train_gate_net/train.py --data "$data" --out "$run" --iters 8000 --batch 32 \
  --budget-min "$budget" --val-every 1000 --val-limit 300 --seed 1 --export "$out_dir/gate_net.onnx" \
  "${resume[@]}" "${args[@]}"
log "trained in $(( ($(date +%s) - start) / 60 )) min; validation figures per 1000 iterations: $run/train_log.jsonl"
log "model: $out_dir/gate_net.onnx (fly it: build/demo/tools/race_sim --look vq2 --model $out_dir/gate_net.onnx)"
