#include "race.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <type_traits>

#include "options.hpp"
#include "race_tick.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/harness/sim_race_logger.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "report.hpp"
#include "trace_csv.hpp"

namespace racetick::race_sim {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// Facts meta.json records about this race, so that `race_sim --replay` rebuilds the same loop.
json host_facts(const Options& o, const std::string& track_file, std::uint64_t seed, double pilot_hover) {
  return json{{"host", "race_sim"},
              {"track", track_file},
              {"controller", o.controller},
              {"look", o.look},
              {"telemetry", o.telemetry_or_look()},
              {"pipeline", o.pipeline},
              {"detector", o.detector_or_look()},
              {"model", o.detector_or_look() == "learned" ? o.model : std::string()},
              {"gate_confidence", o.gate_confidence},
              {"gate_min_box_px", o.gate_min_box_px},
              {"gate_duplicate_ratio", o.gate_duplicate_ratio},
              {"gate_corner_refinement", front_face_refinement},
              {"selector_after_pass", o.selector_after_pass},
              {"use_track_map", o.map},
              {"seed", seed},
              {"pilot_config", o.pilot_config},
              {"weights", o.weights},
              {"pilot_hover_throttle", pilot_hover},
              {"max_time_s", o.max_time_s},
              {"frames", o.frames}};
}

/// What only some races record (so that the others' meta.json stays as it was).
json host_facts(const Options& o, const std::string& track_file, std::uint64_t seed, double pilot_hover,
                const Controllers& controllers, const std::optional<EskfEstimator>& eskf,
                const std::string& eskf_file) {
  json j = host_facts(o, track_file, seed, pilot_hover);
  // The state estimator as flown (its drag and noise come from the airframe), for --replay.
  if (eskf) {
    j["eskf"] = config_to_json(eskf->config());
    if (!eskf_file.empty()) j["eskf_config_file"] = eskf_file;
  }
  if (o.controller == "trajectory") {
    j["trajectory_config"] = o.trajectory_config;
    j["trajectory_pilot"] = controllers.trajectory.to_json();
  }
  if (!o.vehicle.empty()) j["vehicle"] = o.vehicle;
  if (o.host) {
    j["sim_config_file"] = o.sim_config;
    j["sim_config"] = config_to_json(*o.host);
  }
  return j;
}

template <class Tick>
harness::RaceResult fly(const Options& o, sim::Simulator& simulator, Tick& tick, LogReport& report) {
  constexpr bool logging =
      std::is_same_v<std::remove_reference_t<decltype(tick.logger())>, harness::SimRaceLogger>;
  harness::RaceRunOptions ro;
  ro.max_time_s = o.max_time_s;
  ro.vq1_telemetry = o.telemetry_or_look() == "vq1";
  if (o.host && o.host->transport.dropped_frame_probability > 0.0) {
    ro.drop = [seed = simulator.config().seed, p = o.host->transport.dropped_frame_probability](
                  std::int64_t frame_id, const sim::SimStep&) {
      return sim::frame_dropped(seed, frame_id, p);
    };
  }
  TraceCsv trace(o.trace, o.telemetry_or_look() == "vq2");
  constexpr bool trajectory_pilot =
      std::is_same_v<std::remove_cvref_t<decltype(tick.controller())>, TrajectoryPilot>;
  PilotTraceCsv pilot_trace(trajectory_pilot ? o.trace : "");
  ro.on_tick = [&](const sim::SimStep& s, const TickRecord& r) {
    // Between ticks: the simulator owns time, so it lets the logger's encoders catch up rather than
    // spool or drop frames (a race simulated ~30x faster than real time would otherwise outrun them).
    if constexpr (logging) report.waited_s += tick.logger().wait_for_backlog_below();
    trace.write(s, r);
    if constexpr (trajectory_pilot) pilot_trace.write(s.t_s, tick.controller().debug());
  };
  harness::RaceResult res = harness::run_race(simulator, tick, ro);
  if constexpr (logging) {
    if (!tick.logger().logging()) {  // the race flew without a log: say why
      report.error = tick.logger().error();
      report.ticks = res.frames;
      report.ticks_rejected = tick.log_rejections();
      return res;
    }
    const auto t0 = std::chrono::steady_clock::now();
    tick.logger().logger().shutdown();  // drains every accepted line and frame, writes summary.json
    report.shutdown_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report.written = true;
    report.ticks = res.frames;
    report.ticks_rejected = tick.log_rejections();
    report.extras_truncated = tick.logger().extras_truncated();
    report.counters = tick.logger().logger().counters();
    // The budget monitor's per-stage histograms and overrun counters, beside the per-tick latency
    // of ticks.jsonl (docs/logging.md).
    std::ofstream(fs::path(report.dir) / "budget.json")
        << budget_monitor_json(tick.budget_monitor(), true).dump(2) << "\n";
  }
  return res;
}

template <class Controller>
harness::RaceResult fly_with(const Options& o, const sim::Track& track, const sim::Track& map_given,
                             const std::string& track_file, std::uint64_t seed, Controller controller,
                             double pilot_hover, bool write_log, const std::string& out_dir,
                             LogReport& report, const Controllers& controllers) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.quad = controllers.vehicle.quad;
  sc.limits = controllers.vehicle.limits;
  sc.render.look = o.look == "vq2" ? sim::Look::vq2 : sim::Look::vq1;
  sc.render_frames = o.pipeline == "vision" || (write_log && o.frames);
  const bool imu_only = o.telemetry_or_look() == "vq2";
  if (o.host) {
    sim::apply_host_config(*o.host, sc);
  } else if (imu_only) {
    // The VQ2 host: accelerometer and gyro at ~55 Hz, nothing else; a camera that repeats frames.
    sc.telemetry = sim::TelemetryProfile::vq2;
    sc.imu_rate_hz = o.imu_rate_hz;
    sc.repeated_frame_probability = o.repeated_frames;
  }
  sim::Simulator simulator(sc, track);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator, o.map);
  if constexpr (std::is_same_v<Controller, TrajectoryPilot>)
    harness::fit_to_trajectory_pilot(cfg, controllers.trajectory);
  if (o.host) {
    // What the library is told, which the host config may make differ from what is flown.
    cfg.camera = o.host->camera_told.camera();
    if (o.map) cfg.track_map = map_given;
  }
  const harness::TruthSource truth{&simulator};
  std::optional<EskfEstimator> eskf;
  const std::string eskf_file = imu_only ? o.eskf_config_or_sidecar() : std::string();
  if (!imu_only && !o.eskf_config.empty())
    throw std::runtime_error(
        "--eskf-config " + o.eskf_config +
        ": the state estimator runs on VQ2 telemetry only (--telemetry vq2, or --look vq2)");
  if (imu_only) {
    EskfConfig eskf_config = harness::eskf_config_for(simulator);
    if (!eskf_file.empty())
      config_from_json(json_fields::load_file(eskf_file), eskf_file, "", eskf_config, /*strict=*/true);
    eskf.emplace(eskf_config, cfg.track_map);
  }
  auto fly_tick = [&](auto& tick) { return fly(o, simulator, tick, report); };
  const PerceptionChoice perception{
      o.detector_or_look(),
      {.model_path = o.model,
       .confidence_threshold = o.gate_confidence,
       .min_box_px = o.gate_min_box_px,
       .duplicate_size_ratio = o.gate_duplicate_ratio},
      {.track_vouches_after_pass = o.selector_after_pass == selector_after_pass_track}};
  if (!write_log)
    return with_race_tick(o.pipeline, cfg, &truth, std::move(controller), NullLogger(), eskf, perception,
                          fly_tick);
  report.dir = fs::absolute(out_dir).string();
  AsyncLoggerConfig log_config = harness::sim_logger_config(
      out_dir,
      harness::sim_run_meta(simulator, cfg,
                            host_facts(o, track_file, seed, pilot_hover, controllers, eskf, eskf_file)));
  // A re-used run directory must not keep a previous run's lines or frames (ticks.jsonl is appended to).
  log_config.existing_run = ExistingRun::overwrite;
  return with_race_tick(o.pipeline, cfg, &truth, std::move(controller),
                        harness::SimRaceLogger(std::move(log_config), &simulator, o.frames), eskf, perception,
                        fly_tick);
}

}  // namespace

harness::RaceResult fly_race(const Options& o, const sim::Track& track, const std::string& track_file,
                             std::uint64_t seed, const Controllers& controllers, bool write_log,
                             const std::string& out_dir, LogReport& report) {
  // Hover throttle comes from the simulated vehicle, not from the config's default.
  const double hover = controllers.vehicle.quad.hover_throttle();
  PidPilotConfig c = controllers.pilot;
  c.hover_throttle = hover;
  const sim::Track map_given = o.host ? sim::map_with_error(track, o.host->map_error) : track;
  auto fly_controller = [&](auto controller) {
    return fly_with(o, track, map_given, track_file, seed, std::move(controller), hover, write_log, out_dir,
                    report, controllers);
  };
  if (o.controller == "pid") return fly_controller(PidPilot(c));
  if (o.controller == "trajectory") {
    return fly_controller(TrajectoryPilot(controllers.trajectory,
                                          o.map ? std::optional<sim::Track>(map_given) : std::nullopt,
                                          controllers.vehicle.limits, PidPilot(c)));
  }
  PolicyControllerConfig pc;
  pc.hover_throttle = hover;
  // A policy whose gate source is the map needs it (the constructor says so when --no-map took it).
  return fly_controller(
      PolicyController(*controllers.policy, pc, o.map ? std::optional<TrackMap>(map_given) : std::nullopt));
}

TrajectoryVehicle trajectory_vehicle(const sim::QuadConfig& quad) {
  TrajectoryVehicle v;
  v.thrust_accel_max_mps2 = quad.max_thrust_n() / quad.mass_kg;
  v.mass_kg = quad.mass_kg;
  v.drag_linear = quad.drag_linear;
  v.drag_cubic = quad.drag_cubic;
  return v;
}

}  // namespace racetick::race_sim
