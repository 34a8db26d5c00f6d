// bench_estimation: per-call latency (p50 / p99 / max, microseconds) of the estimation stages at
// 640x360 — square PnP (IPPE_SQUARE vs ITERATIVE vs SQPNP), SAMD observe+estimate, IGPP propagate
// and vision update, the VQ2 state estimator (EskfEstimator: IMU propagation with the drag update,
// gate fix) — and heap allocations per call (operator new is counted).
//   build/default/benchmarks/bench_estimation [calls]
// Run on an idle machine (taskset -c 1 helps); timings are not asserted anywhere.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/estimation/igpp.hpp"
#include "racetick/estimation/samd.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/io/track_map_json.hpp"
#include "support/counting_new.hpp"
#include "support/percentiles.hpp"

using namespace racetick;
using clock_type = std::chrono::steady_clock;

namespace {

struct Stats {
  double p50_us = 0.0, p99_us = 0.0, max_us = 0.0, allocs_per_call = 0.0;
};

Stats summarise(std::vector<double>& us, long allocs) {
  const std::size_t n = us.size();
  const bench::Percentiles p = bench::percentiles(std::move(us));
  return {p.p50, p.p99, p.max, static_cast<double>(allocs) / static_cast<double>(n)};
}

void row(const std::string& name, const Stats& s, double budget_us, const std::string& note = "") {
  std::printf("| %-28s | %8.2f | %8.2f | %8.2f | %7.2f | %8.1f | %s\n", name.c_str(), s.p50_us, s.p99_us,
              s.max_us, s.allocs_per_call, budget_us, note.c_str());
}

GateCorners corners_for(const Camera& cam, const GatePose& pose, double noise, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, noise);
  GateCorners c;
  c.confidence = 0.9;
  const auto model = GateModel{}.inner_corners_gate();
  for (std::size_t i = 0; i < 4; ++i) {
    c.px[i] = cam.project(pose.R_cam_gate * model[i] + pose.p_cam_gate_m) + Eigen::Vector2d(n(rng), n(rng));
    c.visible[i] = true;
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  const int calls = argc > 1 ? std::max(100, std::atoi(argv[1])) : 20000;
  // OpenCV's own thread pool would run ITERATIVE / SQPNP's inner loops on other threads, which on
  // a loaded core only adds preemption; a flight stack pins the race loop and does the same.
  cv::setNumThreads(0);
  const Camera cam = Camera::ai_grand_prix();
  const GateModel gate;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);

  // Corner sets: gates 3-30 m away, anywhere in view, turned up to 40 deg, 0.4 px noise.
  std::vector<GateCorners> sets;
  std::vector<GatePose> truths;
  while (sets.size() < 512) {
    GatePose p;
    const double r = 3.0 + 27.0 * 0.5 * (u(rng) + 1.0);
    p.p_cam_gate_m = r * Eigen::Vector3d(0.4 * u(rng), 0.25 * u(rng), 1.0).normalized();
    p.R_cam_gate = (Eigen::AngleAxisd(0.7 * u(rng), Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    GateCorners c = corners_for(cam, p, 0.4, rng);
    bool inside = true;
    for (const auto& px : c.px) inside = inside && px.x() > 1 && px.y() > 1 && px.x() < 638 && px.y() < 358;
    if (!inside) continue;
    sets.push_back(c);
    truths.push_back(p);
  }

  std::printf("racetick bench_estimation: %d calls per row, 640x360 camera, times in microseconds\n\n",
              calls);
  std::printf("| %-28s | %8s | %8s | %8s | %7s | %8s | %s\n", "stage", "p50", "p99", "max", "alloc/c",
              "budget", "note");
  std::printf(
      "|------------------------------|----------|----------|----------|---------|----------|------\n");

  // --- Square PnP, three methods.
  double ippe_p99 = 0.0;
  double ippe_p50 = 0.0;
  for (PnpMethod m :
       {PnpMethod::ippe_square, PnpMethod::ippe_square_eigen, PnpMethod::iterative, PnpMethod::sqpnp}) {
    SquarePnpSolver solver(SquarePnpConfig{m});
    std::vector<double> us;
    us.reserve(static_cast<std::size_t>(calls));
    for (int i = 0; i < 200; ++i) {  // warm-up
      const std::optional<GatePose> prev = truths[static_cast<std::size_t>(i) % truths.size()];
      (void)solver.solve(PoseQuery{sets[static_cast<std::size_t>(i) % sets.size()], cam, gate, prev, 0.0});
    }
    int ok = 0;
    const long a0 = bench::heap_allocations.load();
    for (int i = 0; i < calls; ++i) {
      const std::size_t k = static_cast<std::size_t>(i) % sets.size();
      const std::optional<GatePose> prev = truths[k];
      const auto t0 = clock_type::now();
      const auto pose = solver.solve(PoseQuery{sets[k], cam, gate, prev, 0.0});
      us.push_back(std::chrono::duration<double, std::micro>(clock_type::now() - t0).count());
      ok += pose ? 1 : 0;
    }
    const Stats s = summarise(us, bench::heap_allocations.load() - a0);
    if (m == PnpMethod::ippe_square) {
      ippe_p99 = s.p99_us;
      ippe_p50 = s.p50_us;
    }
    char note[128];
    std::snprintf(note, sizeof note, "p50 x%.2f, p99 x%.2f of OpenCV IPPE_SQUARE; %d/%d solved",
                  s.p50_us / ippe_p50, s.p99_us / ippe_p99, ok, calls);
    row(std::string("PnP ") + to_string(m), s, 50.0, note);
  }

  // --- SAMD: a 10 m/s approach from 40 m, window full.
  {
    SamdDepthRefiner samd;
    SquarePnpSolver solver;
    const Telemetry tel;
    DroneState drone;  // level, at rest
    drone.attitude_valid = true;
    const FusedGate prior;
    std::vector<GateCorners> seq;
    std::vector<GatePose> poses;
    for (int f = 0; f < 90; ++f) {
      GatePose p;
      p.p_cam_gate_m = Eigen::Vector3d(0.5, -0.3, 40.0 - f / 3.0);
      const GateCorners c = corners_for(cam, p, 0.4, rng);
      const auto pose = solver.solve(PoseQuery{c, cam, gate, std::optional<GatePose>(p), 0.0});
      if (!pose) continue;
      seq.push_back(c);
      poses.push_back(*pose);
    }
    std::vector<double> us;
    us.reserve(static_cast<std::size_t>(calls));
    double t = 0.0;
    long allocs = 0;
    int refined = 0;
    for (int i = -50; i < calls; ++i) {
      const std::size_t k = static_cast<std::size_t>(i + 50) % seq.size();
      if (k == 0) samd.reset();
      t += 1.0 / 30.0;
      const long a0 = bench::heap_allocations.load();
      const auto t0 = clock_type::now();
      samd.observe(DepthObservation{seq[k], poses[k], cam, gate, tel, drone, prior, t});
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      if (samd.has_estimate()) e = samd.estimate();
      const double dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      if (i < 0) continue;
      allocs += bench::heap_allocations.load() - a0;
      us.push_back(dt_us);
      refined += e.z() > 0.0 ? 1 : 0;
    }
    char note[64];
    std::snprintf(note, sizeof note, "observe + estimate, window 12, %d%% refined", 100 * refined / calls);
    row("SAMD", summarise(us, allocs), 50.0, note);
  }

  // --- IGPP: propagate at 120 Hz, vision update at 30 Hz.
  {
    IgppFuser fuser;
    std::vector<double> prop_us, upd_us, est_us;
    long prop_alloc = 0, upd_alloc = 0;
    std::normal_distribution<double> n(0.0, 0.1);
    for (int i = -400; i < 4 * calls; ++i) {
      const double t = (i + 400) / 120.0;
      ImuSample s;
      s.t_s = t;
      s.omega_frd_radps = Eigen::Vector3d(0.1 * n(rng), 0.1 * n(rng), 0.2 + n(rng));
      s.accel_frd_mps2 = Eigen::Vector3d(n(rng), n(rng), -gravity_mps2 + n(rng));
      s.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ()));
      long a0 = bench::heap_allocations.load();
      auto t0 = clock_type::now();
      fuser.propagate(s);
      double dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      long a1 = bench::heap_allocations.load();  // before push_back, whose growth is not the call's
      if (i >= 0) {
        prop_us.push_back(dt_us);
        prop_alloc += a1 - a0;
      }
      if (i % 4 != 0) continue;
      VisionMeasurement m;
      m.pose_cam.p_cam_gate_m = Eigen::Vector3d(0.5 + 0.05 * n(rng), -0.3 + 0.05 * n(rng), 20.0 + n(rng));
      m.T_body_cam = cam.T_body_cam;
      m.confidence = 0.9;
      m.t_s = t;
      a0 = bench::heap_allocations.load();
      t0 = clock_type::now();
      fuser.vision_update(m);
      dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      t0 = clock_type::now();
      const FusedGate g = fuser.estimate(t);
      const double est = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      a1 = bench::heap_allocations.load();
      if (i >= 0) {
        upd_us.push_back(dt_us);
        est_us.push_back(est);
        upd_alloc += a1 - a0;
      }
      if (!g.valid && i > 0) std::printf("warning: invalid estimate\n");
    }
    row("IGPP propagate (per IMU)", summarise(prop_us, prop_alloc), 20.0);
    row("IGPP vision_update", summarise(upd_us, upd_alloc), 20.0);
    row("IGPP estimate", summarise(est_us, 0), 20.0);
  }
  // --- EskfEstimator (VQ2: camera + IMU only): IMU at 55 Hz (propagation + drag update per sample),
  // a gate fix per camera frame (30 Hz) from the true camera-to-gate pose with PnP-like noise; the
  // drone flies at 8 m/s towards circuit's first gate, 15 m to 5 m away, weaving. Twice: as
  // shipped, and without the outer-frame hypothesis (EskfConfig::outer_frame_ratio), whose second
  // association runs when a gate stands near 1.8 x the fix's range (here gate 1, in line, 24 m).
  for (const bool outer_frames : {true, false}) {
    EskfConfig config;
    if (!outer_frames) config.outer_frame_ratio = 0.0;
    const TrackMap map = load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json");
    const TrackGate& g0 = map.gates.front();
    const Eigen::Matrix3d R_wg = g0.R_world_gate();
    const Eigen::Vector3d through = R_wg.col(2);  // the gate's through-direction in the world
    const Eigen::Matrix3d R_bc = cam.T_body_cam.linear();
    std::vector<double> imu_us, fix_us;
    long imu_alloc = 0, fix_alloc = 0;
    int accepted = 0, fixes = 0;
    std::normal_distribution<double> n(0.0, 1.0);
    const double yaw = std::atan2(through.y(), through.x());
    const Eigen::Quaterniond q_wb(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    const double speed = 8.0;
    const Eigen::Vector3d v_wb = speed * Eigen::Vector3d(through.x(), through.y(), 0.0).normalized();
    EskfEstimator est(config, map);
    double t = 0.0;
    Eigen::Vector3d p_wb = g0.p_world_ned_m - 15.0 * v_wb / speed;
    est.initialise_at(t, q_wb, p_wb, v_wb);
    const double imu_dt = 1.0 / 55.0;
    double next_frame = 1.0 / 30.0;
    for (int i = 0; (i < calls || fixes < calls / 2); ++i) {
      t += imu_dt;
      p_wb += imu_dt * v_wb;
      if ((g0.p_world_ned_m - p_wb).dot(through) < 5.0) {  // start the approach again
        p_wb = g0.p_world_ned_m - 15.0 * v_wb / speed;
        est.initialise_at(t, q_wb, p_wb, v_wb);
      }
      ImuSample s;
      s.t_s = t;
      s.omega_frd_radps = Eigen::Vector3d(0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng));
      // Level flight at constant speed: thrust holds the weight, drag is what the accelerometer
      // sees horizontally.
      const Eigen::Vector3d v_b = q_wb.conjugate() * v_wb;
      const EskfConfig& c = est.config();
      Eigen::Vector3d f = Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
      for (int k = 0; k < 2; ++k)
        f[k] = -(c.drag_linear_per_s * v_b[k] + c.drag_cubic_s_per_m2 * v_b[k] * v_b[k] * v_b[k]);
      s.accel_frd_mps2 = f + 0.2 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      long a0 = bench::heap_allocations.load();
      auto t0 = clock_type::now();
      est.propagate(s);
      double dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      long a1 = bench::heap_allocations.load();  // before push_back, whose growth is not the call's
      if (i >= 100 && imu_us.size() < static_cast<std::size_t>(calls)) {
        imu_us.push_back(dt_us);
        imu_alloc += a1 - a0;
      }
      if (t < next_frame) continue;
      next_frame += 1.0 / 30.0;
      GateFix fix;
      const Eigen::Matrix3d R_wb = q_wb.toRotationMatrix();
      const Eigen::Vector3d p_body = R_wb.transpose() * (g0.p_world_ned_m - p_wb);
      fix.pose_cam.p_cam_gate_m = R_bc.transpose() * (p_body - cam.T_body_cam.translation()) +
                                  0.05 * Eigen::Vector3d(n(rng), n(rng), 2.0 * n(rng));
      fix.pose_cam.R_cam_gate = R_bc.transpose() * R_wb.transpose() * R_wg;
      fix.T_body_cam = cam.T_body_cam;
      fix.expected_gate = 0;
      fix.confidence = 0.9;
      fix.t_s = t;
      a0 = bench::heap_allocations.load();
      t0 = clock_type::now();
      est.gate_update(fix);
      dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      a1 = bench::heap_allocations.load();
      if (i >= 100 && fix_us.size() < static_cast<std::size_t>(calls / 2)) {
        fix_us.push_back(dt_us);
        fix_alloc += a1 - a0;
        ++fixes;
        accepted += est.last_fix().result == GateFixInfo::Result::accepted ? 1 : 0;
      }
    }
    char note[96];
    std::snprintf(note, sizeof note, "%d%% of %d fixes accepted (map gate 0, 5-15 m)",
                  fixes > 0 ? 100 * accepted / fixes : 0, fixes);
    if (outer_frames) row("ESKF propagate+drag (per IMU)", summarise(imu_us, imu_alloc), 20.0);
    row(outer_frames ? "ESKF gate fix" : "ESKF gate fix, no outer frames", summarise(fix_us, fix_alloc), 20.0,
        note);
  }
  std::printf(
      "\nbudget = the estimation target (a tenth of the seed design's stage budget or better; "
      "docs/estimation.md).\n");
  return 0;
}
