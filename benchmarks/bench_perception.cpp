// Per-call latency of the colour gate detector (half scale and full resolution) and the corner model,
// and beside them the learned perception (GateNet, data/models/gate_net.onnx, OpenCV dnn on one thread)
// on racetick::sim frames (vq1 look, noise on, poses along the three shipped tracks). Prints
// p50 / p99 / max in microseconds, wall time and the thread's CPU time (CLOCK_THREAD_CPUTIME_ID: on a
// shared machine it leaves out the time the thread waited for a core). Run, pinned to one core:
//   taskset -c 1 ./build/bench/benchmarks/bench_perception [frames_per_track]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "../tests/perception/sim_frames.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/perception/gate_corner_model.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"
#include "support/percentiles.hpp"

using namespace racetick;
using Clock = std::chrono::steady_clock;

namespace {
using Stats = bench::Percentiles;
Stats stats(std::vector<double> us) {
  return bench::percentiles(std::move(us));
}
void row(const char* name, const Stats& wall, const Stats& cpu, double budget_us) {
  std::printf("%-28s %8.1f %8.1f %8.1f   %8.1f %8.1f %8.1f %8.0f\n", name, wall.p50, wall.p99, wall.max,
              cpu.p50, cpu.p99, cpu.max, budget_us);
}
double thread_cpu_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) * 1e-3;
}
// Times one call: wall time into `wall`, thread CPU time into `cpu`.
template <class F>
auto timed(std::vector<double>& wall, std::vector<double>& cpu, F&& f) {
  const double c0 = thread_cpu_us();
  const auto t0 = Clock::now();
  auto result = f();
  const auto t1 = Clock::now();
  const double c1 = thread_cpu_us();
  wall.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  cpu.push_back(c1 - c0);
  return result;
}
}  // namespace

int main(int argc, char** argv) {
  const int per_track = argc > 1 ? std::atoi(argv[1]) : 100;
  sim::RenderConfig options;
  const std::vector<test::SimFrame> frames = test::sim_frames(options, per_track, 3);
  ColorGateDetector half;
  ColorGateDetectorConfig full_cfg;
  full_cfg.scale = 1.0;
  ColorGateDetector full(full_cfg);
  GateCornerModel corners;
  std::vector<double> t_half, t_full, t_kp, c_half, c_full, c_kp;
  for (int rep = 0; rep < 3; ++rep) {  // first pass warms the buffers up; all passes are timed
    for (const test::SimFrame& f : frames) {
      const ImageView v = f.view();
      const Detections d = timed(t_half, c_half, [&] { return half.detect(v); });
      const Detections d_full = timed(t_full, c_full, [&] { return full.detect(v); });
      (void)d_full;
      if (d.empty()) continue;
      const auto c = timed(t_kp, c_kp, [&] { return corners.locate(v, d[0]); });
      (void)c;
    }
  }
  std::printf("racetick perception benchmark: %zu sim frames (vq1, 640x360, noise 2), 3 passes\n",
              frames.size());
  std::printf("%-28s %8s %8s %8s   %8s %8s %8s %8s\n", "stage (us per call)", "wall p50", "p99", "max",
              "CPU p50", "p99", "max", "target");
  const Stats sh = stats(t_half), sf = stats(t_full), sk = stats(t_kp);
  row("detector, scale 1/2", sh, stats(c_half), 500.0);
  row("detector, full resolution", sf, stats(c_full), 500.0);
  row("keypoints (target gate)", sk, stats(c_kp), 200.0);
  std::printf("full / half scale detector wall time: p50 %.2fx, p99 %.2fx\n", sf.p50 / sh.p50,
              sf.p99 / sh.p99);

  // The learned perception on the same frames: one forward pass (detector), the keypoint stage reads
  // the detector's candidates (budgets: the seed's 5 ms detector, 3 ms keypoints).
  cv::setNumThreads(1);
  auto [gn_det, gn_kp] =
      dnn::make_gate_net({.model_path = std::string(RACETICK_DATA_DIR) + "/models/gate_net.onnx"});
  std::vector<double> t_gd, c_gd, t_gk, c_gk;
  for (int rep = 0; rep < 3; ++rep) {
    for (const test::SimFrame& f : frames) {
      const ImageView v = f.view();
      const Detections d = timed(t_gd, c_gd, [&] { return gn_det.detect(v); });
      if (d.empty()) continue;
      const auto c = timed(t_gk, c_gk, [&] { return gn_kp.locate(v, d[0]); });
      (void)c;
    }
  }
  row("learned detector (GateNet)", stats(t_gd), stats(c_gd), 5000.0);
  row("learned keypoints (reused)", stats(t_gk), stats(c_gk), 3000.0);
  return 0;
}
