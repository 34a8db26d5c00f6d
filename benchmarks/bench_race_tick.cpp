// bench_race_tick: latency of every stage and of the whole RaceTick on racetick::sim frames, against
// the seed's stage budgets (core/stage.hpp), with the vision race's pipeline (harness::VisionRaceTick:
// colour detector, corner model, square PnP, SAMD, IGPP, continuity selector, PID pilot).
// Scenes: approaches to a gate at near (~3 m), mid (~8 m) and far (~20 m) range, vq1 and vq2 looks.
// Then alternatives side by side in the same run, as ratios to a reference: PnP methods, detection
// scale, PID vs policy controller, SAMD on/off. Progress goes to stderr, the tables to stdout.
//
//   bench_race_tick [--reps 10] [--frames 60] [--json out.json] [--check] [--check-targets]
//                   [--cpu N] [--rt] [--cv-threads 1] [--policy weights.json] [--pilot pid_pilot.json]
//                   [--race-frames 300] [--race-track circuit]
// --check: exit 1 if a stage's p99 (reference pipeline, all scenes) exceeds its seed budget.
// --check-targets: exit 1 if the targets are missed (total p99 <= 1 ms, every stage p99 <=
// a tenth of its budget). --cpu N pins the process to CPU N (sched_setaffinity); --rt runs it at
// SCHED_FIFO priority 10 so the other processes of a shared machine do not preempt the ticks (the
// way a flight computer runs its race loop); without it a loaded machine's p99 is the scheduler's.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#ifdef __linux__
#include <sched.h>
#include <sys/utsname.h>
#endif

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/racetick.hpp"
#include "racetick/runtime/budget_monitor.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/sim/track.hpp"
#include "racetick/version.hpp"

namespace {

using namespace racetick;
using json = nlohmann::json;
using SteadyClock = std::chrono::steady_clock;

double us(double s) {
  return 1e6 * s;
}

/// Under --rt: the kernel lets SCHED_FIFO tasks run 950 ms per second (sched_rt_runtime_us) and then
/// stalls them for 50 ms, which would show up as 50 ms maxima. Called between runs (never inside a
/// timed call), it sleeps 60 ms once 300 ms of work have passed, so the throttle never triggers.
bool g_realtime = false;
SteadyClock::time_point g_last_rest = SteadyClock::now();
void breathe() {
  if (!g_realtime) return;
  const auto now = SteadyClock::now();
  if (now - g_last_rest < std::chrono::milliseconds(300)) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  g_last_rest = SteadyClock::now();
}

template <class F>
double time_s(F&& f) {
  const auto t0 = SteadyClock::now();
  f();
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

// ---------------------------------------------------------------- options

struct Options {
  int reps = 10;
  int frames = 60;
  int race_frames = 300;
  std::string race_track = "circuit";
  std::string json_path;
  bool check = false;
  bool check_targets = false;
  int cpu = -1;
  int cv_threads = 1;
  bool realtime = false;
  std::string policy_path = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  std::string pilot_path = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
};

int parse_int(const std::string& option, const std::string& value) {
  try {
    std::size_t used = 0;
    const int v = std::stoi(value, &used);
    if (used == value.size()) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error("bench_race_tick: " + option + " expects an integer, got '" + value + "'");
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error("bench_race_tick: " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--reps") {
      o.reps = std::max(1, parse_int(a, next()));
    } else if (a == "--frames") {
      o.frames = std::max(4, parse_int(a, next()));
    } else if (a == "--race-frames") {
      o.race_frames = std::max(0, parse_int(a, next()));
    } else if (a == "--race-track") {
      o.race_track = next();
    } else if (a == "--json") {
      o.json_path = next();
    } else if (a == "--check") {
      o.check = true;
    } else if (a == "--check-targets") {
      o.check_targets = true;
    } else if (a == "--cpu") {
      o.cpu = parse_int(a, next());
    } else if (a == "--rt") {
      o.realtime = true;
    } else if (a == "--cv-threads") {
      o.cv_threads = parse_int(a, next());
    } else if (a == "--policy") {
      o.policy_path = next();
    } else if (a == "--pilot") {
      o.pilot_path = next();
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "bench_race_tick [--reps N] [--frames N] [--race-frames N] [--race-track NAME] [--json out.json]\n"
          "                [--check] [--check-targets]\n"
          "                [--cpu N] [--cv-threads N] [--policy weights.json] [--pilot pid_pilot.json]\n"
          "  --check          exit 1 if a stage's p99 exceeds its seed budget (reference pipeline)\n"
          "  --check-targets  exit 1 if total p99 > 1 ms or a stage's p99 > a tenth of its budget\n"
          "  --cpu N          pin the process to CPU N; --cv-threads N: OpenCV threads (default 1)\n"
          "  --rt             run at SCHED_FIFO priority 10 (root or CAP_SYS_NICE), as a race loop would\n");
      std::exit(0);
    } else {
      throw std::runtime_error("bench_race_tick: unknown option '" + a + "' (see --help)");
    }
  }
  return o;
}

void progress(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void progress(const char* fmt, ...) {
  std::fprintf(stderr, "[bench_race_tick] ");
  va_list args;
  va_start(args, fmt);
  std::vfprintf(stderr, fmt, args);
  va_end(args);
  std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

std::string machine_description() {
  std::string m = "unknown";
#ifdef __linux__
  utsname u{};
  if (uname(&u) == 0) m = std::string(u.sysname) + " " + u.release + " " + u.machine;
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      m += ", " + line.substr(line.find(':') + 2);
      break;
    }
  }
#endif
  return m;
}

/// The 1, 5 and 15 minute load averages (the machine is shared: they say how noisy the run was).
std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "unknown";
  return a + " " + b + " " + c;
}

// ---------------------------------------------------------------- scenes

/// One approach: frames rendered by racetick::sim with the telemetry and IMU samples a host would
/// pass with them, and the renderer's truth (to score detection and PnP accuracy).
struct Scene {
  std::string name;  ///< e.g. "near/vq1"
  sim::Look look = sim::Look::vq1;
  double range_m = 0.0;  ///< nominal range to the gate in the middle of the approach
  std::vector<cv::Mat> frames;
  std::vector<Telemetry> telemetry;
  std::vector<std::vector<ImuSample>> imu;  ///< samples since the previous frame (simulator rate)
  std::vector<sim::FrameTruth> truth;
  std::vector<int> target_gate_id;  ///< the gate the race flies next, per frame
};

/// The target gate 40 m north at 2 m height, facing north; a second one further on (background).
sim::Track bench_track() {
  sim::Track t;
  t.name = "bench";
  t.description = "bench_race_tick: a target gate and one behind it";
  sim::GateSpec g0;
  g0.id = 0;
  g0.p_world_ned_m = Eigen::Vector3d(40.0, 0.0, -2.0);
  sim::GateSpec g1;
  g1.id = 1;
  g1.p_world_ned_m = Eigen::Vector3d(70.0, 6.0, -2.0);
  g1.yaw_rad = 0.3;
  t.gates = {g0, g1};
  t.start_p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -2.0);
  return t;
}

/// A straight approach from 1.25 r to 0.75 r with a lateral and vertical weave, the nose-down pitch
/// of forward flight and attitude wobble: the pose changes every frame, as in flight.
Scene make_scene(const std::string& range_name, double range_m, sim::Look look, int n_frames,
                 const sim::SimConfig& sc, const sim::Track& track) {
  Scene s;
  s.name = range_name + "/" + (look == sim::Look::vq1 ? "vq1" : "vq2");
  s.look = look;
  s.range_m = range_m;
  sim::RenderOptions ro = sc.render;
  ro.look = look;
  sim::Renderer renderer(sc.camera, sc.gate, ro, 11);
  const double dt = 1.0 / sc.camera.rate_hz;
  const double r0 = 1.25 * range_m, r1 = 0.75 * range_m;
  const double duration_s = dt * (n_frames - 1);
  const double speed = (r0 - r1) / duration_s;
  const Eigen::Vector3d gate_p = track.gates[0].p_world_ned_m;
  const int imu_per_frame = std::max(1, static_cast<int>(std::lround(sc.imu_rate_hz / sc.camera.rate_hz)));
  const bool vq1 = look == sim::Look::vq1;
  for (int k = 0; k < n_frames; ++k) {
    const double t = k * dt;
    const double range = r0 - speed * t;
    const double lateral = 0.03 * range_m * std::sin(1.7 * t);
    const double vertical = 0.1 * std::sin(2.3 * t);
    const double yaw = 0.05 * std::sin(1.1 * t), pitch = -0.12 + 0.03 * std::sin(1.9 * t),
                 roll = 0.05 * std::sin(1.3 * t);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = gate_p + Eigen::Vector3d(-range, lateral, vertical);
    const Eigen::Vector3d omega(0.05 * 1.3 * std::cos(1.3 * t), 0.03 * 1.9 * std::cos(1.9 * t),
                                0.05 * 1.1 * std::cos(1.1 * t));
    cv::Mat bgr;
    s.truth.push_back(renderer.render(track, T, static_cast<std::uint64_t>(k), bgr, omega));
    s.target_gate_id.push_back(track.gates[0].id);
    s.frames.push_back(bgr);

    Telemetry tel;
    tel.t_s = t;
    tel.q_wb = q;
    tel.omega_frd_radps = omega;
    // Specific force of (nearly) unaccelerated flight: minus gravity, in the body frame.
    tel.accel_frd_mps2 = q.conjugate() * Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
    tel.altitude_m = -T.translation().z();
    if (vq1) {  // VQ2 telemetry has no position or velocity (as run_race strips them)
      tel.p_world_ned_m = T.translation();
      tel.v_world_ned_mps = Eigen::Vector3d(speed, 0.0, 0.0);
    }
    s.telemetry.push_back(tel);
    std::vector<ImuSample> imu;
    for (int i = imu_per_frame - 1; i >= 0; --i) {
      imu.push_back(ImuSample{t - i * dt / imu_per_frame, omega, tel.accel_frd_mps2, q});
    }
    s.imu.push_back(imu);
  }
  return s;
}

/// The frames of a race flown by the PID pilot on truth-fed perception (harness::TruthRaceTick: it
/// passes the gates), rendered in the given look: the views a race really produces (gates through
/// gates, passes at arm's length, turns). The vision pipeline is then timed on them open loop.
Scene race_scene(const std::string& track_name, sim::Look look, int n_frames, const PidPilotConfig& pilot) {
  Scene s;
  s.name = "race/" + std::string(look == sim::Look::vq1 ? "vq1" : "vq2");
  s.look = look;
  sim::SimConfig sc;
  sc.render.look = look;
  const sim::Track track =
      racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + track_name + ".json");
  sim::Simulator simulator(sc, track);
  harness::TruthSource truth{&simulator};
  PidPilotConfig pc = pilot;
  pc.hover_throttle = simulator.hover_throttle();
  harness::TruthRaceTick<PidPilot> tick(harness::race_tick_config_for(simulator),
                                        harness::TruthDetector(&truth), harness::TruthKeypoints(&truth),
                                        SquarePnpSolver(), harness::TruthFuser(&truth), PidPilot(pc));
  harness::RaceRunOptions ro;
  ro.max_time_s = (n_frames - 1) / sc.camera.rate_hz;
  double range_sum = 0.0;
  ro.on_tick = [&](const sim::SimStep& step, const TickRecord&) {
    if (static_cast<int>(s.frames.size()) >= n_frames) return;
    s.frames.push_back(step.frame_bgr.clone());
    Telemetry tel = step.telemetry;
    if (look != sim::Look::vq1) {
      tel.p_world_ned_m.reset();
      tel.v_world_ned_mps.reset();
    }
    s.telemetry.push_back(tel);
    s.imu.push_back(step.imu_since_last_frame);
    s.truth.push_back(step.truth);
    const auto next = static_cast<std::size_t>(step.next_gate_index) % track.gates.size();
    s.target_gate_id.push_back(track.gates[next].id);
    range_sum += (track.gates[next].p_world_ned_m - step.state.p_world_ned_m).norm();
  };
  harness::run_race(simulator, tick, ro);
  s.range_m = s.frames.empty() ? 0.0 : range_sum / static_cast<double>(s.frames.size());
  return s;
}

/// The truth of the target gate in frame k if all its corners are in front of the camera.
const sim::GateTruth* target_truth(const Scene& s, std::size_t k) {
  for (const auto& g : s.truth[k].gates) {
    if (g.gate_id == s.target_gate_id[k] && g.in_front) return &g;
  }
  return nullptr;
}

ImageView view_of(const cv::Mat& m, std::int64_t id, double t) {
  return ImageView{m.data, m.cols, m.rows, m.step[0], id, t};
}

// ---------------------------------------------------------------- whole-tick variants

/// One pipeline variant over all scenes: RaceTick's own BudgetMonitor per scene, outcome counts.
struct VariantResult {
  std::string name;
  std::string differs;  ///< the stage this variant changes (for the ratio table)
  BudgetMonitor all;
  std::map<std::string, BudgetMonitor> scenes;
  LatencyHistogram cold_first_tick;  ///< the first tick of each fresh RaceTick (warm-up; not in `all`)
  std::map<std::string, int> ticks, detected, posed, refined, controller_ran;
  std::map<std::string, std::map<std::string, int>> states;
};

/// Runs one scene on a fresh RaceTick: the first tick warms up (buffers are sized on first use; the
/// hot path does not allocate after that) and is kept apart; the rest feeds the variant's figures.
template <class TickT>
void run_scene(const Scene& s, TickT& tick, VariantResult& r) {
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    TickInput in;
    in.frame = view_of(s.frames[k], static_cast<std::int64_t>(k), s.telemetry[k].t_s);
    in.telemetry = s.telemetry[k];
    in.imu_since_last_frame = s.imu[k];
    const TickRecord rec = tick.tick(in);
    if (k == 0) {
      r.cold_first_tick.record(rec.times[Stage::total]);
      tick.budget_monitor().reset();
      continue;
    }
    ++r.ticks[s.name];
    r.detected[s.name] += rec.target_index ? 1 : 0;
    r.posed[s.name] += rec.pnp_pose ? 1 : 0;
    r.refined[s.name] += rec.depth_refined ? 1 : 0;
    r.controller_ran[s.name] += rec.times.ran[static_cast<std::size_t>(Stage::controller)] ? 1 : 0;
    ++r.states[s.name][to_string(rec.state)];
  }
  r.all.merge(tick.budget_monitor());
  r.scenes[s.name].merge(tick.budget_monitor());
}

struct Setup {
  RaceTickConfig tick_config;
  PidPilotConfig pilot;
  PolicyControllerConfig policy_config;
  MlpWeights policy_weights;
};

using PidTick = harness::VisionRaceTick<PidPilot>;
using PolicyTick = harness::VisionRaceTick<PolicyController>;
using NoSamdTick = RaceTick<ColorGateDetector, GateCornerModel, SquarePnpSolver, IgppFuser, PidPilot>;

/// A variant: a name, the stage it changes, and how to run one scene on a fresh RaceTick of it.
struct Variant {
  std::string name;
  std::string differs;
  std::function<void(const Scene&, VariantResult&)> run;
};

std::vector<Variant> make_variants(const Setup& su) {
  std::vector<Variant> v;
  v.push_back({"colour 0.5 + SAMD + PID (reference)", "total", [&su](const Scene& s, VariantResult& r) {
                 auto t = std::make_unique<PidTick>(su.tick_config, ColorGateDetector{}, GateCornerModel{},
                                                    SquarePnpSolver{}, IgppFuser{}, PidPilot(su.pilot),
                                                    SamdDepthRefiner{});
                 run_scene(s, *t, r);
               }});
  v.push_back({"policy controller (vq2_policy.json)", "controller", [&su](const Scene& s, VariantResult& r) {
                 auto t = std::make_unique<PolicyTick>(
                     su.tick_config, ColorGateDetector{}, GateCornerModel{}, SquarePnpSolver{}, IgppFuser{},
                     PolicyController(MlpPolicy(su.policy_weights), su.policy_config), SamdDepthRefiner{});
                 run_scene(s, *t, r);
               }});
  v.push_back({"SAMD off (PnP range only)", "samd", [&su](const Scene& s, VariantResult& r) {
                 auto t = std::make_unique<NoSamdTick>(su.tick_config, ColorGateDetector{}, GateCornerModel{},
                                                       SquarePnpSolver{}, IgppFuser{}, PidPilot(su.pilot));
                 run_scene(s, *t, r);
               }});
  v.push_back({"detection at scale 1.0", "detector", [&su](const Scene& s, VariantResult& r) {
                 ColorGateDetectorConfig dc;
                 dc.scale = 1.0;
                 auto t = std::make_unique<PidTick>(su.tick_config, ColorGateDetector(dc), GateCornerModel{},
                                                    SquarePnpSolver{}, IgppFuser{}, PidPilot(su.pilot),
                                                    SamdDepthRefiner{});
                 run_scene(s, *t, r);
               }});
  return v;
}

// ---------------------------------------------------------------- isolated alternatives

/// One alternative of an isolated comparison (same inputs, interleaved with the others so load on
/// the shared machine hits all of them alike).
struct Alternative {
  std::string name;
  LatencyHistogram h;
  int runs = 0;
  int ok = 0;            ///< useful outputs (a box on the true gate, a pose, a finite command)
  double err_sum = 0.0;  ///< PnP: sum of |range - true range| (m)
  double rot_err_sum = 0.0;
  int err_n = 0;
};

json alt_json(const Alternative& a, const Alternative& ref) {
  json j = histogram_summary_json(a.h);
  j["name"] = a.name;
  j["runs"] = a.runs;
  j["success_rate"] = a.runs > 0 ? static_cast<double>(a.ok) / a.runs : 0.0;
  if (a.err_n > 0) {
    j["mean_abs_range_error_m"] = a.err_sum / a.err_n;
    j["mean_rotation_error_deg"] = a.rot_err_sum / a.err_n;
  }
  j["p50_ratio"] = ref.h.p50() > 0.0 ? a.h.p50() / ref.h.p50() : 0.0;
  j["p99_ratio"] = ref.h.p99() > 0.0 ? a.h.p99() / ref.h.p99() : 0.0;
  return j;
}

/// Does one detection's box lie on the true gate (centre inside half the true box, similar size)?
bool on_gate(const Detection& d, const sim::GateTruth& g) {
  return std::abs(d.bbox.cx - g.bbox.cx) < 0.5 * g.bbox.w &&
         std::abs(d.bbox.cy - g.bbox.cy) < 0.5 * g.bbox.h && d.bbox.w > 0.5 * g.bbox.w &&
         d.bbox.w < 2.0 * g.bbox.w;
}

/// ColorGateDetector at the default half scale vs full resolution; success = a box on the target
/// gate, counted over frames where the target's opening is fully visible.
std::vector<Alternative> bench_detector(const std::vector<Scene>& scenes, int reps, json& per_scene) {
  const std::vector<double> scales{0.5, 1.0};
  std::vector<Alternative> alts;
  std::vector<ColorGateDetector> dets;
  for (double scale : scales) {
    ColorGateDetectorConfig c;
    c.scale = scale;
    dets.emplace_back(c);
    Alternative a;
    a.name = scale == 0.5 ? "scale 0.5 (default)" : "scale 1.0 (full 640x360)";
    alts.push_back(a);
  }
  std::map<std::string, std::vector<std::pair<int, int>>> scene_ok;  // per alternative: ok, visible
  for (int rep = 0; rep < reps; ++rep) {
    for (const Scene& s : scenes) {
      auto& so = scene_ok[s.name];
      so.resize(alts.size());
      for (std::size_t k = 0; k < s.frames.size(); ++k) {
        breathe();
        const sim::GateTruth* g = target_truth(s, k);
        const bool scored = g != nullptr && g->fully_visible;
        for (std::size_t i = 0; i < alts.size(); ++i) {
          Detections d;
          alts[i].h.record(
              time_s([&] { d = dets[i].detect(view_of(s.frames[k], static_cast<std::int64_t>(k), 0.0)); }));
          if (!scored) continue;
          ++alts[i].runs;
          ++so[i].second;
          for (const Detection& x : d) {
            if (on_gate(x, *g)) {
              ++alts[i].ok;
              ++so[i].first;
              break;
            }
          }
        }
      }
    }
  }
  per_scene = json::object();
  for (const auto& [name, v] : scene_ok) {
    json js = json::object();
    for (std::size_t i = 0; i < alts.size(); ++i) {
      js[alts[i].name] = v[i].second > 0 ? static_cast<double>(v[i].first) / v[i].second : 0.0;
    }
    per_scene[name] = js;
  }
  return alts;
}

/// PnP methods on the same corners (GateCornerModel on the true box of a fully visible target), the
/// library's fixed-size Eigen IPPE as the reference. Accuracy against the renderer's truth.
std::vector<Alternative> bench_pnp(const std::vector<Scene>& scenes, int reps, const Camera& camera,
                                   const GateModel& gate) {
  struct Case {
    GateCorners corners;
    double true_range_m;
    Eigen::Matrix3d R_true;
    std::size_t scene;
  };
  std::vector<Case> cases;
  GateCornerModel corner_model;
  for (std::size_t si = 0; si < scenes.size(); ++si) {
    const Scene& s = scenes[si];
    for (std::size_t k = 0; k < s.frames.size(); ++k) {
      const sim::GateTruth* g = target_truth(s, k);
      if (g == nullptr || !g->fully_visible) continue;
      const auto c = corner_model.locate(view_of(s.frames[k], static_cast<std::int64_t>(k), 0.0),
                                         Detection{g->bbox, 0.9, 0, -1});
      if (c && c->complete()) cases.push_back(Case{*c, g->p_cam_gate_m.norm(), g->R_cam_gate, si});
    }
  }
  const std::vector<PnpMethod> methods{PnpMethod::ippe_square_eigen, PnpMethod::ippe_square,
                                       PnpMethod::iterative, PnpMethod::sqpnp};
  std::vector<SquarePnpSolver> solvers;
  std::vector<Alternative> alts;
  for (PnpMethod m : methods) {
    SquarePnpConfig c;
    c.method = m;
    solvers.emplace_back(c);
    Alternative a;
    a.name = to_string(m);
    alts.push_back(a);
  }
  std::vector<std::optional<GatePose>> previous(methods.size());
  for (int rep = 0; rep < reps; ++rep) {
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
      const Case& cs = cases[ci];
      breathe();
      for (std::size_t i = 0; i < methods.size(); ++i) {
        if (ci == 0 || cases[ci - 1].scene != cs.scene) previous[i].reset();
        std::optional<GatePose> pose;
        const PoseQuery q{cs.corners, camera, gate, previous[i], 0.0};
        alts[i].h.record(time_s([&] { pose = solvers[i].solve(q); }));
        ++alts[i].runs;
        if (!pose) continue;
        ++alts[i].ok;
        previous[i] = pose;
        if (rep == 0) {
          alts[i].err_sum += std::abs(pose->range_m() - cs.true_range_m);
          const Eigen::AngleAxisd d(pose->R_cam_gate.transpose() * cs.R_true);
          alts[i].rot_err_sum += std::abs(d.angle()) * 180.0 / 3.14159265358979323846;
          ++alts[i].err_n;
        }
      }
    }
  }
  return alts;
}

/// PID pilot vs the policy controller on the same inputs: the fused estimate a perfect fuser would
/// give (from the renderer's truth) in APPROACH.
std::vector<Alternative> bench_controllers(const std::vector<Scene>& scenes, int reps, const Camera& camera,
                                           const Setup& su, const std::string& policy_name) {
  PidPilot pid(su.pilot);
  PolicyController policy(MlpPolicy(su.policy_weights), su.policy_config);
  std::vector<Alternative> alts(2);
  alts[0].name = "PID pilot (pid_pilot.json)";
  alts[1].name = "policy (" + policy_name + ")";
  Command last_pid{}, last_policy{};
  const std::optional<GateCorners> no_corners;
  for (int rep = 0; rep < reps; ++rep) {
    for (const Scene& s : scenes) {
      for (std::size_t k = 0; k < s.frames.size(); ++k) {
        breathe();
        const sim::GateTruth* g = target_truth(s, k);
        FusedGate fused;
        if (g != nullptr) {
          const Telemetry& tel = s.telemetry[k];
          fused.valid = true;
          fused.p_body_gate_m = camera.T_body_cam * g->p_cam_gate_m;
          fused.n_body_gate = camera.T_body_cam.linear() * g->R_cam_gate.col(2);
          const Eigen::Vector3d v_world =
              tel.v_world_ned_mps.value_or(Eigen::Vector3d(s.range_m * 0.25, 0, 0));
          fused.v_body_mps = tel.q_wb.conjugate() * v_world;
          fused.closing_rate_mps = fused.v_body_mps.x();
          fused.t_s = tel.t_s;
        }
        const ControlInput in_pid{s.telemetry[k], fused,    no_corners,
                                  camera,         last_pid, RaceState::approach,
                                  g != nullptr,   0,        1.0 / camera.rate_hz};
        alts[0].h.record(time_s([&] { last_pid = pid.compute(in_pid); }));
        ++alts[0].runs;
        alts[0].ok += std::isfinite(last_pid.throttle) ? 1 : 0;
        const ControlInput in_policy{s.telemetry[k], fused,       no_corners,
                                     camera,         last_policy, RaceState::approach,
                                     g != nullptr,   0,           1.0 / camera.rate_hz};
        alts[1].h.record(time_s([&] { last_policy = policy.compute(in_policy); }));
        ++alts[1].runs;
        alts[1].ok += std::isfinite(last_policy.throttle) ? 1 : 0;
      }
    }
  }
  return alts;
}

// ---------------------------------------------------------------- output

double target_of(std::size_t stage, const BudgetMonitor& m) {
  return static_cast<Stage>(stage) == Stage::total ? 1e-3 : 0.1 * m.budget_of(static_cast<Stage>(stage));
}

void print_stage_table(const BudgetMonitor& m) {
  std::printf("%-10s %6s %8s %8s %8s %9s %7s %9s %6s %8s\n", "stage", "runs", "p50_us", "p99_us", "max_us",
              "budget_us", "p99/bud", "target_us", "met", "overruns");
  for (std::size_t i = 0; i < stage_count; ++i) {
    const StageStats st = m.stats(static_cast<Stage>(i));
    const double target = target_of(i, m);
    std::printf("%-10s %6llu %8.1f %8.1f %8.1f %9.0f %7.3f %9.0f %6s %8llu\n", stage_names[i],
                static_cast<unsigned long long>(st.count), us(st.p50_s), us(st.p99_s), us(st.max_s),
                us(st.budget_s), st.budget_s > 0.0 ? st.p99_s / st.budget_s : 0.0, us(target),
                st.count == 0 ? "n/a" : (st.p99_s <= target ? "yes" : "NO"),
                static_cast<unsigned long long>(st.overruns));
  }
}

void print_alternatives(const char* title, const std::vector<Alternative>& alts, bool with_error) {
  std::printf("\n%s\n%-34s %6s %8s %8s %8s %9s %9s %8s%s\n", title, "alternative", "runs", "p50_us", "p99_us",
              "max_us", "p50_ratio", "p99_ratio", "success", with_error ? "  range_err_m  rot_err_deg" : "");
  const Alternative& ref = alts.front();
  for (const Alternative& a : alts) {
    std::printf("%-34s %6d %8.1f %8.1f %8.1f %9.2f %9.2f %7.1f%%", a.name.c_str(), a.runs, us(a.h.p50()),
                us(a.h.p99()), us(a.h.max()), ref.h.p50() > 0 ? a.h.p50() / ref.h.p50() : 0.0,
                ref.h.p99() > 0 ? a.h.p99() / ref.h.p99() : 0.0, a.runs ? 100.0 * a.ok / a.runs : 0.0);
    if (with_error && a.err_n > 0)
      std::printf("  %11.3f  %11.2f", a.err_sum / a.err_n, a.rot_err_sum / a.err_n);
    std::printf("\n");
  }
}

int sum(const std::map<std::string, int>& m) {
  int n = 0;
  for (const auto& kv : m) n += kv.second;
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options opt = parse(argc, argv);
#ifdef __linux__
    if (opt.cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(opt.cpu, &set);
      if (sched_setaffinity(0, sizeof(set), &set) != 0) {
        throw std::runtime_error("bench_race_tick: cannot pin to cpu " + std::to_string(opt.cpu));
      }
    }
    if (opt.realtime) {
      sched_param sp{};
      sp.sched_priority = 10;
      if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        throw std::runtime_error(
            "bench_race_tick: --rt: cannot switch to SCHED_FIFO (needs root or CAP_SYS_NICE)");
      }
      g_realtime = true;
    }
#endif
    // One core's worth of work: OpenCV's own thread pool off unless asked for (the race loop runs
    // on one worker thread; the other core belongs to the camera, IMU and logging threads).
    cv::setNumThreads(opt.cv_threads);
    const auto t_start = SteadyClock::now();
    const std::string load_start = load_average();

    // The vision race's configuration (race_sim --pipeline vision): the simulator's camera, gate,
    // limits and hover throttle, PID gains from pid_pilot.json, the shipped VQ2 policy weights.
    sim::SimConfig sc;
    sc.render_frames = false;
    const sim::Track track = bench_track();
    const sim::Simulator simulator(sc, track);
    Setup su;
    su.tick_config = harness::race_tick_config_for(simulator);
    // The race scenes come from a longer track: the state machine must not finish (DONE) early.
    su.tick_config.state.gate_count = 1000;
    su.pilot = PidPilotConfig::from_json(opt.pilot_path);
    su.pilot.hover_throttle = simulator.hover_throttle();
    su.policy_config.hover_throttle = simulator.hover_throttle();
    su.policy_weights = MlpWeights::from_json(opt.policy_path);
    PolicyController(MlpPolicy(su.policy_weights), su.policy_config);  // validates the layout now
    const Camera& camera = su.tick_config.camera;
    const std::string policy_name = opt.policy_path.substr(opt.policy_path.find_last_of('/') + 1);

    // 1. Scenes.
    std::vector<Scene> scenes;
    const std::vector<std::pair<std::string, double>> ranges{{"near", 3.0}, {"mid", 8.0}, {"far", 20.0}};
    for (sim::Look look : {sim::Look::vq1, sim::Look::vq2}) {
      for (const auto& [name, range] : ranges) {
        scenes.push_back(make_scene(name, range, look, opt.frames, sc, track));
        progress("rendered %s: %d frames, range %.2f .. %.2f m", scenes.back().name.c_str(), opt.frames,
                 1.25 * range, 0.75 * range);
      }
      if (opt.race_frames > 1) {
        scenes.push_back(race_scene(opt.race_track, look, opt.race_frames, su.pilot));
        progress("rendered %s: %zu frames of a truth-fed PID race on %s (mean range to the next gate %.1f m)",
                 scenes.back().name.c_str(), scenes.back().frames.size(), opt.race_track.c_str(),
                 scenes.back().range_m);
      }
    }

    // 2. Whole-tick variants, interleaved per scene so load on the shared machine hits them alike.
    const std::vector<Variant> variants = make_variants(su);
    std::vector<VariantResult> results(variants.size());
    for (std::size_t v = 0; v < variants.size(); ++v) {
      results[v].name = variants[v].name;
      results[v].differs = variants[v].differs;
    }
    for (int rep = 0; rep < opt.reps; ++rep) {
      for (const Scene& s : scenes) {
        for (std::size_t v = 0; v < variants.size(); ++v) {
          breathe();
          variants[v].run(s, results[v]);
        }
      }
      const LatencyHistogram& tot = results[0].all.histogram(Stage::total);
      progress(
          "pipeline rep %d/%d: %zu scenes x %zu variants; reference tick so far p50 %.0f us, p99 %.0f us",
          rep + 1, opt.reps, scenes.size(), variants.size(), us(tot.p50()), us(tot.p99()));
    }
    const VariantResult& ref = results[0];

    // 3. Isolated alternatives.
    progress("isolated: detector scale 0.5 vs 1.0");
    json det_per_scene;
    const auto det = bench_detector(scenes, opt.reps, det_per_scene);
    progress("isolated: PnP methods");
    const auto pnp = bench_pnp(scenes, std::max(1, opt.reps * 4), camera, su.tick_config.gate);
    progress("isolated: PID vs policy controller");
    const auto ctl = bench_controllers(scenes, std::max(1, opt.reps * 4), camera, su, policy_name);
    const std::string load_end = load_average();

    // 4. Tables.
    std::printf(
        "racetick %s bench_race_tick: %dx%d camera, %zu scenes (approaches %d frames, races %d frames of %s) "
        "x "
        "%d reps; the first tick of each run is warm-up, reported apart\n",
        RACETICK_VERSION_STRING, camera.intrinsics.width_px, camera.intrinsics.height_px, scenes.size(),
        opt.frames, opt.race_frames, opt.race_track.c_str(), opt.reps);
    std::printf("machine: %s, %u hardware threads, OpenCV threads %d, %s; load average %s (start) %s (end)\n",
                machine_description().c_str(), std::thread::hardware_concurrency(), cv::getNumThreads(),
                (opt.cpu >= 0 ? "pinned to cpu " + std::to_string(opt.cpu) : std::string("not pinned"))
                    .append(opt.realtime ? ", SCHED_FIFO 10" : ", SCHED_OTHER")
                    .c_str(),
                load_start.c_str(), load_end.c_str());
    std::printf("pipeline (reference): %s\n\n", variants[0].name.c_str());
    std::printf("%-9s %5s %8s %6s %7s %6s %8s %8s %8s  %s\n", "scene", "ticks", "detected", "posed",
                "refined", "cmd", "p50_us", "p99_us", "max_us", "states (ticks)");
    for (const Scene& s : scenes) {
      const int n = ref.ticks.at(s.name);
      const LatencyHistogram& h = ref.scenes.at(s.name).histogram(Stage::total);
      std::string states;
      for (const auto& [st, c] : ref.states.at(s.name)) states += st + ":" + std::to_string(c) + " ";
      auto pct = [n](const std::map<std::string, int>& m, const std::string& k) {
        return 100.0 * m.at(k) / std::max(1, n);
      };
      std::printf("%-9s %5d %7.0f%% %5.0f%% %6.0f%% %5.0f%% %8.1f %8.1f %8.1f  %s\n", s.name.c_str(), n,
                  pct(ref.detected, s.name), pct(ref.posed, s.name), pct(ref.refined, s.name),
                  pct(ref.controller_ran, s.name), us(h.p50()), us(h.p99()), us(h.max()), states.c_str());
    }
    std::printf(
        "\nPer stage, all scenes (RaceTick's BudgetMonitor; a stage counts the ticks it ran in; "
        "target = budget/10, total 1 ms):\n");
    print_stage_table(ref.all);
    std::printf("cold first tick (warm-up, %llu runs): p50 %.1f us, max %.1f us\n",
                static_cast<unsigned long long>(ref.cold_first_tick.count()), us(ref.cold_first_tick.p50()),
                us(ref.cold_first_tick.max()));

    std::printf("\nWhole-tick variants (same scenes, interleaved; ratio = variant / reference):\n");
    std::printf("%-38s %8s %8s %9s %-10s %8s %8s %9s %8s\n", "variant", "tick_p50", "tick_p99", "p99_ratio",
                "stage", "st_p50", "st_p99", "p99_ratio", "posed");
    for (const VariantResult& r : results) {
      const LatencyHistogram& t = r.all.histogram(Stage::total);
      const LatencyHistogram& t0 = ref.all.histogram(Stage::total);
      const std::string stage = r.differs == "total" ? "-" : r.differs;
      double sp50 = 0.0, sp99 = 0.0, sratio = 0.0;
      for (std::size_t i = 0; i < stage_count; ++i) {
        if (stage_names[i] != r.differs || r.differs == "total") continue;
        const LatencyHistogram& h = r.all.histogram(static_cast<Stage>(i));
        const LatencyHistogram& h0 = ref.all.histogram(static_cast<Stage>(i));
        sp50 = h.p50();
        sp99 = h.p99();
        sratio = h0.p99() > 0.0 ? h.p99() / h0.p99() : 0.0;
      }
      std::printf("%-38s %8.1f %8.1f %9.2f %-10s %8.1f %8.1f %9.2f %7.0f%%\n", r.name.c_str(), us(t.p50()),
                  us(t.p99()), t0.p99() > 0.0 ? t.p99() / t0.p99() : 0.0, stage.c_str(), us(sp50), us(sp99),
                  sratio, 100.0 * sum(r.posed) / std::max(1, sum(r.ticks)));
    }
    print_alternatives(
        "Detector alone (ColorGateDetectorConfig::scale; success = a box on the target gate when "
        "its opening is fully visible)",
        det, false);
    std::printf("detector success by scene:");
    for (const Scene& s : scenes) {
      std::printf("  %s", s.name.c_str());
      for (const Alternative& a : det)
        std::printf(" %.0f%%", 100.0 * det_per_scene[s.name][a.name].get<double>());
    }
    std::printf("  (scale 0.5, 1.0)\n");
    print_alternatives(
        "PnP alone (SquarePnpSolver methods on the same GateCornerModel corners of fully visible "
        "gates; errors vs the renderer's truth)",
        pnp, true);
    print_alternatives("Controller alone (same inputs: truth-fed fused estimate, APPROACH)", ctl, false);

    // 5. Budget check and targets.
    json failures = json::array(), target_misses = json::array(), targets = json::object();
    std::printf("\n");
    for (std::size_t i = 0; i < stage_count; ++i) {
      const StageStats st = ref.all.stats(static_cast<Stage>(i));
      if (st.count == 0) continue;
      if (st.p99_s > st.budget_s) {
        char line[160];
        std::snprintf(line, sizeof(line), "%s: p99 %.1f us > budget %.0f us", stage_names[i], us(st.p99_s),
                      us(st.budget_s));
        failures.push_back(line);
      }
      const double target = target_of(i, ref.all);
      const bool met = st.p99_s <= target;
      targets[stage_names[i]] = {{"p99_s", st.p99_s}, {"target_s", target}, {"met", met}};
      if (!met) target_misses.push_back(stage_names[i]);
    }
    std::printf("budget check (every stage p99 <= its seed budget): %s\n",
                failures.empty() ? "pass" : "FAIL");
    for (const auto& f : failures) std::printf("  over budget: %s\n", f.get<std::string>().c_str());
    const StageStats total = ref.all.stats(Stage::total);
    std::printf("target: full tick p99 <= 1 ms: %s (%.1f us)\n", total.p99_s <= 1e-3 ? "met" : "MISSED",
                us(total.p99_s));
    std::printf("target: every stage p99 <= budget/10: %s", target_misses.empty() ? "met\n" : "MISSED by");
    for (const auto& m : target_misses) {
      if (m.get<std::string>() != "total") std::printf(" %s", m.get<std::string>().c_str());
    }
    if (!target_misses.empty()) std::printf("\n");
    const double elapsed = std::chrono::duration<double>(SteadyClock::now() - t_start).count();
    std::printf("(%.1f s)\n", elapsed);

    if (!opt.json_path.empty()) {
      auto alts = [](const std::vector<Alternative>& v) {
        json a = json::array();
        for (const auto& x : v) a.push_back(alt_json(x, v.front()));
        return a;
      };
      json j_variants = json::array();
      for (const VariantResult& r : results) {
        json jv = budget_monitor_json(r.all);
        jv["name"] = r.name;
        jv["differs"] = r.differs;
        jv["cold_first_tick"] = histogram_summary_json(r.cold_first_tick);
        const double p0 = ref.all.histogram(Stage::total).p99();
        jv["total_p99_ratio"] = p0 > 0.0 ? r.all.histogram(Stage::total).p99() / p0 : 0.0;
        json js = json::object();
        for (const Scene& s : scenes) {
          json x = budget_monitor_json(r.scenes.at(s.name));
          const double n = std::max(1, r.ticks.at(s.name));
          x["range_m"] = s.range_m;
          x["look"] = s.look == sim::Look::vq1 ? "vq1" : "vq2";
          x["detected_rate"] = r.detected.at(s.name) / n;
          x["posed_rate"] = r.posed.at(s.name) / n;
          x["refined_rate"] = r.refined.at(s.name) / n;
          x["controller_rate"] = r.controller_ran.at(s.name) / n;
          x["states"] = r.states.at(s.name);
          js[s.name] = x;
        }
        jv["scenes"] = js;
        j_variants.push_back(jv);
      }
      const json out{
          {"benchmark", "bench_race_tick"},
          {"racetick_version", RACETICK_VERSION_STRING},
          {"machine", machine_description()},
          {"hardware_threads", std::thread::hardware_concurrency()},
          {"load_average", {{"start", load_start}, {"end", load_end}}},
          {"cpu_pinned", opt.cpu},
          {"sched_fifo", opt.realtime},
          {"opencv_threads", cv::getNumThreads()},
          {"camera", {{"width_px", camera.intrinsics.width_px}, {"height_px", camera.intrinsics.height_px}}},
          {"frames_per_scene", opt.frames},
          {"race_frames", opt.race_frames},
          {"race_track", opt.race_track},
          {"reps", opt.reps},
          {"reference", budget_monitor_json(ref.all)},
          {"variants", j_variants},
          {"alternatives",
           {{"detector", alts(det)},
            {"detector_success_by_scene", det_per_scene},
            {"pnp", alts(pnp)},
            {"controller", alts(ctl)}}},
          {"check", {{"budget_failures", failures}, {"pass", failures.empty()}}},
          {"targets", {{"stages", targets}, {"misses", target_misses}, {"met", target_misses.empty()}}},
          {"elapsed_s", elapsed}};
      std::ofstream f(opt.json_path);
      if (!f) throw std::runtime_error("bench_race_tick: cannot write " + opt.json_path);
      f << out.dump(2) << "\n";
      std::printf("wrote %s\n", opt.json_path.c_str());
    }
    if (opt.check && !failures.empty()) return 1;
    if (opt.check_targets && !target_misses.empty()) return 1;
    return 0;
  } catch (const std::exception& e) {
    // Messages name the program or the file already.
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
