// Shared by the log tests: noisy camera-like frames, fully populated tick records, scratch dirs.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"

#if defined(__SANITIZE_THREAD__)
// OpenCV's imgcodecs registers its GDAL plugin on the first imread/imencode (GDALAllRegister), and
// GDAL takes its own two internal mutexes in both orders while doing so: ThreadSanitizer reports a
// lock-order inversion inside libgdal, on whichever single thread runs that one-time init. It is not
// racetick's locking (AsyncLogger's hand-over is lock-free), so the log tests suppress exactly that.
// A host that runs AsyncLogger under TSan needs the same line (docs/logging.md).
extern "C" __attribute__((used)) inline const char* __tsan_default_suppressions() {
  return "deadlock:libgdal.so\n";
}
#endif

namespace racetick::test {

/// A fresh, empty scratch directory under the tests' output directory.
inline std::filesystem::path scratch_dir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(RACETICK_TEST_OUTPUT_DIR) / "log" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// A 640x360-like BGR frame: sky/ground gradient, an orange gate-ish square, sensor noise
/// (sigma about 6 levels). Deterministic in `seed`.
struct NoisyFrame {
  int width_px;
  int height_px;
  std::vector<std::uint8_t> pixels;

  NoisyFrame(int w, int h, std::uint32_t seed)
      : width_px(w), height_px(h), pixels(static_cast<std::size_t>(w * h * 3)) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 6.0);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        double b = y < h / 2 ? 200.0 - 0.2 * y : 60.0 + 0.1 * x / 4.0;
        double g = y < h / 2 ? 160.0 - 0.1 * y : 90.0;
        double r = y < h / 2 ? 120.0 : 70.0;
        const int gx = x - w / 2 - static_cast<int>(seed % 40), gy = y - h / 2;
        const int a = std::abs(gx), c = std::abs(gy);
        if (std::max(a, c) < h / 4 && std::max(a, c) > h / 6) {
          b = 30.0;
          g = 120.0;
          r = 240.0;
        }
        const std::size_t i =
            (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) * 3;
        pixels[i + 0] = clamp8(b + noise(rng));
        pixels[i + 1] = clamp8(g + noise(rng));
        pixels[i + 2] = clamp8(r + noise(rng));
      }
    }
  }
  static std::uint8_t clamp8(double v) { return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)); }

  [[nodiscard]] ImageView view(std::int64_t frame_id, double t_s) const {
    return ImageView{pixels.data(), width_px, height_px, static_cast<std::size_t>(width_px) * 3,
                     frame_id,      t_s};
  }
};

/// A record with every field the line carries set to something non-default.
inline TickRecord sample_record(std::uint64_t seq, std::int64_t frame_id, bool with_target = true) {
  TickRecord r;
  r.sequence = seq;
  r.frame_id = frame_id;
  r.t_s = 0.1 + 0.0333333333 * static_cast<double>(seq);
  r.telemetry.t_s = r.t_s;
  r.telemetry.q_wb = Eigen::Quaterniond(0.99, 0.01, -0.05, 0.12).normalized();
  r.telemetry.omega_frd_radps = {0.1, -0.2, 0.3 + 1e-3 * static_cast<double>(seq)};
  r.telemetry.accel_frd_mps2 = {0.4, -0.1, -9.7};
  r.telemetry.p_world_ned_m = Eigen::Vector3d(1.0 + 0.1 * static_cast<double>(seq), -2.0, -1.5);
  r.telemetry.v_world_ned_mps = Eigen::Vector3d(3.0, 0.1, 0.0);
  r.telemetry.altitude_m = 1.5;
  r.detections.push_back(Detection{{0.52, 0.41, 0.18, 0.22}, 0.91, 0, 3});
  r.detections.push_back(Detection{{0.12, 0.44, 0.05, 0.06}, 0.42, 0, -1});
  if (with_target) {
    r.target_index = 0;
    GateCorners c;
    c.px = {Eigen::Vector2d(275.2, 108.0), Eigen::Vector2d(390.4, 110.1), Eigen::Vector2d(388.0, 187.5),
            Eigen::Vector2d(277.3, 186.0)};
    c.visible = {true, true, true, true};
    c.confidence = 0.8;
    r.corners = c;
    GatePose p;
    p.p_cam_gate_m = {1.2, 0.0, 5.6};
    p.R_cam_gate = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.reprojection_error_px = 0.7;
    r.pnp_pose = p;
    r.gate_cam_m = Eigen::Vector3d(1.2, 0.05, 5.5);
    r.depth_refined = true;
    r.fused.valid = true;
    r.fused.p_body_gate_m = {5.4, 1.2, -0.3};
    r.fused.closing_rate_mps = 3.2;
    r.fused.age_s = 0.0;
  }
  r.state = with_target ? RaceState::approach : RaceState::seek;
  r.transition.to = r.state;
  r.transition.gates_passed = 2;
  r.command = Command{0.55, 0.02, 0.01, -0.04, CommandMode::angle};
  r.command_raw = Command{0.6, 0.03, 0.01, -0.05, CommandMode::angle};
  r.times.set(Stage::detector, 4.1e-3);
  r.times.set(Stage::keypoints, 2.2e-3);
  r.times.set(Stage::pnp, 0.25e-3);
  r.times.set(Stage::total, 8.0e-3);
  return r;
}

}  // namespace racetick::test
