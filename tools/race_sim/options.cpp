#include "options.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>

namespace racetick::race_sim {

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::cerr
      << "race_sim: " << why << "\n"
      << "usage: race_sim [--track NAME|PATH] [--controller pid|policy|ppo|trajectory] [--look vq1|vq2] "
         "[--seed S]\n"
      << "                [--seeds N] [--out DIR] [--weights PATH] [--pilot-config PATH]\n"
      << "                [--pipeline vision|truth] [--no-frames] [--no-log] [--max-time S] [--trace CSV]\n"
      << "                [--quiet] [--no-map] [--telemetry vq1|vq2] [--imu-rate HZ] [--repeated-frames P]\n"
      << "                [--trajectory-config PATH] [--eskf-config PATH] [--vehicle NAME|PATH] "
         "[--sim-config FILE]\n"
      << "                [--detector color|learned] [--model ONNX]   (learned: default for --look vq2)\n"
      << "                [--gate-confidence C] [--gate-min-box PX]   (the learned detector's thresholds)\n"
      << "                [--gate-duplicate-ratio R]   (the learned detector's duplicate drop; 0 off)\n"
      << "                [--selector-after-pass track|seed]   (large boxes right after a pass)\n"
      << "       race_sim --replay RUN [--csv FILE]   (re-run the vision pipeline on a logged run, diff)\n";
  std::exit(2);
}

}  // namespace

Options parse_options(int argc, char** argv) {
  Options o;
  bool host_flags = false;  // --telemetry, --imu-rate, --repeated-frames: what a sim config also sets
  bool weights_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--track") {
      o.track = value();
    } else if (a == "--controller") {
      o.controller = value();
      if (o.controller != "pid" && o.controller != "policy" && o.controller != "ppo" &&
          o.controller != "trajectory")
        usage("--controller must be pid, policy, ppo or trajectory");
    } else if (a == "--look") {
      o.look = value();
      if (o.look != "vq1" && o.look != "vq2") usage("--look must be vq1 or vq2");
    } else if (a == "--telemetry") {
      o.telemetry = value();
      host_flags = true;
      if (o.telemetry != "vq1" && o.telemetry != "vq2") usage("--telemetry must be vq1 or vq2");
    } else if (a == "--pipeline") {
      o.pipeline = value();
      if (o.pipeline != "vision" && o.pipeline != "truth") usage("--pipeline must be vision or truth");
    } else if (a == "--detector") {
      o.detector = value();
      if (o.detector != "color" && o.detector != "learned") usage("--detector must be color or learned");
    } else if (a == "--model") {
      o.model = value();
    } else if (a == "--gate-confidence") {
      o.gate_confidence = std::stof(value());
      if (!(o.gate_confidence > 0.0f && o.gate_confidence < 1.0f))
        usage("--gate-confidence must be in (0, 1)");
    } else if (a == "--gate-min-box") {
      o.gate_min_box_px = std::stod(value());
      if (!(o.gate_min_box_px >= 0.0 && o.gate_min_box_px < 1000.0))
        usage("--gate-min-box must be in [0, 1000) px");
    } else if (a == "--selector-after-pass") {
      o.selector_after_pass = value();
      if (o.selector_after_pass != "track" && o.selector_after_pass != "seed")
        usage("--selector-after-pass must be track or seed");
    } else if (a == "--gate-duplicate-ratio") {
      o.gate_duplicate_ratio = std::stod(value());
      if (!(o.gate_duplicate_ratio == 0.0 ||
            (o.gate_duplicate_ratio > 1.0 && o.gate_duplicate_ratio < 100.0)))
        usage("--gate-duplicate-ratio must be 0 (off) or in (1, 100)");
    } else if (a == "--seed") {
      o.seed = std::stoull(value());
    } else if (a == "--seeds") {
      o.seeds = std::max(1, std::stoi(value()));
    } else if (a == "--out") {
      o.out = value();
    } else if (a == "--weights") {
      o.weights = value();
      weights_given = true;
    } else if (a == "--pilot-config") {
      o.pilot_config = value();
    } else if (a == "--trajectory-config") {
      o.trajectory_config = value();
    } else if (a == "--eskf-config") {
      o.eskf_config = value();
    } else if (a == "--vehicle") {
      o.vehicle = value();
    } else if (a == "--no-map") {
      o.map = false;
    } else if (a == "--no-frames") {
      o.frames = false;
    } else if (a == "--no-log") {
      o.log = false;
    } else if (a == "--trace") {
      o.trace = value();
    } else if (a == "--replay") {
      o.replay = value();
    } else if (a == "--csv") {
      o.csv = value();
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "--imu-rate") {
      o.imu_rate_hz = std::stod(value());
      host_flags = true;
      if (!(o.imu_rate_hz > 0.0)) usage("--imu-rate must be > 0");
    } else if (a == "--repeated-frames") {
      o.repeated_frames = std::stod(value());
      host_flags = true;
      if (!(o.repeated_frames >= 0.0 && o.repeated_frames < 1.0))
        usage("--repeated-frames must be in [0, 1)");
    } else if (a == "--sim-config") {
      o.sim_config = value();
    } else if (a == "--max-time") {
      o.max_time_s = std::stod(value());
    } else if (a == "-h" || a == "--help") {
      usage("help");
    } else {
      usage("unknown option " + a);
    }
  }
  if (!o.sim_config.empty()) {
    // One source for the host: the file, not the file and flags that would silently override it.
    if (host_flags) usage("--sim-config sets the host: drop --telemetry, --imu-rate and --repeated-frames");
    o.host = sim::SimHostConfig::from_json(o.sim_config);  // throws naming the file and the field
    if (!o.host->vehicle.empty()) {
      if (!o.vehicle.empty()) usage("--vehicle and the sim config's \"vehicle\" both name the vehicle");
      o.vehicle = o.host->vehicle;
    }
  }
  // `ppo` without --weights: the shipped PPO policy (`policy` keeps the distilled one's default).
  if (o.controller == "ppo" && !weights_given)
    o.weights = std::string(RACETICK_DATA_DIR) + "/weights/ppo_policy.json";
  return o;
}

std::string track_path(const std::string& t) {
  if (std::filesystem::exists(t)) return t;
  const std::string p = std::string(RACETICK_DATA_DIR) + "/tracks/" + t + ".json";
  if (std::filesystem::exists(p)) return p;
  throw std::runtime_error("race_sim: no track '" + t + "' (neither a file nor data/tracks/" + t + ".json)");
}

std::string vehicle_path(const std::string& v) {
  if (std::filesystem::exists(v)) return v;
  const std::string p = std::string(RACETICK_DATA_DIR) + "/quad/" + v + ".json";
  if (std::filesystem::exists(p)) return p;
  throw std::runtime_error("race_sim: no vehicle '" + v + "' (neither a file nor data/quad/" + v + ".json)");
}

}  // namespace racetick::race_sim
