// race_sim: flies a track in racetick::sim with the whole race loop — renderer -> detector ->
// keypoints -> square PnP -> SAMD -> IGPP -> state machine (RaceTick) -> PID pilot or policy ->
// simulated flight controller — and prints gates, collisions, lap time and the per-stage latency
// (p50/p99/max). The run log (ticks.jsonl + frames/*.png + meta.json, docs/logging.md) is written by
// the AsyncLogger as RaceTick's Logger policy (harness::SimRaceLogger adds the simulator's ground truth);
// the logger's counters are printed at the end (exit 4 if anything was not written).
// `--pipeline truth` swaps perception and fusion for ground truth (controller tuning). `--seeds N`
// flies N seeds and prints the success rate and median lap time. `--replay RUN` re-runs the vision
// pipeline on a logged run's frames, telemetry and IMU samples and diffs the commands.
//
//   race_sim [--track NAME|PATH] [--controller pid|ppo] [--look vq1|vq2] [--seed S] [--seeds N]
//            [--out DIR] [--weights PATH] [--pilot-config PATH] [--pipeline vision|truth]
//            [--no-frames] [--no-log] [--max-time S] [--trace CSV] [--quiet] [--no-map]
//            [--telemetry vq1|vq2]   (default: as --look; vq2 strips position and velocity)
//   race_sim --replay RUN [--csv FILE]
// By default the track is also the race loop's map prior (RaceTickConfig::track_map): each next
// gate starts from the map; `--no-map` flies on vision alone.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/harness/sim_race_logger.hpp"
#include "racetick/log/replay.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "racetick/version.hpp"

namespace fs = std::filesystem;
using namespace racetick;
using nlohmann::json;

namespace {

struct Options {
  std::string track = "circuit";
  std::string controller = "pid";
  std::string look = "vq1";
  std::string telemetry;  ///< vq1 (position + velocity) or vq2 (IMU only); empty: as the look
  std::string pipeline = "vision";
  bool map = true;
  std::uint64_t seed = 1;
  int seeds = 1;
  std::string out;
  std::string weights = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  std::string pilot_config = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
  bool frames = true;
  bool log = true;
  bool quiet = false;
  double max_time_s = 120.0;
  std::string trace;   ///< CSV of the flight (one row per tick), for tuning
  std::string replay;  ///< a run directory to replay instead of flying
  std::string csv;     ///< --replay: per-tick diffs
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr
      << "race_sim: " << why << "\n"
      << "usage: race_sim [--track NAME|PATH] [--controller pid|ppo] [--look vq1|vq2] [--seed S]\n"
      << "                [--seeds N] [--out DIR] [--weights PATH] [--pilot-config PATH]\n"
      << "                [--pipeline vision|truth] [--no-frames] [--no-log] [--max-time S] [--trace CSV]\n"
      << "                [--quiet] [--no-map] [--telemetry vq1|vq2]\n"
      << "       race_sim --replay RUN [--csv FILE]   (re-run the vision pipeline on a logged run, diff)\n";
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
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
      if (o.controller != "pid" && o.controller != "ppo") usage("--controller must be pid or ppo");
    } else if (a == "--look") {
      o.look = value();
    } else if (a == "--telemetry") {
      o.telemetry = value();
      if (o.telemetry != "vq1" && o.telemetry != "vq2") usage("--telemetry must be vq1 or vq2");
      if (o.look != "vq1" && o.look != "vq2") usage("--look must be vq1 or vq2");
    } else if (a == "--pipeline") {
      o.pipeline = value();
      if (o.pipeline != "vision" && o.pipeline != "truth") usage("--pipeline must be vision or truth");
    } else if (a == "--seed") {
      o.seed = std::stoull(value());
    } else if (a == "--seeds") {
      o.seeds = std::max(1, std::stoi(value()));
    } else if (a == "--out") {
      o.out = value();
    } else if (a == "--weights") {
      o.weights = value();
    } else if (a == "--pilot-config") {
      o.pilot_config = value();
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
    } else if (a == "--max-time") {
      o.max_time_s = std::stod(value());
    } else if (a == "-h" || a == "--help") {
      usage("help");
    } else {
      usage("unknown option " + a);
    }
  }
  return o;
}

std::string track_path(const std::string& t) {
  if (fs::exists(t)) return t;
  const std::string p = std::string(RACETICK_DATA_DIR) + "/tracks/" + t + ".json";
  if (fs::exists(p)) return p;
  throw std::runtime_error("race_sim: no track '" + t + "' (neither a file nor data/tracks/" + t + ".json)");
}

/// What the run log of the first race did (printed after the race).
struct LogReport {
  bool written = false;
  std::string dir;
  std::int64_t ticks = 0;              ///< ticks the race ran
  std::uint64_t ticks_rejected = 0;    ///< RaceTick::log_rejections (submit returned false)
  std::uint64_t extras_truncated = 0;  ///< ticks whose truth did not fit (never expected)
  double waited_s = 0.0;               ///< simulated time paused for the logger to catch up
  double shutdown_s = 0.0;
  LogCounters counters;
};

template <class Tick>
harness::RaceResult fly(const Options& o, sim::Simulator& simulator, Tick& tick, LogReport& report) {
  constexpr bool logging =
      std::is_same_v<std::remove_reference_t<decltype(tick.logger())>, harness::SimRaceLogger>;
  harness::RaceRunOptions ro;
  ro.max_time_s = o.max_time_s;
  ro.vq1_telemetry = (o.telemetry.empty() ? o.look : o.telemetry) == "vq1";
  std::ofstream trace;
  if (!o.trace.empty()) {
    trace.open(o.trace);
    trace << "t,state,n,e,d,vn,ve,vd,roll_deg,pitch_deg,yaw_deg,fused_valid,gx,gy,gz,thr,cr,cp,cy,sim_gates,"
             "collisions,n_det,target,corners,pnp\n";
  }
  ro.on_tick = [&](const sim::SimStep& s, const TickRecord& r) {
    // Between ticks: the simulator owns time, so it lets the logger's encoders catch up rather than
    // spool or drop frames (a race simulated ~30x faster than real time would otherwise outrun them).
    if constexpr (logging) report.waited_s += tick.logger().wait_for_backlog_below();
    if (trace.is_open()) {
      const Eigen::Vector3d e =
          s.state.q_wb.toRotationMatrix().eulerAngles(2, 1, 0) * 180.0 / 3.14159265358979;
      const auto& p = s.state.p_world_ned_m;
      const auto& v = s.state.v_world_ned_mps;
      trace << s.t_s << "," << to_string(r.state) << "," << p.x() << "," << p.y() << "," << p.z() << ","
            << v.x() << "," << v.y() << "," << v.z() << "," << e.z() << "," << e.y() << "," << e.x() << ","
            << r.fused.valid << "," << r.fused.p_body_gate_m.x() << "," << r.fused.p_body_gate_m.y() << ","
            << r.fused.p_body_gate_m.z() << "," << r.command.throttle << "," << r.command.roll << ","
            << r.command.pitch << "," << r.command.yaw << "," << s.gates_passed << "," << s.collisions << ","
            << r.detections.size() << "," << (r.target_index ? static_cast<int>(*r.target_index) : -1) << ","
            << r.corners.has_value() << "," << r.pnp_pose.has_value() << "\n";
    }
  };
  harness::RaceResult res = harness::run_race(simulator, tick, ro);
  if constexpr (logging) {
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

/// Facts meta.json records about this race, so that `race_sim --replay` rebuilds the same loop.
json host_facts(const Options& o, const std::string& track_file, std::uint64_t seed, double pilot_hover) {
  return json{{"host", "race_sim"},
              {"track", track_file},
              {"controller", o.controller},
              {"look", o.look},
              {"telemetry", o.telemetry.empty() ? o.look : o.telemetry},
              {"pipeline", o.pipeline},
              {"use_track_map", o.map},
              {"seed", seed},
              {"pilot_config", o.pilot_config},
              {"weights", o.weights},
              {"pilot_hover_throttle", pilot_hover},
              {"max_time_s", o.max_time_s},
              {"frames", o.frames}};
}

template <class Controller>
harness::RaceResult run_one(const Options& o, const sim::Track& track, const std::string& track_file,
                            std::uint64_t seed, Controller controller, double pilot_hover, bool write_log,
                            const std::string& out_dir, LogReport& report) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render.look = o.look == "vq2" ? sim::Look::vq2 : sim::Look::vq1;
  sc.render_frames = o.pipeline == "vision" || (write_log && o.frames);
  sim::Simulator simulator(sc, track);
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator, o.map);
  auto logger = [&] {
    report.dir = fs::absolute(out_dir).string();
    return harness::SimRaceLogger(
        harness::sim_logger_config(
            out_dir, harness::sim_run_meta(simulator, cfg, host_facts(o, track_file, seed, pilot_hover))),
        &simulator, o.frames);
  };
  if (o.pipeline == "vision") {
    if (write_log) {
      harness::VisionRaceTick<Controller, harness::SimRaceLogger> tick(
          cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(), std::move(controller),
          SamdDepthRefiner(), logger());
      return fly(o, simulator, tick, report);
    }
    harness::VisionRaceTick<Controller> tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(),
                                             IgppFuser(), std::move(controller), SamdDepthRefiner());
    return fly(o, simulator, tick, report);
  }
  harness::TruthSource truth{&simulator};
  if (write_log) {
    harness::TruthRaceTick<Controller, SquarePnpSolver, harness::SimRaceLogger> tick(
        cfg, harness::TruthDetector(&truth), harness::TruthKeypoints(&truth), SquarePnpSolver(),
        harness::TruthFuser(&truth), std::move(controller), NullDepthRefiner(), logger());
    return fly(o, simulator, tick, report);
  }
  harness::TruthRaceTick<Controller> tick(cfg, harness::TruthDetector(&truth),
                                          harness::TruthKeypoints(&truth), SquarePnpSolver(),
                                          harness::TruthFuser(&truth), std::move(controller));
  return fly(o, simulator, tick, report);
}

/// The logger's counters after shutdown, and a loud warning for anything not written.
bool print_log_report(const LogReport& r) {
  const LogCounters& c = r.counters;
  std::printf("run log: %s\n", r.dir.c_str());
  std::printf(
      "  logger: %llu ticks -> %llu lines (%llu write errors), %llu ticks dropped, %llu rejected; frames: "
      "%llu submitted, %llu PNG, %llu spooled raw (%llu converted to PNG), %llu dropped; %llu dropout "
      "records; queue high-water %llu, frame buffers high-water %llu/%llu; paused %.2f s for the "
      "logger, shutdown %.2f s\n",
      static_cast<unsigned long long>(r.ticks), static_cast<unsigned long long>(c.lines_written),
      static_cast<unsigned long long>(c.line_write_errors), static_cast<unsigned long long>(c.ticks_dropped),
      static_cast<unsigned long long>(r.ticks_rejected), static_cast<unsigned long long>(c.frames_submitted),
      static_cast<unsigned long long>(c.frames_png), static_cast<unsigned long long>(c.frames_spooled),
      static_cast<unsigned long long>(c.frames_converted), static_cast<unsigned long long>(c.frames_dropped),
      static_cast<unsigned long long>(c.dropout_records), static_cast<unsigned long long>(c.queue_high_water),
      static_cast<unsigned long long>(c.frame_buffers_high_water),
      static_cast<unsigned long long>(c.frame_buffers), r.waited_s, r.shutdown_s);
  const bool complete = c.lines_written == static_cast<std::uint64_t>(r.ticks) && c.ticks_dropped == 0 &&
                        c.frames_dropped == 0 && c.line_write_errors == 0 && r.extras_truncated == 0 &&
                        c.extras_dropped == 0;
  if (!complete) {
    std::printf(
        "  WARNING: the log is not complete: %lld of %lld ticks have no line, %llu frames were not written, "
        "%llu truth extras did not fit (every gap is a dropout record in ticks.jsonl)\n",
        static_cast<long long>(r.ticks) - static_cast<long long>(c.lines_written),
        static_cast<long long>(r.ticks), static_cast<unsigned long long>(c.frames_dropped),
        static_cast<unsigned long long>(r.extras_truncated + c.extras_dropped));
  }
  return complete;
}

/// A re-used run directory must not keep a previous run's lines or frames (ticks.jsonl is appended to).
void clear_run_dir(const std::string& dir) {
  for (const char* f : {"ticks.jsonl", "meta.json", "summary.json"}) fs::remove(fs::path(dir) / f);
  fs::remove_all(fs::path(dir) / "frames");
}

/// Full-pipeline replay of a race_sim run: the same detector, corner model, PnP, SAMD, IGPP, state
/// machine and controller, rebuilt from meta.json, on the logged frames, telemetry and IMU samples.
int replay_run(const Options& o) {
  const RunLog log = read_run(o.replay, ReadOptions{true, false});
  if (!log.ok()) {
    std::cerr << log.report();
    return 1;
  }
  const std::string meta_file = o.replay + "/meta.json";
  if (!log.meta.contains("configuration") || log.meta["configuration"].value("host", "") != "race_sim")
    throw std::runtime_error(meta_file + ": field 'configuration.host': expected \"race_sim\"");
  const json& c = log.meta["configuration"];
  if (c.value("pipeline", "") != "vision" || !c.value("frames", false)) {
    throw std::runtime_error(meta_file +
                             ": field 'configuration.pipeline'/'frames': expected a vision run with frames "
                             "(a truth-fed run needs the simulator; `racetick_log replay` replays its "
                             "decisions)");
  }
  const RaceTickConfig cfg = race_config_from_meta(log.meta);
  const double hover = c.value("pilot_hover_throttle", sim::QuadParams{}.hover_throttle());
  auto run = [&](auto controller) {
    harness::VisionRaceTick<decltype(controller)> tick(cfg, ColorGateDetector(), GateCornerModel(),
                                                       SquarePnpSolver(), IgppFuser(), std::move(controller),
                                                       SamdDepthRefiner());
    return replay(log, tick);
  };
  ReplayResult r;
  if (c.value("controller", "") == "pid") {
    PidPilotConfig pc = PidPilotConfig::from_json(c.at("pilot_config").get<std::string>());
    pc.hover_throttle = hover;
    r = run(PidPilot(pc));
  } else {
    PolicyControllerConfig pc;
    pc.hover_throttle = hover;
    const MlpPolicy policy = MlpPolicy::from_json(c.at("weights").get<std::string>());
    r = run(PolicyController(policy, pc));
  }
  std::printf(
      "pipeline: full (colour detector, corner model, square PnP, SAMD, IGPP, state machine, %s) on "
      "the logged frames, telemetry and IMU samples\n%s\n",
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

void print_result(const harness::RaceResult& r, std::uint64_t seed) {
  std::printf("seed %llu: gates %d/%d (state machine %d), collisions %d, ",
              static_cast<unsigned long long>(seed), r.gates_passed, r.gates_total, r.state_machine_passes,
              r.collisions);
  if (r.finished) {
    std::printf("race %.2f s (lap %.2f s)", r.race_time_s, r.lap_time_s);
  } else {
    std::printf("not finished%s", r.timed_out ? " (timeout)" : "");
  }
  std::printf(", %s\n", r.success ? "SUCCESS" : "FAIL");
}

void print_states(const harness::RaceResult& r) {
  std::printf("states:");
  for (RaceState s : r.state_sequence) std::printf(" %s", to_string(s));
  std::printf("\n");
}

void print_latency(const harness::RaceResult& r) {
  std::printf("%-11s %8s %10s %10s %10s %10s\n", "stage", "samples", "p50 ms", "p99 ms", "max ms",
              "budget ms");
  for (std::size_t s = 0; s < stage_count; ++s) {
    const auto& l = r.latency[s];
    if (l.samples == 0) continue;
    std::printf("%-11s %8zu %10.3f %10.3f %10.3f %10.3f\n", stage_names[s], l.samples, l.p50_s * 1e3,
                l.p99_s * 1e3, l.max_s * 1e3, stage_budgets_s[s] * 1e3);
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    const std::string track_file = track_path(o.track);
    const sim::Track track = racetick::load_track_map(track_file);
    PidPilotConfig pilot_cfg = PidPilotConfig::from_json(o.pilot_config);
    std::optional<MlpPolicy> policy;
    if (o.controller == "ppo") policy.emplace(MlpPolicy::from_json(o.weights));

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
      if (write_log) clear_run_dir(out_dir);
      harness::RaceResult r;
      LogReport log_report;
      {
        // Hover throttle comes from the simulated vehicle, not from the config's default.
        const double hover = sim::QuadParams{}.hover_throttle();
        if (o.controller == "pid") {
          PidPilotConfig c = pilot_cfg;
          c.hover_throttle = hover;
          r = run_one(o, track, track_file, seed, PidPilot(c), hover, write_log, out_dir, log_report);
        } else {
          PolicyControllerConfig pc;
          pc.hover_throttle = hover;
          r = run_one(o, track, track_file, seed, PolicyController(*policy, pc), hover, write_log, out_dir,
                      log_report);
        }
      }
      print_result(r, seed);
      if (k == 0 && !o.quiet) {
        print_states(r);
        print_latency(r);
      }
      if (log_report.written && !print_log_report(log_report)) log_incomplete = true;
      if (r.success) {
        ++successes;
        lap_times.push_back(r.lap_time_s);
      }
    }
    if (o.seeds > 1) {
      std::sort(lap_times.begin(), lap_times.end());
      const double median = lap_times.empty() ? -1.0 : lap_times[lap_times.size() / 2];
      const sim::PointMassBound b = sim::point_mass_bound(track, sim::QuadParams{});
      const double bound_lap = b.t_min_s / std::max(1, track.laps);
      std::printf(
          "track %s, controller %s, look %s, telemetry %s, pipeline %s%s: success %d/%d, median lap %.2f s, "
          "point-mass "
          "bound %.2f s/lap (L %.1f m/lap, v_max %.1f m/s, a_max %.1f m/s^2), ratio %.2f\n",
          track.name.c_str(), o.controller.c_str(), o.look.c_str(),
          (o.telemetry.empty() ? o.look : o.telemetry).c_str(), o.pipeline.c_str(),
          o.map ? " + map prior" : "", successes, o.seeds, median, bound_lap,
          b.path_length_m / std::max(1, track.laps), b.v_max_mps, b.a_max_mps2,
          median > 0.0 ? median / bound_lap : -1.0);
    }
    return log_incomplete ? 4 : 0;
  } catch (const std::exception& e) {
    std::cerr << "race_sim: " << e.what() << "\n";
    return 1;
  }
}
