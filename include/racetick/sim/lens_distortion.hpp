// Random lenses for training data: Brown-Conrady coefficients (OpenCV order k1 k2 p1 p2 k3) drawn for a
// renderer's camera, so a gate network also sees the curved edges of a team's real lens. Only lenses
// whose radial map is monotone over the whole image are drawn: past a fold a point would be seen twice,
// and the renderer's guard rectangle (the image border undistorted) would be wrong.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "racetick/core/camera.hpp"
#include "racetick/sim/random.hpp"

namespace racetick::sim {

/// The spread lens coefficients are drawn from, uniform: FPV and machine-vision lenses of 80-100 deg
/// (barrel, k1 < 0, the most common; a little pincushion; the decentring terms small). k3 stays 0.
struct LensDistortionSpread {
  double k1_min = -0.30, k1_max = 0.10;
  double k2_min = 0.0, k2_max = 0.10;
  double tangential_max = 1e-3;  ///< |p1|, |p2|
};

/// The radial factor's derivative d(r f(r))/dr at undistorted normalised radius r.
inline double radial_slope(const std::array<double, 5>& d, double r) noexcept {
  const double r2 = r * r;
  return 1.0 + 3.0 * d[0] * r2 + 5.0 * d[1] * r2 * r2 + 7.0 * d[4] * r2 * r2 * r2;
}

/// True when the radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) keeps a slope of at least `min_slope`
/// from the centre until it has reached `margin` times the image's farthest corner (normalised).
inline bool radial_map_monotone(const CameraIntrinsics& in, double min_slope = 0.3,
                                double margin = 1.2) noexcept {
  const double cx = std::max(in.cx_px, in.width_px - in.cx_px) / in.fx_px;
  const double cy = std::max(in.cy_px, in.height_px - in.cy_px) / in.fy_px;
  const double corner = margin * std::hypot(cx, cy);
  const auto& d = in.distortion;
  constexpr double step = 0.002;
  for (double r = 0.0; r < 8.0; r += step) {
    if (radial_slope(d, r) < min_slope) return false;
    const double r2 = r * r;
    if (r * (1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2) >= corner) return true;
  }
  return false;
}

/// Coefficients drawn from `spread` until the lens is monotone over the image (radial_map_monotone);
/// no distortion when 64 draws are not (a spread that allows no such lens).
inline std::array<double, 5> random_lens_distortion(const CameraIntrinsics& in, Rng& rng,
                                                    const LensDistortionSpread& spread = {}) noexcept {
  CameraIntrinsics trial = in;
  for (int attempt = 0; attempt < 64; ++attempt) {
    trial.distortion = {rng.uniform(spread.k1_min, spread.k1_max), rng.uniform(spread.k2_min, spread.k2_max),
                        rng.uniform(-spread.tangential_max, spread.tangential_max),
                        rng.uniform(-spread.tangential_max, spread.tangential_max), 0.0};
    if (radial_map_monotone(trial)) return trial.distortion;
  }
  return {};
}

}  // namespace racetick::sim
