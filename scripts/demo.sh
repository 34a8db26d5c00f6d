#!/usr/bin/env bash
# scripts/demo.sh: installs what is missing, builds, and runs the main job.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

ensure_packages "${RACETICK_BUILD_PACKAGES[@]}"
cd "$RACETICK_ROOT"
build_preset demo

log "composing RaceTick with a host's own policies (kinematic toy world)"
build/default/examples/compose_race_tick
