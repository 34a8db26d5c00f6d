// Distractors: non-gate objects of gate-like colour standing on the ground (the vq2 look's), placed
// from a seed around a track and away from its flight path, so colour alone cannot tell a gate.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// A non-gate object in the scene: an axis-aligned (in yaw) box standing on the ground.
struct Distractor {
  Eigen::Vector3d centre_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size_m = Eigen::Vector3d::Constant(0.5);  ///< along its own x, y, z
  double yaw_rad = 0.0;
  cv::Vec3d bgr{0, 128, 255};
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
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> segs;
  segs.emplace_back(track.start_p_world_ned_m.head<2>(), track.gates[0].p_world_ned_m.head<2>());
  for (std::size_t i = 0; i < track.gates.size(); ++i) {
    segs.emplace_back(track.gates[i].p_world_ned_m.head<2>(),
                      track.gates[(i + 1) % track.gates.size()].p_world_ned_m.head<2>());
  }
  auto seg_dist = [](const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const Eigen::Vector2d ab = b - a;
    const double L2 = ab.squaredNorm();
    const double t = L2 > 0 ? std::clamp((p - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).norm();
  };
  Rng rng(hash_words(seed, 0x64697374ull, fp));
  for (int tries = 0; tries < 4000 && static_cast<int>(out.size()) < count; ++tries) {
    const Eigen::Vector2d p(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()));
    bool ok = true;
    for (const auto& s : segs) ok = ok && seg_dist(p, s.first, s.second) > 3.5;
    if (!ok) continue;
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

}  // namespace racetick::sim
