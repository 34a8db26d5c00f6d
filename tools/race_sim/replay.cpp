#include "replay.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "options.hpp"
#include "race_tick.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/log/replay.hpp"

namespace racetick::race_sim {

int replay_run(const Options& o) {
  const RunLog log = read_run(o.replay, ReadOptions{true, false});
  if (!log.ok()) {
    std::cerr << log.report();
    return 1;
  }
  const std::string meta_file = o.replay + "/meta.json";
  if (!log.meta.contains("configuration") || log.meta["configuration"].value("host", "") != "race_sim")
    throw std::runtime_error(meta_file + ": field 'configuration.host': expected \"race_sim\"");
  const nlohmann::json& c = log.meta["configuration"];
  if (c.value("pipeline", "") != "vision" || !c.value("frames", false)) {
    throw std::runtime_error(meta_file +
                             ": field 'configuration.pipeline'/'frames': expected a vision run with frames "
                             "(a truth-fed run needs the simulator; `racetick_log replay` replays its "
                             "decisions)");
  }
  const RaceTickConfig cfg = race_config_from_meta(log.meta);
  const double hover = c.value("pilot_hover_throttle", sim::QuadConfig{}.hover_throttle());
  // Runs logged before the learned detector existed have no "detector": the colour pipeline.
  // Runs logged before the thresholds were recorded flew the defaults.
  const dnn::GateNetConfig defaults;
  PerceptionChoice perception{
      c.value("detector", std::string("color")),
      {.model_path = c.value("model", std::string()),
       .confidence_threshold = c.value("gate_confidence", defaults.confidence_threshold),
       .min_box_px = c.value("gate_min_box_px", defaults.min_box_px),
       // Runs logged before the duplicate drop (2026-12-25) kept every box NMS kept.
       .duplicate_size_ratio = c.value("gate_duplicate_ratio", 0.0)}};
  // Runs logged before the refinement was recorded (2026-12-25) took the strongest edge near each
  // side and left the corners where they were found.
  const std::string refinement = c.value("gate_corner_refinement", std::string(strongest_edge_refinement));
  if (refinement == strongest_edge_refinement) {
    perception.gate_net = dnn::with_strongest_edge_refinement(perception.gate_net);
  } else if (refinement != front_face_refinement) {
    throw std::runtime_error(meta_file + ": field 'configuration.gate_corner_refinement': expected \"" +
                             front_face_refinement + "\" or \"" + strongest_edge_refinement + "\", got \"" +
                             refinement + "\"");
  }
  // Runs logged before the selector's rule was recorded (2026-12-25) flew the seed's.
  const std::string after_pass = c.value("selector_after_pass", std::string(selector_after_pass_seed));
  if (after_pass != selector_after_pass_track && after_pass != selector_after_pass_seed) {
    throw std::runtime_error(meta_file + ": field 'configuration.selector_after_pass': expected \"" +
                             selector_after_pass_track + "\" or \"" + selector_after_pass_seed +
                             "\", got \"" + after_pass + "\"");
  }
  perception.selector.track_vouches_after_pass = after_pass == selector_after_pass_track;
  // An IMU-only (VQ2) run estimated its drone state: the same ESKF, from the config meta.json records.
  std::optional<EskfEstimator> eskf;
  if (c.contains("eskf")) {
    EskfConfig ec;
    // Runs logged before the estimator read fixes as outer frames too (2026-12-25) took every fix
    // as an opening.
    if (!c["eskf"].contains("outer_frame_ratio")) ec.outer_frame_ratio = 0.0;
    config_from_json(c["eskf"], json_fields::Source(meta_file), "configuration.eskf", ec, /*strict=*/true);
    eskf.emplace(ec, cfg.track_map);
  } else if (c.value("telemetry", "vq1") == "vq2") {
    throw std::runtime_error(meta_file +
                             ": field 'configuration.eskf': expected the state estimator's "
                             "configuration (a VQ2-telemetry run; logged before race_sim recorded it)");
  }
  auto run = [&](auto controller) {
    return with_race_tick("vision", cfg, nullptr, std::move(controller), NullLogger(), eskf, perception,
                          [&](auto& tick) { return replay(log, tick); });
  };
  ReplayResult r;
  const std::string controller = c.value("controller", "");
  auto pid_pilot = [&] {
    PidPilotConfig pc = PidPilotConfig::from_json(c.at("pilot_config").get<std::string>());
    pc.hover_throttle = hover;
    return PidPilot(pc);
  };
  if (controller == "pid") {
    r = run(pid_pilot());
  } else if (controller == "trajectory") {
    // The config as flown (the airframe's vehicle section filled in), not the file it came from.
    if (!c.contains("trajectory_pilot"))
      throw std::runtime_error(meta_file +
                               ": field 'configuration.trajectory_pilot': expected the trajectory "
                               "pilot's configuration (a trajectory run's meta.json records it)");
    const TrajectoryPilotConfig tc = TrajectoryPilotConfig::from_json(
        c["trajectory_pilot"], meta_file + " (configuration.trajectory_pilot)");
    r = run(TrajectoryPilot(tc, cfg.track_map, cfg.limits, pid_pilot()));
  } else if (controller == "policy" || controller == "ppo") {
    PolicyControllerConfig pc;
    pc.hover_throttle = hover;
    const MlpPolicy policy = MlpPolicy::from_json(c.at("weights").get<std::string>());
    r = run(PolicyController(policy, pc, cfg.track_map));
  } else {
    throw std::runtime_error(meta_file +
                             ": field 'configuration.controller': expected \"pid\", \"trajectory\", "
                             "\"policy\" or \"ppo\", got \"" +
                             controller + "\"");
  }
  std::printf(
      "pipeline: full (%s, square PnP, SAMD, IGPP, state machine, %s) on "
      "the logged frames, telemetry and IMU samples\n%s\n",
      perception.detector == "learned" ? "GateNet boxes and corners" : "colour detector, corner model",
      c.value("controller", "?").c_str(), r.summary().c_str());
  if (!o.csv.empty()) {
    std::ofstream csv(o.csv);
    csv.precision(17);
    csv << "line,seq,frame_id,logged_state,replayed_state,max_abs_diff\n";
    for (const auto& l : r.lines) {
      csv << l.line << ',' << l.seq << ',' << l.frame_id << ',' << to_string(l.logged_state) << ','
          << to_string(l.replayed_state) << ',' << l.max_abs_diff() << '\n';
    }
  }
  return r.identical() ? 0 : 3;
}

}  // namespace racetick::race_sim
