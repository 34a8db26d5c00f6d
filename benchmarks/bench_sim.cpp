// Simulator throughput: Simulator::step (flight controller + dynamics for one camera period, IMU,
// contacts, gate passes) + render of one 640x360 frame, per look. Prints p50/p99/max per frame and frames/s.
//
//   bench_sim [--frames N] [--track NAME]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "racetick/sim/simulator.hpp"
#include "support/percentiles.hpp"

using namespace racetick::sim;

namespace {
using Stats = racetick::bench::Percentiles;
Stats stats(std::vector<double> v) {
  return racetick::bench::percentiles(std::move(v));
}
}  // namespace

int main(int argc, char** argv) {
  int frames = 3000;
  std::string track_name = "circuit";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") frames = std::max(10, std::atoi(argv[i + 1]));
    if (a == "--track") track_name = argv[i + 1];
  }
  const Track track =
      racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + track_name + ".json");
  std::printf("bench_sim: %d frames per row, track %s, 640x360, one thread\n", frames, track_name.c_str());
  std::printf("%-28s %9s %9s %9s %12s %12s\n", "case", "p50 ms", "p99 ms", "max ms", "fps (mean)",
              "fps (1/p50)");
  struct Case {
    const char* name;
    Look look;
    bool render;
    bool blur;
    int exposure_samples = 0;  ///< the exposure at speed (data/sim/vq1_rolling_shutter.json's camera)
  };
  for (const Case& c :
       {Case{"step+render vq1", Look::vq1, true, false}, Case{"step+render vq2", Look::vq2, true, false},
        Case{"step+render vq2 motion blur", Look::vq2, true, true},
        Case{"step+render vq1 at speed (9)", Look::vq1, true, false, 9},
        Case{"step only (no render)", Look::vq1, false, false}}) {
    SimConfig cfg;
    cfg.render.look = c.look;
    cfg.render.motion_blur = c.blur;
    if (c.blur) cfg.render.exposure_time_s = 0.03;  // long exposure so the gentle rates really blur
    if (c.exposure_samples > 0) {
      cfg.render.exposure_samples = c.exposure_samples;
      cfg.render.exposure_time_s = 0.004;
      cfg.render.rolling_readout_s = 0.016;
    }
    cfg.render.exposure_jitter = c.look == Look::vq2 ? 0.05 : 0.0;
    cfg.render_frames = c.render;
    Simulator sim(cfg, track);
    std::vector<double> ms;
    ms.reserve(static_cast<std::size_t>(frames));
    // A gentle weaving flight forward so the view changes every frame.
    for (int k = 0; k < frames; ++k) {
      if (k % 300 == 0) sim.reset();
      const double t = (k % 300) / 30.0;
      const racetick::Command cmd{sim.hover_throttle() * 1.03, 0.25 * std::sin(1.3 * t), -0.12,
                                  0.3 * std::sin(0.7 * t), racetick::CommandMode::angle};
      const auto t0 = std::chrono::steady_clock::now();
      const SimStep& s = sim.step(cmd);
      const auto t1 = std::chrono::steady_clock::now();
      if (!std::isfinite(s.state.p_world_ned_m.x())) return 1;
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
    const Stats st = stats(ms);
    std::printf("%-28s %9.3f %9.3f %9.3f %12.0f %12.0f\n", c.name, st.p50, st.p99, st.max, 1000.0 / st.mean,
                1000.0 / st.p50);
  }
  return 0;
}
