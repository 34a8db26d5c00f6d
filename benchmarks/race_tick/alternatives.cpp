#include "alternatives.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <optional>

#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/point_mass_bound.hpp"

namespace racetick::bench {

using json = nlohmann::json;

namespace {

template <class F>
double time_s(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int sum(const std::map<std::string, int>& m) {
  int n = 0;
  for (const auto& kv : m) n += kv.second;
  return n;
}

/// Does one detection's box lie on the true gate (centre inside half the true box, similar size)?
bool on_gate(const Detection& d, const sim::GateTruth& g) {
  return std::abs(d.bbox.cx - g.bbox.cx) < 0.5 * g.bbox.w &&
         std::abs(d.bbox.cy - g.bbox.cy) < 0.5 * g.bbox.h && d.bbox.w > 0.5 * g.bbox.w &&
         d.bbox.w < 2.0 * g.bbox.w;
}

}  // namespace

std::vector<Variant> alternative_variants(const Setup& su) {
  using PidTick = harness::VisionRaceTick<PidPilot>;
  using PolicyTick = harness::VisionRaceTick<PolicyController>;
  using NoSamdTick = RaceTick<ColorGateDetector, GateCornerModel, SquarePnpSolver, IgppFuser, PidPilot>;
  std::vector<Variant> v;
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

void print_variant_table(const std::vector<VariantResult>& results) {
  const VariantResult& ref = results.front();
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
}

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

/// ColorGateDetector at the default half scale vs full resolution; success = a box on the target
/// gate, counted over frames where the target's opening is fully visible.
std::vector<Alternative> bench_detector(const std::vector<Scene>& scenes, int reps, json& per_scene,
                                        RtThrottleGuard& guard) {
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
        guard.breathe();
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
                                   const GateModel& gate, RtThrottleGuard& guard) {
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
      guard.breathe();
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
          alts[i].rot_err_sum += std::abs(d.angle()) * 180.0 / std::numbers::pi;
          ++alts[i].err_n;
        }
      }
    }
  }
  return alts;
}

/// PID pilot vs the policy controllers (the --policy file and the shipped PPO one) on the same inputs: the
/// fused estimate a perfect fuser would give (from the renderer's truth) in APPROACH.
std::vector<Alternative> bench_controllers(const std::vector<Scene>& scenes, int reps, const Camera& camera,
                                           const Setup& su, const std::string& policy_name,
                                           RtThrottleGuard& guard) {
  PidPilot pid(su.pilot);
  PolicyController policy(MlpPolicy(su.policy_weights), su.policy_config);
  // The shipped PPO policy: its gate and the one after it from the map and the drone state
  // (racetick.obs.v2, gate source "map"), so it also pays for the map target's bookkeeping.
  PolicyController ppo(MlpPolicy::from_json(std::string(RACETICK_DATA_DIR) + "/weights/ppo_policy.json"),
                       su.policy_config, su.tick_config.track_map);
  std::vector<Alternative> alts(3);
  alts[0].name = "PID pilot (pid_pilot.json)";
  alts[1].name = "policy (" + policy_name + ")";
  alts[2].name = "PPO policy (ppo_policy.json, map)";
  Command last_pid{}, last_policy{}, last_ppo{};
  const std::optional<GateCorners> no_corners;
  for (int rep = 0; rep < reps; ++rep) {
    for (const Scene& s : scenes) {
      for (std::size_t k = 0; k < s.frames.size(); ++k) {
        guard.breathe();
        const sim::GateTruth* g = target_truth(s, k);
        FusedGate fused;
        if (g != nullptr) {
          const Telemetry& tel = s.telemetry[k];
          fused.valid = true;
          fused.p_body_gate_m = camera.T_body_cam * g->p_cam_gate_m;
          fused.n_body_gate = camera.T_body_cam.linear() * g->R_cam_gate.col(2);
          const Eigen::Vector3d v_world =
              tel.v_world_ned_mps.value_or(Eigen::Vector3d(s.range_m * 0.25, 0, 0));
          fused.v_body_mps = tel.q_wb.value_or(Eigen::Quaterniond::Identity()).conjugate() * v_world;
          fused.closing_rate_mps = fused.v_body_mps.x();
          fused.t_s = tel.t_s;
        }
        const DroneState drone = DroneState::from_telemetry(s.telemetry[k]);
        // Each controller on the same input, with its own previous command.
        auto time_one = [&](Alternative& alt, auto& controller, Command& last) {
          const ControlInput in{s.telemetry[k],      drone,        fused, no_corners,          camera, last,
                                RaceState::approach, g != nullptr, 0,     1.0 / camera.rate_hz};
          alt.h.record(time_s([&] { last = controller.compute(in); }));
          ++alt.runs;
          alt.ok += std::isfinite(last.throttle) ? 1 : 0;
        };
        time_one(alts[0], pid, last_pid);
        time_one(alts[1], policy, last_policy);
        time_one(alts[2], ppo, last_ppo);
      }
    }
  }
  return alts;
}

json alternatives_json(const std::vector<Alternative>& alts) {
  json a = json::array();
  for (const auto& x : alts) a.push_back(alt_json(x, alts.front()));
  return a;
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

void print_detector_by_scene(const std::vector<Scene>& scenes, const std::vector<Alternative>& det,
                             const json& per_scene) {
  std::printf("detector success by scene:");
  for (const Scene& s : scenes) {
    std::printf("  %s", s.name.c_str());
    for (const Alternative& a : det) std::printf(" %.0f%%", 100.0 * per_scene[s.name][a.name].get<double>());
  }
  std::printf("  (scale 0.5, 1.0)\n");
}

}  // namespace racetick::bench
