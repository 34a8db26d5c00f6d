// One frame's drawing style under domain randomisation (sim/domain_randomisation.hpp), drawn from
// (seed, frame index): palette, sun, exposure gain, ground texture, the gates' paint (colour, glow,
// checkered border or banner), extra noise and blur. Without randomisation the style is the look's.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/sim/detail/scene_lighting.hpp"
#include "racetick/sim/domain_randomisation.hpp"
#include "racetick/sim/random.hpp"

namespace racetick::sim::detail {

/// The fixed sun of the looks (world, pointing from the sun): high, from the south-west.
inline Eigen::Vector3d default_sun_world() {
  return Eigen::Vector3d(0.4, 0.3, 0.87).normalized();
}

enum class GatePattern : std::uint8_t { solid, checkered, banner };

/// How the gates' bars are painted.
struct GatePaint {
  cv::Vec3d base{118, 118, 122};
  bool emissive = false;  ///< glowing faces and a glow ring (the vq1 look)
  GatePattern pattern = GatePattern::solid;
  cv::Vec3d second{0, 0, 0};  ///< checker / banner colour
  int segments = 6;           ///< checker blocks along a bar
};

struct FrameStyle {
  Palette pal;
  Eigen::Vector3d sun_world = default_sun_world();
  double gain = 1.0;  ///< multiplies the look's frame gain
  bool ground_texture = true;
  double ground_tile_m = 4.0;
  GatePaint gate;
  double noise_sigma = 0.0;  ///< extra noise on top of the look's
  double blur_sigma_px = 0.0;
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();  ///< motion blur (zero: none)
  bool randomised = false;
};

/// The look's own gate paint.
inline GatePaint look_gate_paint(bool vq1) {
  GatePaint p;
  p.base = vq1 ? cv::Vec3d(0, 140, 255) : cv::Vec3d(118, 118, 122);
  p.emissive = vq1;
  return p;
}

/// A colour of hue h in [0, 360) deg, saturation s and value v in [0, 1], BGR in [0, 255].
inline cv::Vec3d hsv_bgr(double h, double s, double v) {
  const double c = v * s, hp = std::fmod(h, 360.0) / 60.0, x = c * (1.0 - std::abs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (hp < 1)
    r = c, g = x;
  else if (hp < 2)
    r = x, g = c;
  else if (hp < 3)
    g = c, b = x;
  else if (hp < 4)
    g = x, b = c;
  else if (hp < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = v - c;
  return cv::Vec3d(255.0 * (b + m), 255.0 * (g + m), 255.0 * (r + m));
}

/// A random gate colour: plain grey, dark, dark red / orange, any saturated hue, or near white.
inline cv::Vec3d random_gate_colour(Rng& rng) {
  const double kind = rng.uniform();
  if (kind < 0.3) {
    const double g = rng.uniform(50, 200);
    return cv::Vec3d(g + rng.uniform(-8, 8), g + rng.uniform(-8, 8), g + rng.uniform(-8, 8));
  }
  if (kind < 0.45) {
    const double g = rng.uniform(12, 55);
    return cv::Vec3d(g, g, g + rng.uniform(0, 10));
  }
  if (kind < 0.65) return cv::Vec3d(rng.uniform(10, 40), rng.uniform(20, 100), rng.uniform(90, 210));
  if (kind < 0.9) return hsv_bgr(rng.uniform(0, 360), rng.uniform(0.4, 1.0), rng.uniform(0.35, 1.0));
  const double w = rng.uniform(185, 240);
  return cv::Vec3d(w, w, w);
}

/// The style of frame `frame_index`: the look's, or drawn from the randomisation ranges.
inline FrameStyle frame_style(const DomainRandomisation& r, bool vq1, std::uint64_t seed,
                              std::uint64_t frame_index) {
  FrameStyle s;
  s.pal = palette(vq1);
  s.gate = look_gate_paint(vq1);
  if (!r.enabled) return s;
  s.randomised = true;
  Rng rng(hash_words(seed, frame_index, 0x7374796c65ull));
  if (rng.uniform() < r.palette_probability) {
    const double sky_h = rng.uniform(180, 250), sky_v = rng.uniform(0.35, 1.0);
    const cv::Vec3d zen = hsv_bgr(sky_h, rng.uniform(0.1, 0.6), sky_v);
    const cv::Vec3d hor =
        hsv_bgr(sky_h + rng.uniform(-20, 20), rng.uniform(0.0, 0.25), std::min(1.0, sky_v + 0.1));
    const cv::Vec3d gnd = hsv_bgr(rng.uniform(20, 150), rng.uniform(0.1, 0.7), rng.uniform(0.15, 0.65));
    const cv::Vec3d alt = gnd * rng.uniform(0.6, 1.5);
    const cv::Vec3d fog = hor * rng.uniform(0.7, 1.0);
    s.pal = Palette{zen, hor, gnd, alt, fog};
  }
  const Eigen::Vector3d sun(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.2, 1.0));
  s.sun_world = sun.normalized();
  s.gain = rng.uniform(r.gain_min, r.gain_max);
  s.ground_texture = rng.uniform() < r.ground_texture_probability;
  s.ground_tile_m = rng.uniform(1.0, 6.0);
  if (rng.uniform() >= r.look_gate_colour_probability) {
    s.gate.base = random_gate_colour(rng);
    s.gate.emissive = false;
  }
  const double p = rng.uniform();
  if (p < r.checkered_probability) {
    s.gate.pattern = GatePattern::checkered;
    s.gate.segments = 2 * static_cast<int>(rng.uniform(2, 6));
    s.gate.second =
        rng.uniform() < 0.5 ? cv::Vec3d::all(rng.uniform() < 0.5 ? 20 : 235) : random_gate_colour(rng);
  } else if (p < r.checkered_probability + r.banner_probability) {
    s.gate.pattern = GatePattern::banner;
    s.gate.second = random_gate_colour(rng);
  }
  s.noise_sigma = rng.uniform(0.0, r.noise_sigma_max);
  if (rng.uniform() < r.blur_probability) s.blur_sigma_px = rng.uniform(0.3, 1.1);
  if (rng.uniform() < r.motion_blur_probability)
    s.omega_frd_radps = Eigen::Vector3d(rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(-3, 3));
  return s;
}

/// The style's extra sensor effects (blur, then noise), deterministic for (seed, frame index).
inline void apply_style_effects(cv::Mat& img, const FrameStyle& s, std::uint64_t seed,
                                std::uint64_t frame_index) {
  if (s.blur_sigma_px > 0.0) cv::GaussianBlur(img, img, cv::Size(0, 0), s.blur_sigma_px);
  if (s.noise_sigma > 0.0) {
    cv::RNG rng(hash_words(seed, frame_index, 0x6e7332ull));
    cv::Mat n(img.size(), CV_16SC3);
    rng.fill(n, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(s.noise_sigma));
    cv::Mat f;
    img.convertTo(f, CV_16SC3);
    f += n;
    f.convertTo(img, CV_8UC3);
  }
}

}  // namespace racetick::sim::detail
