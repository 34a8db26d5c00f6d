// Labelled gate datasets from the renderer: seeded body poses around and along a track (towards the
// next gate, close to it, or anywhere above the track), the keypoint convention of the labels (TL TR
// BR BL as the image shows them: a gate seen from its back is mirrored) and one label line in the
// Ultralytics YOLO pose layout (class, box, four keypoints with visibility, all normalised).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>

#include "racetick/sim/frame_truth.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// How far a sampled pose strays from the line to the next gate (the defaults: a racing line).
struct PoseSpread {
  double along_min = 0.05, along_max = 0.85;  ///< fraction of the way from the previous gate
  double across_m = 1.2;
  double vertical_m = 0.6;
  double yaw_rad = 0.21;
  double pitch_rad = 0.14;
  double roll_rad = 0.26;
};

/// A body pose on the way to gate `next`: a point on the segment from the previous gate (or the start)
/// to it, the nose on the gate (the camera's up-tilt compensated by pitching down), plus uniform
/// offsets within `spread`. Never below 0.4 m.
inline Eigen::Isometry3d pose_towards_gate(const Track& track, std::size_t next, Rng& rng,
                                           const PoseSpread& spread = {},
                                           double up_tilt_rad = 20.0 * std::numbers::pi / 180.0) {
  const Eigen::Vector3d to = track.gates[next].p_world_ned_m;
  const Eigen::Vector3d from = next == 0 ? track.start_p_world_ned_m : track.gates[next - 1].p_world_ned_m;
  const double u = rng.uniform(spread.along_min, spread.along_max);
  Eigen::Vector3d p = from + u * (to - from);
  const Eigen::Vector3d dir = (to - from).normalized();
  Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(dir);
  if (across.norm() < 1e-6) across = Eigen::Vector3d::UnitY();
  across.normalize();
  p += rng.uniform(-spread.across_m, spread.across_m) * across +
       Eigen::Vector3d(0, 0, rng.uniform(-spread.vertical_m, spread.vertical_m));
  if (p.z() > -0.4) p.z() = -0.4;  // stay above the ground
  const Eigen::Vector3d d = to - p;
  const double yaw = std::atan2(d.y(), d.x()) + rng.uniform(-spread.yaw_rad, spread.yaw_rad);
  const double elevation = std::atan2(-d.z(), std::hypot(d.x(), d.y()));
  const double pitch = elevation - up_tilt_rad + rng.uniform(-spread.pitch_rad, spread.pitch_rad);
  const double roll = rng.uniform(-spread.roll_rad, spread.roll_rad);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T.translation() = p;
  return T;
}

/// A random track for held-out data: 4-8 gates 8-16 m apart, each turning -60..60 deg from the last,
/// 1.5-4 m up, facing along the path. Deterministic for the seed.
inline Track random_track(std::uint64_t seed) {
  Rng rng(hash_words(seed, 0x747261636bull));
  Track t;
  t.name = "random_" + std::to_string(seed);
  t.start_p_world_ned_m = Eigen::Vector3d(0, 0, -1.5);
  const int n = 4 + static_cast<int>(rng.next_u64() % 5);
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double heading = 0.0;
  for (int i = 0; i < n; ++i) {
    heading += i == 0 ? 0.0 : rng.uniform(-1.05, 1.05);
    p += rng.uniform(8.0, 16.0) * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    GateSpec g;
    g.id = i;
    g.p_world_ned_m = Eigen::Vector3d(p.x(), p.y(), -rng.uniform(1.5, 4.0));
    g.yaw_rad = heading + rng.uniform(-0.3, 0.3);
    t.gates.push_back(g);
  }
  return t;
}

/// `T_wb` banked further by `roll_rad` about its own body x axis (the nose keeps its direction).
inline Eigen::Isometry3d rolled_about_body_x(Eigen::Isometry3d T_wb, double roll_rad) {
  T_wb.linear() = T_wb.linear() * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T_wb;
}

/// Racing attitudes for a dataset: with `probability`, a pose is rolled further about the body's x
/// axis by a uniform angle in +-`max_rad`. The poses below roll at most 23-29 deg, while a racing
/// drone banks 60-100 deg in a turn (the trajectory pilot does) and sees the gates rotated as far in
/// the image; a network that never saw that returns corners half way between two labellings there.
struct RacingRoll {
  double probability = 0.0;
  double max_rad = 0.0;
};

/// A dataset pose: 55 % on the way to a gate (wide spread), 25 % close to it (passing through,
/// partial views), 20 % anywhere above the track looking roughly at a gate; then `racing` (off by
/// default: the same poses, draw for draw, as before it existed).
inline Eigen::Isometry3d dataset_pose(const Track& track, Rng& rng, const RacingRoll& racing = {}) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto next = static_cast<std::size_t>(rng.next_u64() % track.gates.size());
  const double kind = rng.uniform();
  if (kind < 0.55) {
    T = pose_towards_gate(track, next, rng, {-0.1, 0.95, 2.5, 1.2, 0.5, 0.25, 0.45});
  } else if (kind < 0.8) {
    T = pose_towards_gate(track, next, rng, {0.75, 1.0, 1.0, 0.6, 0.4, 0.2, 0.4});
  } else {
    Eigen::Vector2d lo = track.start_p_world_ned_m.head<2>(), hi = lo;
    for (const auto& g : track.gates) {
      lo = lo.cwiseMin(g.p_world_ned_m.head<2>());
      hi = hi.cwiseMax(g.p_world_ned_m.head<2>());
    }
    const Eigen::Vector3d p(rng.uniform(lo.x() - 5, hi.x() + 5), rng.uniform(lo.y() - 5, hi.y() + 5),
                            -rng.uniform(0.5, 8.0));
    const Eigen::Vector3d d = track.gates[next].p_world_ned_m - p;
    const double yaw = std::atan2(d.y(), d.x()) + rng.uniform(-1.0, 1.0);
    const double pitch = std::atan2(-d.z(), std::hypot(d.x(), d.y())) - 0.35 + rng.uniform(-0.3, 0.3);
    T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(rng.uniform(-0.5, 0.5), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    T.translation() = p;
  }
  if (racing.probability > 0.0 && rng.uniform() < racing.probability)
    T = rolled_about_body_x(T, rng.uniform(-racing.max_rad, racing.max_rad));
  return T;
}

/// True when the four points TL TR BR BL run clockwise on screen (image y down): the gate is seen
/// from its front. From its back the same corners run anticlockwise.
inline bool clockwise_on_screen(const std::array<Eigen::Vector2d, corner_count>& c) {
  double a = 0.0;
  for (std::size_t k = 0; k < corner_count; ++k) {
    const Eigen::Vector2d& p = c[k];
    const Eigen::Vector2d& q = c[(k + 1) % corner_count];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return a >= 0.0;
}

/// A gate's corners and their visibility in the keypoint convention (TL TR BR BL as the image shows
/// them): a gate seen from its back looks like its front mirrored, so TL/TR and BL/BR swap.
struct ImageCorners {
  std::array<Eigen::Vector2d, corner_count> px;
  std::array<bool, corner_count> visible{};
  std::array<bool, corner_count> in_image{};
};

inline ImageCorners image_ordered(const GateTruth& g) {
  ImageCorners out{g.inner_corners_px, g.corner_visible, g.corner_in_image};
  const Eigen::Vector3d camera_in_gate = -g.R_cam_gate.transpose() * g.p_cam_gate_m;
  if (camera_in_gate.z() > 0.0) {  // behind the gate plane (gate z = direction of passage)
    constexpr std::array<std::size_t, corner_count> swap{1, 0, 3, 2};
    for (std::size_t k = 0; k < corner_count; ++k) {
      out.px[k] = g.inner_corners_px[swap[k]];
      out.visible[k] = g.corner_visible[swap[k]];
      out.in_image[k] = g.corner_in_image[swap[k]];
    }
  }
  return out;
}

/// Gates labelled in a dataset: all four corners in front of the camera and a box of at least
/// min_box_px on both sides.
inline bool labelled(const GateTruth& g, int width, int height, double min_box_px = 3.0) {
  return g.in_front && g.bbox.w * width >= min_box_px && g.bbox.h * height >= min_box_px;
}

/// One Ultralytics YOLO pose label line: `class cx cy w h` then `x y v` per keypoint TL TR BR BL,
/// normalised by the image size; v = 2 visible, 1 in the image but occluded, 0 outside the image (its
/// coordinates are still written, they may lie outside [0, 1]).
inline std::string yolo_pose_label(const GateTruth& g, int width, int height, int class_id = 0) {
  const ImageCorners c = image_ordered(g);
  std::string line;
  char buf[96];
  std::snprintf(buf, sizeof buf, "%d %.6f %.6f %.6f %.6f", class_id, g.bbox.cx, g.bbox.cy, g.bbox.w,
                g.bbox.h);
  line += buf;
  for (std::size_t k = 0; k < corner_count; ++k) {
    const int v = c.visible[k] ? 2 : (c.in_image[k] ? 1 : 0);
    std::snprintf(buf, sizeof buf, " %.6f %.6f %d", c.px[k].x() / width, c.px[k].y() / height, v);
    line += buf;
  }
  return line;
}

}  // namespace racetick::sim
