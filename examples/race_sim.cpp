// race_sim: flies a track in racetick::sim with the whole race loop — renderer -> detector ->
// keypoints -> square PnP -> SAMD -> IGPP -> state machine (RaceTick) -> PID pilot or policy ->
// simulated flight controller — writes the run log and prints gates, collisions, lap time and the
// per-stage latency (p50/p99/max). `--pipeline truth` swaps perception and fusion for ground truth
// (controller tuning). `--seeds N` flies N seeds and prints the success rate and median lap time.
//
//   race_sim [--track NAME|PATH] [--controller pid|ppo] [--look vq1|vq2] [--seed S] [--seeds N]
//            [--out DIR] [--weights PATH] [--pilot-config PATH] [--pipeline vision|truth]
//            [--no-frames] [--no-log] [--max-time S] [--trace CSV] [--quiet]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/sim/race_runner.hpp"
#include "racetick/version.hpp"

namespace fs = std::filesystem;
using namespace racetick;
using nlohmann::json;

namespace {

struct Options {
  std::string track = "circuit";
  std::string controller = "pid";
  std::string look = "vq1";
  std::string pipeline = "vision";
  std::uint64_t seed = 1;
  int seeds = 1;
  std::string out;
  std::string weights = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  std::string pilot_config = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
  bool frames = true;
  bool log = true;
  bool quiet = false;
  double max_time_s = 120.0;
  std::string trace;  ///< CSV of the flight (one row per tick), for tuning
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr
      << "race_sim: " << why << "\n"
      << "usage: race_sim [--track NAME|PATH] [--controller pid|ppo] [--look vq1|vq2] [--seed S]\n"
      << "                [--seeds N] [--out DIR] [--weights PATH] [--pilot-config PATH]\n"
      << "                [--pipeline vision|truth] [--no-frames] [--no-log] [--max-time S] [--trace CSV]\n"
      << "                [--quiet]\n";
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
    } else if (a == "--no-frames") {
      o.frames = false;
    } else if (a == "--no-log") {
      o.log = false;
    } else if (a == "--trace") {
      o.trace = value();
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

json vec(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

/// One tick as the seed's JSONL line plus extensions (sequence, mode, latency, fused estimate).
json tick_line(const TickRecord& r, const Camera& cam, const std::string& frame_path) {
  json dets = json::array();
  for (std::size_t i = 0; i < r.detections.size(); ++i) {
    const Detection& d = r.detections[i];
    json det{{"bbox", {d.bbox.cx, d.bbox.cy, d.bbox.w, d.bbox.h}}, {"conf", d.confidence}};
    if (d.gate_id >= 0) det["gate_id"] = d.gate_id;
    if (r.target_index && *r.target_index == i && r.corners) {
      json kp = json::array();
      for (const auto& px : r.corners->px) {
        kp.push_back(px.x() / cam.intrinsics.width_px);
        kp.push_back(px.y() / cam.intrinsics.height_px);
      }
      det["kp"] = kp;
    } else {
      det["kp"] = json::array();
    }
    dets.push_back(det);
  }
  json times = json::object();
  for (std::size_t s = 0; s < stage_count; ++s) {
    if (r.times.ran[s]) times[stage_names[s]] = r.times.seconds[s];
  }
  const auto& q = r.telemetry.q_wb;
  json line{{"t", r.t_s},
            {"frame_id", r.frame_id},
            {"detections", dets},
            {"gate_cam_m", r.gate_cam_m ? vec(*r.gate_cam_m) : json(nullptr)},
            {"telemetry",
             {{"q", {q.w(), q.x(), q.y(), q.z()}},
              {"omega", vec(r.telemetry.omega_frd_radps)},
              {"accel", vec(r.telemetry.accel_frd_mps2)}}},
            {"cmd",
             {{"throttle", r.command.throttle},
              {"roll", r.command.roll},
              {"pitch", r.command.pitch},
              {"yaw", r.command.yaw}}},
            {"state", to_string(r.state)},
            {"sequence", r.sequence},
            {"cmd_mode", to_string(r.command.mode)},
            {"latency_s", times},
            {"fused",
             {{"valid", r.fused.valid},
              {"p_body_gate_m", vec(r.fused.p_body_gate_m)},
              {"closing_rate_mps", r.fused.closing_rate_mps}}}};
  if (r.telemetry.p_world_ned_m) line["telemetry"]["p_world_ned_m"] = vec(*r.telemetry.p_world_ned_m);
  if (r.transition.gate_passed) line["gate_passed"] = true;
  line["frame"] = frame_path.empty() ? json(nullptr) : json(frame_path);
  return line;
}

/// Synchronous run-log writer (JSONL + PNG + meta.json), off the tick: it runs between ticks.
class RunLog {
 public:
  RunLog(const std::string& dir, bool frames, const json& meta) : dir_(dir), frames_(frames) {
    fs::remove_all(fs::path(dir_) / "frames");  // a re-used run directory must not keep stale frames
    fs::create_directories(fs::path(dir_) / "frames");
    ticks_.open(fs::path(dir_) / "ticks.jsonl");
    if (!ticks_) throw std::runtime_error("race_sim: cannot write " + dir_ + "/ticks.jsonl");
    std::ofstream(fs::path(dir_) / "meta.json") << meta.dump(2) << "\n";
  }
  void write(const sim::SimStep& step, const TickRecord& rec, const Camera& cam) {
    std::string frame_path;
    if (frames_ && !step.frame_bgr.empty()) {
      char name[32];
      std::snprintf(name, sizeof(name), "frames/%06lld.png", static_cast<long long>(step.frame_id));
      frame_path = name;
      if (!cv::imwrite((fs::path(dir_) / frame_path).string(), step.frame_bgr)) {
        frame_path = "write_failed";  // recorded, never silently missing
      }
    }
    ticks_ << tick_line(rec, cam, frame_path).dump() << "\n";
  }

 private:
  std::string dir_;
  bool frames_;
  std::ofstream ticks_;
};

json meta_for(const Options& o, const sim::Simulator& sim, const std::string& track_file,
              std::uint64_t seed) {
  const Camera& c = sim.config().camera;
  json T = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int k = 0; k < 4; ++k) row.push_back(c.T_body_cam.matrix()(r, k));
    T.push_back(row);
  }
  const std::time_t now = std::time(nullptr);
  char start[64];
  std::strftime(start, sizeof(start), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return json{{"camera",
               {{"width_px", c.intrinsics.width_px},
                {"height_px", c.intrinsics.height_px},
                {"fx_px", c.intrinsics.fx_px},
                {"fy_px", c.intrinsics.fy_px},
                {"cx_px", c.intrinsics.cx_px},
                {"cy_px", c.intrinsics.cy_px},
                {"distortion", c.intrinsics.distortion},
                {"rate_hz", c.rate_hz}}},
              {"T_body_cam", T},
              {"gate",
               {{"inner_size_m", sim.config().gate.inner_size_m},
                {"outer_size_m", sim.config().gate.outer_size_m},
                {"depth_m", sim.config().gate.depth_m}}},
              {"configuration",
               {{"track", track_file},
                {"controller", o.controller},
                {"look", o.look},
                {"pipeline", o.pipeline},
                {"seed", seed},
                {"hover_throttle", sim.hover_throttle()}}},
              {"library_version", RACETICK_VERSION_STRING},
              {"start_time", start}};
}

template <class Tick>
sim::RaceResult fly(const Options& o, sim::Simulator& simulator, Tick& tick, const std::string& track_file,
                    std::uint64_t seed, bool write_log, const std::string& out_dir) {
  std::optional<RunLog> log;
  if (write_log) log.emplace(out_dir, o.frames, meta_for(o, simulator, track_file, seed));
  sim::RaceRunOptions ro;
  ro.max_time_s = o.max_time_s;
  ro.vq1_telemetry = o.look == "vq1";
  const Camera cam = simulator.config().camera;
  std::ofstream trace;
  if (!o.trace.empty()) {
    trace.open(o.trace);
    trace << "t,state,n,e,d,vn,ve,vd,roll_deg,pitch_deg,yaw_deg,fused_valid,gx,gy,gz,thr,cr,cp,cy,sim_gates,"
             "collisions,n_det,target,corners,pnp\n";
  }
  ro.on_tick = [&](const sim::SimStep& s, const TickRecord& r) {
    if (log) log->write(s, r, cam);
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
  return sim::run_race(simulator, tick, ro);
}

template <class Controller>
sim::RaceResult run_one(const Options& o, const sim::Track& track, const std::string& track_file,
                        std::uint64_t seed, Controller controller, bool write_log,
                        const std::string& out_dir) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render.look = o.look == "vq2" ? sim::Look::vq2 : sim::Look::vq1;
  sc.render_frames = o.pipeline == "vision" || (write_log && o.frames);
  sim::Simulator simulator(sc, track);
  const RaceTickConfig cfg = sim::race_tick_config_for(simulator);
  if (o.pipeline == "vision") {
    sim::VisionRaceTick<Controller> tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(),
                                         IgppFuser(), std::move(controller), SamdDepthRefiner());
    return fly(o, simulator, tick, track_file, seed, write_log, out_dir);
  }
  sim::TruthSource truth{&simulator};
  sim::TruthRaceTick<Controller> tick(cfg, sim::TruthDetector(&truth), sim::TruthKeypoints(&truth),
                                      SquarePnpSolver(), sim::TruthFuser(&truth), std::move(controller));
  return fly(o, simulator, tick, track_file, seed, write_log, out_dir);
}

void print_result(const sim::RaceResult& r, std::uint64_t seed) {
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

void print_states(const sim::RaceResult& r) {
  std::printf("states:");
  for (RaceState s : r.state_sequence) std::printf(" %s", to_string(s));
  std::printf("\n");
}

void print_latency(const sim::RaceResult& r) {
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
    const sim::Track track = sim::Track::load(track_file);
    PidPilotConfig pilot_cfg = PidPilotConfig::from_json(o.pilot_config);
    std::optional<MlpPolicy> policy;
    if (o.controller == "ppo") policy.emplace(MlpPolicy::from_json(o.weights));

    std::vector<double> lap_times;
    int successes = 0;
    for (int k = 0; k < o.seeds; ++k) {
      const std::uint64_t seed = o.seed + static_cast<std::uint64_t>(k);
      const bool write_log = o.log && k == 0;
      const std::string out_dir =
          o.out.empty() ? "runs/race_" + track.name + "_" + o.controller + "_s" + std::to_string(seed)
                        : o.out;
      sim::RaceResult r;
      {
        // Hover throttle comes from the simulated vehicle, not from the config's default.
        const double hover = sim::QuadParams{}.hover_throttle();
        if (o.controller == "pid") {
          PidPilotConfig c = pilot_cfg;
          c.hover_throttle = hover;
          r = run_one(o, track, track_file, seed, PidPilot(c), write_log, out_dir);
        } else {
          PolicyControllerConfig pc;
          pc.hover_throttle = hover;
          r = run_one(o, track, track_file, seed, PolicyController(*policy, pc), write_log, out_dir);
        }
      }
      print_result(r, seed);
      if (k == 0 && !o.quiet) {
        print_states(r);
        print_latency(r);
        if (write_log)
          std::printf("run log: %s (ticks.jsonl, frames/, meta.json)\n", fs::absolute(out_dir).c_str());
      }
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
          "track %s, controller %s, look %s, pipeline %s: success %d/%d, median lap %.2f s, point-mass "
          "bound %.2f s/lap (L %.1f m/lap, v_max %.1f m/s, a_max %.1f m/s^2), ratio %.2f\n",
          track.name.c_str(), o.controller.c_str(), o.look.c_str(), o.pipeline.c_str(), successes, o.seeds,
          median, bound_lap, b.path_length_m / std::max(1, track.laps), b.v_max_mps, b.a_max_mps2,
          median > 0.0 ? median / bound_lap : -1.0);
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "race_sim: " << e.what() << "\n";
    return 1;
  }
}
