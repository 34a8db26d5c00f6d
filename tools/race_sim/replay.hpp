// race_sim --replay RUN: the full-pipeline replay of a race_sim run. The same detector, corner
// model, PnP, SAMD, IGPP, state machine and controller, rebuilt from meta.json, run on the logged
// frames, telemetry and IMU samples; the commands are diffed against the log (--csv: per tick).
#pragma once

namespace racetick::race_sim {

struct Options;

/// 0: every command identical, 3: they differ, 1: the run cannot be read.
int replay_run(const Options& o);

}  // namespace racetick::race_sim
