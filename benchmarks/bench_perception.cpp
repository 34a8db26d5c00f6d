// Per-call latency of the colour gate detector (half scale and full resolution) and the corner model
// on racetick::sim frames (vq1 look, noise on, poses along the three shipped tracks). Prints
// p50 / p99 / max in microseconds. Run: ./build/default/benchmarks/bench_perception [frames_per_track]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "../tests/perception/sim_frames.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/corner_keypoints.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"

using namespace racetick;
using Clock = std::chrono::steady_clock;

namespace {
struct Stats {
  double p50, p99, max;
};
Stats stats(std::vector<double> us) {
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) {
    return us[static_cast<std::size_t>(q * static_cast<double>(us.size() - 1))];
  };
  return {at(0.5), at(0.99), us.back()};
}
void row(const char* name, const Stats& s, double budget_us) {
  std::printf("%-28s %8.1f %8.1f %8.1f %10.0f\n", name, s.p50, s.p99, s.max, budget_us);
}
}  // namespace

int main(int argc, char** argv) {
  const int per_track = argc > 1 ? std::atoi(argv[1]) : 100;
  sim::RenderOptions options;
  const std::vector<test::SimFrame> frames = test::sim_frames(options, per_track, 3);
  ColorGateDetector half;
  ColorGateDetectorConfig full_cfg;
  full_cfg.scale = 1.0;
  ColorGateDetector full(full_cfg);
  GateCornerModel corners;
  std::vector<double> t_half, t_full, t_kp;
  for (int rep = 0; rep < 3; ++rep) {  // first pass warms the buffers up; all passes are timed
    for (const test::SimFrame& f : frames) {
      const ImageView v = f.view();
      auto t0 = Clock::now();
      const Detections d = half.detect(v);
      auto t1 = Clock::now();
      const Detections d_full = full.detect(v);
      auto t2 = Clock::now();
      t_half.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      t_full.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
      if (d.empty()) continue;
      auto t3 = Clock::now();
      const auto c = corners.locate(v, d[0]);
      auto t4 = Clock::now();
      (void)c;
      (void)d_full;
      t_kp.push_back(std::chrono::duration<double, std::micro>(t4 - t3).count());
    }
  }
  std::printf("racetick perception benchmark: %zu sim frames (vq1, 640x360, noise 2), 3 passes\n",
              frames.size());
  std::printf("%-28s %8s %8s %8s %10s\n", "stage (us per call)", "p50", "p99", "max", "target");
  const Stats sh = stats(t_half), sf = stats(t_full), sk = stats(t_kp);
  row("detector, scale 1/2", sh, 500.0);
  row("detector, full resolution", sf, 500.0);
  row("keypoints (target gate)", sk, 200.0);
  std::printf("full / half scale detector time: p50 %.2fx, p99 %.2fx\n", sf.p50 / sh.p50, sf.p99 / sh.p99);
  return 0;
}
