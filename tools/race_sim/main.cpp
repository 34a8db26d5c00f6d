// race_sim: flies a track in racetick::sim with the whole race loop — renderer -> detector ->
// keypoints -> square PnP -> SAMD -> IGPP -> state machine (RaceTick) -> PID pilot or policy ->
// simulated flight controller — and prints gates, collisions, lap time and the per-stage latency
// (p50/p99/max). The run log (ticks.jsonl + frames/*.png + meta.json, docs/logging.md) is written by
// the AsyncLogger as RaceTick's Logger policy (harness::SimRaceLogger adds the simulator's ground truth);
// the logger's counters are printed at the end (exit 4 if anything was not written).
// `--controller policy` flies the weights of --weights (the shipped ones are distilled from the PID
// pilot); `--controller ppo` the same but refuses weights whose meta.training is not "ppo".
// `--pipeline truth` swaps perception and fusion for ground truth (controller tuning). `--seeds N`
// flies N seeds and prints the success rate and median lap time. `--replay RUN` re-runs the vision
// pipeline on a logged run's frames, telemetry and IMU samples and diffs the commands.
//
//   race_sim [--track NAME|PATH] [--controller pid|policy|ppo] [--look vq1|vq2] [--seed S] [--seeds N]
//            [--out DIR] [--weights PATH] [--pilot-config PATH] [--pipeline vision|truth]
//            [--no-frames] [--no-log] [--max-time S] [--trace CSV] [--quiet] [--no-map]
//            [--telemetry vq1|vq2]   (default: as --look; vq2: IMU only, the drone state estimated)
//            [--imu-rate HZ] [--repeated-frames P]   (vq2: IMU rate, default 55; repeated frames, 0.05)
//   race_sim --replay RUN [--csv FILE]
// By default the track is also the race loop's map prior (RaceTickConfig::track_map): each next
// gate starts from the map; `--no-map` flies on vision alone.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "options.hpp"
#include "race.hpp"
#include "replay.hpp"
#include "report.hpp"

using namespace racetick;
using namespace racetick::race_sim;

int main(int argc, char** argv) {
  try {
    const Options o = parse_options(argc, argv);
    const std::string track_file = track_path(o.track);
    const sim::Track track = racetick::load_track_map(track_file);
    Controllers controllers{PidPilotConfig::from_json(o.pilot_config), std::nullopt};
    if (o.controller == "trajectory")
      controllers.trajectory = TrajectoryPilotConfig::from_json(o.trajectory_config);
    if (!o.vehicle.empty()) controllers.vehicle = sim::VehiclePreset::from_json(vehicle_path(o.vehicle));
    // The pilot models the simulated airframe, not its config's vehicle section.
    controllers.trajectory.vehicle = trajectory_vehicle(controllers.vehicle.quad);
    if (o.controller == "policy" || o.controller == "ppo") {
      controllers.policy.emplace(MlpPolicy::from_json(o.weights));
      // `ppo` promises a reinforcement-learned policy: refuse weights that say they are something else.
      const std::string training = controllers.policy->weights().training();
      if (o.controller == "ppo" && training != "ppo") {
        throw std::runtime_error(
            o.weights + ": --controller ppo needs PPO-trained weights (meta.training \"ppo\"), " +
            "these are \"" + training + "\"; the shipped policy is distilled from the PID " +
            "pilot: --controller policy");
      }
      if (controllers.policy->weights().observation_gate_source == "map" && !o.map) {
        throw std::runtime_error(o.weights +
                                 ": field 'observation.gate_source' is \"map\": the policy flies to the "
                                 "map's gates from the drone state estimate, so --no-map cannot fly it");
      }
    }

    if (!o.replay.empty()) return replay_run(o);

    std::vector<double> lap_times;
    int successes = 0;
    bool log_incomplete = false;
    for (int k = 0; k < o.seeds; ++k) {
      const std::uint64_t seed = o.seed + static_cast<std::uint64_t>(k);
      const bool write_log = o.log && k == 0;
      const std::string out_dir =
          o.out.empty() ? "runs/race_" + track.name + "_" + o.controller + "_s" + std::to_string(seed)
                        : o.out;
      LogReport log_report;
      const harness::RaceResult r =
          fly_race(o, track, track_file, seed, controllers, write_log, out_dir, log_report);
      print_result(r, seed);
      if (k == 0 && !o.quiet) {
        print_states(r);
        print_latency(r);
      }
      if (log_report.written && !print_log_report(log_report)) log_incomplete = true;
      if (!log_report.error.empty()) {
        std::printf("run log: NOT WRITTEN (the race flew without it; %llu ticks rejected): %s\n",
                    static_cast<unsigned long long>(log_report.ticks_rejected), log_report.error.c_str());
        log_incomplete = true;
      }
      if (r.success) {
        ++successes;
        lap_times.push_back(r.lap_time_s);
      }
    }
    if (o.seeds > 1)
      print_seeds_summary(o, track, successes, lap_times, controllers.vehicle.quad,
                          o.controller == "trajectory" ? &controllers.trajectory : nullptr);
    return log_incomplete ? 4 : 0;
  } catch (const std::exception& e) {
    std::cerr << "race_sim: " << e.what() << "\n";
    return 1;
  }
}
