#!/usr/bin/env bash
# Smoke test of the gate-network training (ctest `tools/train_gate_net smoke`): a tiny dataset from
# gate_dataset, 3 training iterations, ONNX export and the OpenCV-vs-torch check. Exit 77 (skipped)
# where python3-torch is not installed: training is a tool, not a dependency of the library.
#   smoke_test.sh GATE_DATASET_EXE WORK_DIR
set -euo pipefail
PY=${RACETICK_TRAIN_PYTHON:-/usr/bin/python3}
"$PY" -c "import torch, cv2, numpy" 2>/dev/null || { echo "python3-torch / python3-opencv not importable: skipped"; exit 77; }
HERE="$(cd "$(dirname "$0")" && pwd)"
W="$2"
rm -rf "$W"
"$1" --out "$W/data" --split train --frames 24 --seed 11 --chunk 8
"$1" --out "$W/data" --split val --frames 8 --seed 12 --tracks random --random-tracks 1
"$PY" "$HERE/train.py" --data "$W/data" --out "$W/run" --iters 3 --batch 4 --val-every 3 --export "$W/run/gate_net.onnx" \
  | tee "$W/train.log"
grep -q "export check, max |opencv - torch|" "$W/train.log"
test -s "$W/run/gate_net.onnx"
test -s "$W/run/ckpt_last.pt"
