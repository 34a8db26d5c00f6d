// Scene lighting for the renderer: the per-frame brightness gain (slow scene brightness changes and
// exposure jitter, deterministic for seed and frame index), the two looks' palettes, and a colour
// lit by the gain.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/core.hpp>

#include "racetick/sim/random.hpp"

namespace racetick::sim::detail {

/// What the frame gain depends on (RenderConfig' lighting fields and the camera rate).
struct LightingParams {
  double variation = 0.0;        ///< amplitude of the slow brightness changes
  double period_s = 6.0;         ///< their period
  double exposure_jitter = 0.0;  ///< relative std dev of a per-frame exposure gain
  double camera_rate_hz = 30.0;  ///< frame time = frame_index / camera rate
};

/// Brightness gain of frame `frame_index`, in [0.2, 2.5].
inline double frame_gain(const LightingParams& p, std::uint64_t seed, std::uint64_t frame_index) {
  double gain = 1.0;
  if (p.variation > 0.0) {
    const double t = static_cast<double>(frame_index) / std::max(1.0, p.camera_rate_hz);
    const double ph = static_cast<double>(mix64(seed ^ 0x6c69676874ull) % 6283) * 1e-3;
    gain *= 1.0 + p.variation * (0.7 * std::sin(2.0 * std::numbers::pi * t / p.period_s + ph) +
                                 0.3 * std::sin(2.0 * std::numbers::pi * t / (0.37 * p.period_s) + 2 * ph));
  }
  if (p.exposure_jitter > 0.0) {
    Rng rng(hash_words(seed, frame_index, 0x6578706full));
    gain *= std::clamp(1.0 + p.exposure_jitter * rng.normal(), 0.3, 2.0);
  }
  return std::clamp(gain, 0.2, 2.5);
}

/// A colour scaled by gain * factor, saturated at 255.
inline cv::Scalar lit(const cv::Vec3d& bgr, double gain, double factor = 1.0) {
  const double g = gain * factor;
  return cv::Scalar(std::min(255.0, bgr[0] * g), std::min(255.0, bgr[1] * g), std::min(255.0, bgr[2] * g));
}

/// Background colours of a look (BGR).
struct Palette {
  cv::Vec3d sky_zenith, sky_horizon, ground, ground_alt, fog;
};

/// vq1: a darker dusk scene; vq2: daylight.
inline Palette palette(bool vq1) {
  if (vq1) return {{70, 38, 22}, {125, 105, 90}, {38, 50, 42}, {58, 74, 62}, {95, 92, 88}};
  return {{225, 180, 130}, {225, 220, 212}, {70, 112, 96}, {92, 132, 112}, {190, 192, 190}};
}

}  // namespace racetick::sim::detail
