// Distractors: non-gate objects of gate-like colour standing on the ground (the vq2 look's), placed
// from a seed around a track and away from its flight path, so colour alone cannot tell a gate; and
// (domain randomisation) gate-like ones near the gates: frames of other proportions, partial frames,
// banners and poles.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

enum class DistractorKind : std::uint8_t {
  box,    ///< a box (yawed), half_size_m
  frame,  ///< a vertical rectangular frame in its x-z plane: the bars of frame_bars around an opening
};

/// Bits of Distractor::frame_bars.
inline constexpr unsigned frame_bar_top = 1, frame_bar_bottom = 2, frame_bar_left = 4, frame_bar_right = 8;

/// A non-gate object in the scene: an axis-aligned (in yaw) box standing on the ground, or a frame.
struct Distractor {
  Eigen::Vector3d centre_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size_m = Eigen::Vector3d::Constant(0.5);  ///< along its own x, y, z
  double yaw_rad = 0.0;
  cv::Vec3d bgr{0, 128, 255};
  DistractorKind kind = DistractorKind::box;
  /// frame: half the opening along x and z, the bar width and depth, which bars exist.
  Eigen::Vector2d opening_half_m = Eigen::Vector2d::Constant(0.5);
  double bar_m = 0.2;
  double bar_depth_m = 0.1;
  unsigned frame_bars = frame_bar_top | frame_bar_bottom | frame_bar_left | frame_bar_right;
};

/// A fingerprint of what distractor placement depends on: the seed, the count and the gate positions
/// (to the millimetre).
inline std::uint64_t distractor_fingerprint(const Track& track, std::uint64_t seed, int count) {
  std::uint64_t fp = hash_words(seed, track.gates.size(), static_cast<std::uint64_t>(count));
  for (const auto& g : track.gates) {
    for (int k = 0; k < 3; ++k)
      fp = hash_words(fp, static_cast<std::uint64_t>(std::llround(g.p_world_ned_m[k] * 1000.0)));
  }
  return fp;
}

/// Horizontal distance of p to the flight path start -> gate 0 -> ... -> last -> gate 0.
inline double distance_to_path(const Track& track, const Eigen::Vector2d& p) {
  auto seg_dist = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const Eigen::Vector2d ab = b - a;
    const double L2 = ab.squaredNorm();
    const double t = L2 > 0 ? std::clamp((p - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).norm();
  };
  double d = seg_dist(track.start_p_world_ned_m.head<2>(), track.gates[0].p_world_ned_m.head<2>());
  for (std::size_t i = 0; i < track.gates.size(); ++i) {
    d = std::min(d, seg_dist(track.gates[i].p_world_ned_m.head<2>(),
                             track.gates[(i + 1) % track.gates.size()].p_world_ned_m.head<2>()));
  }
  return d;
}

/// Up to `count` distractors (fewer when 4000 random tries do not find room) inside the track's
/// bounding box plus 8 m, each more than 3.5 m from the path start -> gate 0 -> ... -> last -> gate 0;
/// poles and boxes, mostly gate-orange, some gate-grey. Deterministic for (track, seed, count).
inline std::vector<Distractor> place_distractors(const Track& track, std::uint64_t seed, int count) {
  std::vector<Distractor> out;
  if (count <= 0 || track.gates.empty()) return out;
  const std::uint64_t fp = distractor_fingerprint(track, seed, count);
  Eigen::Vector2d lo = track.start_p_world_ned_m.head<2>(), hi = lo;
  for (const auto& g : track.gates) {
    lo = lo.cwiseMin(g.p_world_ned_m.head<2>());
    hi = hi.cwiseMax(g.p_world_ned_m.head<2>());
  }
  lo -= Eigen::Vector2d::Constant(8.0);
  hi += Eigen::Vector2d::Constant(8.0);
  Rng rng(hash_words(seed, 0x64697374ull, fp));
  for (int tries = 0; tries < 4000 && static_cast<int>(out.size()) < count; ++tries) {
    const Eigen::Vector2d p(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()));
    if (!(distance_to_path(track, p) > 3.5)) continue;
    Distractor d;
    const bool pole = rng.uniform() < 0.45;
    if (pole) {
      const double r = rng.uniform(0.08, 0.18), h = rng.uniform(1.5, 4.5);
      d.half_size_m = Eigen::Vector3d(r, r, 0.5 * h);
    } else {
      d.half_size_m = Eigen::Vector3d(rng.uniform(0.25, 0.7), rng.uniform(0.25, 0.7), rng.uniform(0.25, 0.8));
    }
    d.centre_world_ned_m = Eigen::Vector3d(p.x(), p.y(), -d.half_size_m.z());
    d.yaw_rad = rng.uniform(0.0, 2.0 * std::numbers::pi);
    if (rng.uniform() < 0.7) {
      d.bgr = cv::Vec3d(rng.uniform(0, 40), rng.uniform(100, 160), rng.uniform(210, 255));
    } else {
      const double g = rng.uniform(90, 150);
      d.bgr = cv::Vec3d(g, g, g);
    }
    out.push_back(d);
  }
  return out;
}

/// Up to `count` gate-like distractors 2-10 m from the gates and more than 1.5 m from the flight
/// path: frames whose opening is far from square (ratio >= 1.5), partial frames (one or two bars
/// missing), banners above the ground and poles; half of them in `gate_bgr`, the rest in random
/// colours. Deterministic for (track, seed, count).
inline std::vector<Distractor> place_gate_like_distractors(const Track& track, std::uint64_t seed, int count,
                                                           const cv::Vec3d& gate_bgr) {
  std::vector<Distractor> out;
  if (count <= 0 || track.gates.empty()) return out;
  Rng rng(hash_words(seed, 0x676c696b65ull, distractor_fingerprint(track, seed, count)));
  for (int tries = 0; tries < 2000 && static_cast<int>(out.size()) < count; ++tries) {
    const auto gi = static_cast<std::size_t>(rng.next_u64() % track.gates.size());
    const double a = rng.uniform(0.0, 2.0 * std::numbers::pi), r = rng.uniform(2.0, 10.0);
    const Eigen::Vector2d p =
        track.gates[gi].p_world_ned_m.head<2>() + r * Eigen::Vector2d(std::cos(a), std::sin(a));
    if (distance_to_path(track, p) < 1.5) continue;
    Distractor d;
    d.yaw_rad = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const double kind = rng.uniform();
    double bottom_m = 0.0;  // height of the object's lowest point above the ground
    if (kind < 0.5) {
      d.kind = DistractorKind::frame;
      d.bar_m = rng.uniform(0.06, 0.35);
      d.bar_depth_m = rng.uniform(0.05, 0.3);
      const double w = rng.uniform(0.3, 1.6);
      const bool partial = rng.uniform() < 0.4;
      double ratio = partial ? rng.uniform(0.6, 1.6) : rng.uniform(1.5, 3.0);
      if (rng.uniform() < 0.5) ratio = 1.0 / ratio;
      d.opening_half_m = Eigen::Vector2d(w, w * ratio);
      if (partial) {
        const unsigned drop = 1u << (rng.next_u64() % 4);
        const unsigned drop2 = rng.uniform() < 0.3 ? 1u << (rng.next_u64() % 4) : 0u;
        d.frame_bars &= ~(drop | drop2);
      }
      d.half_size_m = Eigen::Vector3d(d.opening_half_m.x() + d.bar_m, 0.5 * d.bar_depth_m,
                                      d.opening_half_m.y() + d.bar_m);
      bottom_m = rng.uniform() < 0.5 ? 0.0 : rng.uniform(0.3, 3.0);
    } else if (kind < 0.75) {
      d.half_size_m = Eigen::Vector3d(rng.uniform(0.8, 2.5), rng.uniform(0.01, 0.04), rng.uniform(0.2, 0.6));
      bottom_m = rng.uniform(1.0, 4.0);
    } else {
      const double pr = rng.uniform(0.04, 0.15);
      d.half_size_m = Eigen::Vector3d(pr, pr, 0.5 * rng.uniform(1.5, 5.0));
    }
    d.centre_world_ned_m = Eigen::Vector3d(p.x(), p.y(), -(bottom_m + d.half_size_m.z()));
    d.bgr = rng.uniform() < 0.5 ? gate_bgr
                                : cv::Vec3d(rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255));
    out.push_back(d);
  }
  return out;
}

}  // namespace racetick::sim
