// bench_estimation: per-call latency (p50 / p99 / max, microseconds) of the estimation stages at
// 640x360 — square PnP (IPPE_SQUARE vs ITERATIVE vs SQPNP), SAMD observe+estimate, IGPP propagate
// and vision update — and heap allocations per call (operator new is counted).
//   build/default/benchmarks/bench_estimation [calls]
// Run on an idle machine (taskset -c 1 helps); timings are not asserted anywhere.
// Counting operator new/delete: GCC 12 mistakes the replaced pair for a mismatch when it inlines
// std::allocator (-Wmismatched-new-delete false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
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

#include "racetick/estimation/igpp.hpp"
#include "racetick/estimation/samd.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "support/percentiles.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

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
    const long a0 = g_allocations.load();
    for (int i = 0; i < calls; ++i) {
      const std::size_t k = static_cast<std::size_t>(i) % sets.size();
      const std::optional<GatePose> prev = truths[k];
      const auto t0 = clock_type::now();
      const auto pose = solver.solve(PoseQuery{sets[k], cam, gate, prev, 0.0});
      us.push_back(std::chrono::duration<double, std::micro>(clock_type::now() - t0).count());
      ok += pose ? 1 : 0;
    }
    const Stats s = summarise(us, g_allocations.load() - a0);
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
      const long a0 = g_allocations.load();
      const auto t0 = clock_type::now();
      samd.observe(DepthObservation{seq[k], poses[k], cam, gate, tel, drone, prior, t});
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      if (samd.has_estimate()) e = samd.estimate();
      const double dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      if (i < 0) continue;
      allocs += g_allocations.load() - a0;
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
      long a0 = g_allocations.load();
      auto t0 = clock_type::now();
      fuser.propagate(s);
      double dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      if (i >= 0) {
        prop_us.push_back(dt_us);
        prop_alloc += g_allocations.load() - a0;
      }
      if (i % 4 != 0) continue;
      VisionMeasurement m;
      m.pose_cam.p_cam_gate_m = Eigen::Vector3d(0.5 + 0.05 * n(rng), -0.3 + 0.05 * n(rng), 20.0 + n(rng));
      m.T_body_cam = cam.T_body_cam;
      m.confidence = 0.9;
      m.t_s = t;
      a0 = g_allocations.load();
      t0 = clock_type::now();
      fuser.vision_update(m);
      dt_us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      t0 = clock_type::now();
      const FusedGate g = fuser.estimate(t);
      const double est = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count();
      if (i >= 0) {
        upd_us.push_back(dt_us);
        est_us.push_back(est);
        upd_alloc += g_allocations.load() - a0;
      }
      if (!g.valid && i > 0) std::printf("warning: invalid estimate\n");
    }
    row("IGPP propagate (per IMU)", summarise(prop_us, prop_alloc), 20.0);
    row("IGPP vision_update", summarise(upd_us, upd_alloc), 20.0);
    row("IGPP estimate", summarise(est_us, 0), 20.0);
  }
  std::printf(
      "\nbudget = the estimation target (a tenth of the seed design's stage budget or better; "
      "docs/estimation.md).\n");
  return 0;
}
