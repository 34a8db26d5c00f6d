#!/usr/bin/env bash
# scripts/evaluate_policy.sh: installs what is missing, builds race_sim (Release, preset demo) and
# flies a policy weights file through the evaluation of docs/training.md, printing one markdown table:
# the shipped tracks and the held-out ones (data/tracks_heldout/, never trained on) with the whole
# vision pipeline, map prior and VQ2 telemetry (IMU only, the ESKF), then the vq2 look (plain gates
# among distractors, the learned detector). Cells: successes of N seeds, median lap, ratio to the
# point-mass bound. Flight results are deterministic per seed; about 2 minutes for 10 seeds.
#   scripts/evaluate_policy.sh                                  # the shipped PPO policy, 10 seeds
#   scripts/evaluate_policy.sh --weights build/demo/ppo/ppo_policy.json --seeds 3
#   scripts/evaluate_policy.sh --race-sim build/default/tools/race_sim   # an existing build
#   scripts/evaluate_policy.sh --unseen data/tracks_validation --no-vq2-look   # choosing a checkpoint
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

weights="data/weights/ppo_policy.json"
seeds=10
race_sim=""
unseen=data/tracks_heldout
vq2_look=1
while [ $# -gt 0 ]; do
  case "$1" in
    --weights) weights="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --race-sim) race_sim="$2"; shift ;;
    --unseen) unseen="$2"; shift ;;
    --no-vq2-look) vq2_look=0 ;;
    -h|--help) sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "evaluate_policy.sh: unknown option $1 (--help lists them)" ;;
  esac
  shift
done
cd "$RACETICK_ROOT"
[ -f "$weights" ] || die "evaluate_policy.sh: no weights file $weights"
if [ -z "$race_sim" ]; then
  ensure_packages "${RACETICK_BUILD_PACKAGES[@]}"
  build_preset demo --target race_sim
  race_sim=build/demo/tools/race_sim
fi
[ -x "$race_sim" ] || die "evaluate_policy.sh: $race_sim is not an executable"

# One cell: race_sim's summary line ("... success 9/10, median lap 6.15 s, point-mass bound ...,
# ratio 2.60") as "9/10, 6.15 s (2.60x)"; a failed race_sim run is reported, not skipped.
cell() {
  local summary
  if ! summary=$("$race_sim" --controller ppo --weights "$weights" --seeds "$seeds" --no-log --quiet "$@" |
    grep '^track ' | tail -n 1); then
    echo "race_sim failed"
    return
  fi
  case "$summary" in
    *"success 0/"*) echo "$summary" | sed -E 's/.*success ([0-9]+\/[0-9]+),.*/\1, -/' ;;
    *) echo "$summary" | sed -E 's/.*success ([0-9]+\/[0-9]+), median lap ([^,]*), point-mass bound.*ratio ([0-9.]+).*/\1, \2 (\3x)/' ;;
  esac
}

log "evaluating $weights, $seeds seeds per cell"
echo "| conditions | track | success, median lap (/ point-mass bound) |"
echo "|---|---|---|"
for t in circuit height_turns split_s; do
  echo "| vision, vq1 look, VQ2 telemetry | $t | $(cell --track "$t" --telemetry vq2) |"
done
for f in "$unseen"/*.json; do
  echo "| vision, vq1 look, VQ2 telemetry, $(basename "$unseen") | $(basename "$f" .json) | $(cell --track "$f" --telemetry vq2) |"
done
[ "$vq2_look" = 1 ] || exit 0
for t in circuit height_turns split_s; do
  echo "| vision, vq2 look (learned detector), VQ2 telemetry | $t | $(cell --track "$t" --telemetry vq2 --look vq2) |"
done
