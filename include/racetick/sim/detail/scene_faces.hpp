// The renderer's objects as faces to paint: each gate's four bars (boxes; emissive in the vq1 look,
// with a glow ring behind them) and the distractor boxes, back faces culled, shaded by a fixed sun,
// in the camera frame with their painter's depth and owner (for ground truth and occlusion).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstddef>
#include <opencv2/core.hpp>
#include <vector>

#include "racetick/core/gate.hpp"
#include "racetick/sim/detail/frame_style.hpp"
#include "racetick/sim/detail/scene_lighting.hpp"
#include "racetick/sim/distractors.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim::detail {

inline constexpr std::size_t quad_vertex_count = 4;
inline constexpr std::size_t box_face_count = 6;
inline constexpr std::size_t gate_bar_count = 4;
/// Objects farther than this from the camera are not drawn.
inline constexpr double draw_distance_m = 150.0;

/// A face to paint: its polygon in the camera frame, its plane, colour and owner.
struct Face {
  std::array<Eigen::Vector3d, quad_vertex_count> v;
  Eigen::Vector3d normal_cam;
  double depth = 0.0;  ///< distance of the centroid (painter's key)
  cv::Scalar bgr;
  int owner = -1;  ///< gate index >= 0, distractor distractor_owner(k), halo = gate index + halo_owner_offset
  bool occludes = true;
  std::vector<Eigen::Vector2d> poly_norm;  ///< after near clipping, normalised image coords
};
inline constexpr int halo_owner_offset = 100000;
[[nodiscard]] inline int distractor_owner(std::size_t k) noexcept {
  return -static_cast<int>(k) - 2;
}

/// A box in an object's frame: centre and half extents along the object's axes.
struct Box {
  Eigen::Vector3d centre;
  Eigen::Vector3d half;
};

/// The four bars of a gate's frame (top, bottom, left, right) in the gate frame.
inline std::array<Box, gate_bar_count> gate_bars(const GateModel& gate) {
  const double hi = 0.5 * gate.inner_size_m;
  const double ho = 0.5 * gate.outer_size_m;
  const double w = ho - hi;
  const double d = 0.5 * gate.depth_m;
  const double mid = hi + 0.5 * w;
  return {Box{Eigen::Vector3d(0, -mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)},  // top
          Box{Eigen::Vector3d(0, mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)},   // bottom
          Box{Eigen::Vector3d(-mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)},  // left
          Box{Eigen::Vector3d(mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)}};  // right
}

/// The faces of one frame (storage reused from frame to frame).
class FaceList {
 public:
  void clear() noexcept { count_ = 0; }
  [[nodiscard]] std::size_t size() const noexcept { return count_; }
  [[nodiscard]] Face& operator[](std::size_t k) noexcept { return faces_[k]; }
  [[nodiscard]] const Face& operator[](std::size_t k) const noexcept { return faces_[k]; }
  void reserve(std::size_t n) { faces_.reserve(n); }

  Face& next() {
    if (count_ == faces_.size()) faces_.emplace_back();
    return faces_[count_++];
  }

  /// The front faces of a box at (R_cam_obj, t_cam_obj). Emissive faces glow (front and back
  /// brightest); the others are lit by the sun. Colours are lit by `gain`. `pattern` (a gate's bar,
  /// `top_bar` for the banner) paints checker blocks or a banner just in front of the faces.
  void add_box(const Box& box, const Eigen::Matrix3d& R_cam_obj, const Eigen::Vector3d& t_cam_obj, int owner,
               const cv::Vec3d& base, bool emissive, const Eigen::Matrix3d& R_world_cam, double gain,
               const Eigen::Vector3d& sun_world = default_sun_world(), const GatePaint* pattern = nullptr,
               bool top_bar = false) {
    static constexpr std::array<std::array<int, 3>, box_face_count> axes{
        {{0, 1, 2}, {0, 1, 2}, {1, 2, 0}, {1, 2, 0}, {2, 0, 1}, {2, 0, 1}}};
    for (std::size_t f = 0; f < box_face_count; ++f) {
      const int a = axes[f][0];  // normal axis
      const int b = axes[f][1];
      const int c = axes[f][2];
      const double sign = (f % 2 == 0) ? 1.0 : -1.0;
      Eigen::Vector3d nrm_obj = Eigen::Vector3d::Zero();
      nrm_obj[a] = sign;
      const Eigen::Vector3d nrm_cam = R_cam_obj * nrm_obj;
      Eigen::Vector3d centre_obj = box.centre;
      centre_obj[a] += sign * box.half[a];
      const Eigen::Vector3d centre_cam = R_cam_obj * centre_obj + t_cam_obj;
      if (nrm_cam.dot(centre_cam) >= 0.0) continue;  // back face
      Face& face = next();
      for (std::size_t k = 0; k < quad_vertex_count; ++k) {
        Eigen::Vector3d p = centre_obj;
        p[b] += square_[k][0] * box.half[b];
        p[c] += square_[k][1] * box.half[c];
        face.v[k] = R_cam_obj * p + t_cam_obj;
      }
      face.normal_cam = nrm_cam;
      face.depth = centre_cam.norm();
      face.owner = owner;
      face.occludes = true;
      double shade;
      if (emissive) {
        shade = (a == 2) ? 1.0 : 0.78;  // front/back faces brightest, the sides a little darker
      } else {
        const double lambert = std::max(0.0, -(R_world_cam * nrm_cam).dot(sun_world));
        shade = 0.45 + 0.65 * lambert;
      }
      face.bgr = lit(base, gain, shade);
      if (pattern != nullptr && pattern->pattern != GatePattern::solid) {
        const FaceFrame ff{a, b, c, sign, nrm_cam, face.depth, owner};
        add_decals(box, ff, R_cam_obj, t_cam_obj, *pattern, top_bar, lit(pattern->second, gain, shade));
      }
    }
  }

  /// Every gate's bars painted with `paint` (emissive: with a glow ring, the vq1 look) and every
  /// distractor, seen from T_cam_world, lit by `sun_world`.
  void collect(const Track& track, const GateModel& gate, const std::array<Box, gate_bar_count>& bars,
               const std::vector<Distractor>& distractors, const Eigen::Isometry3d& T_cam_world,
               const GatePaint& paint, double gain, const Eigen::Vector3d& sun_world = default_sun_world()) {
    clear();
    const Eigen::Matrix3d R_world_cam = T_cam_world.linear().transpose();
    const cv::Vec3d gate_bgr = paint.base;
    const bool vq1 = paint.emissive;
    const GatePaint* pattern = paint.pattern == GatePattern::solid ? nullptr : &paint;
    for (std::size_t i = 0; i < track.gates.size(); ++i) {
      const Eigen::Isometry3d T_cam_gate = T_cam_world * track.T_world_gate(i);
      const Eigen::Vector3d t = T_cam_gate.translation();
      if (t.norm() > draw_distance_m) continue;
      const Eigen::Matrix3d R = T_cam_gate.linear();
      const std::size_t first_bar_face = count_;
      for (std::size_t k = 0; k < bars.size(); ++k) {
        add_box(bars[k], R, t, static_cast<int>(i), gate_bgr, vq1, R_world_cam, gain, sun_world, pattern,
                k == 0);
      }
      // The painter's key of the farthest bar face: the glow is painted just before it, so it stays
      // behind all of its own gate's bars also in oblique views (where a far bar's face can lie
      // more than a metre behind the gate's centre).
      double farthest_bar_m = t.norm();
      for (std::size_t k = first_bar_face; k < count_; ++k)
        farthest_bar_m = std::max(farthest_bar_m, faces_[k].depth);
      if (vq1) add_glow(gate, R, t, static_cast<int>(i), farthest_bar_m + 0.01, gain);
    }
    for (std::size_t k = 0; k < distractors.size(); ++k) {
      const Distractor& d = distractors[k];
      const Eigen::Matrix3d R_world_obj =
          Eigen::AngleAxisd(d.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Eigen::Matrix3d R = T_cam_world.linear() * R_world_obj;
      const Eigen::Vector3d t = T_cam_world * d.centre_world_ned_m;
      if (t.norm() > draw_distance_m) continue;
      if (d.kind == DistractorKind::frame) {
        for (const Box& b : frame_distractor_bars(d))
          if (b.half.x() > 0.0)
            add_box(b, R, t, distractor_owner(k), d.bgr, false, R_world_cam, gain, sun_world);
        continue;
      }
      add_box(Box{Eigen::Vector3d::Zero(), d.half_size_m}, R, t, distractor_owner(k), d.bgr, false,
              R_world_cam, gain, sun_world);
    }
  }

  /// Face indices far to near (the painter's order; ties by index, deterministic).
  const std::vector<std::size_t>& painter_order() {
    order_.clear();
    for (std::size_t k = 0; k < count_; ++k) order_.push_back(k);
    std::sort(order_.begin(), order_.end(), [this](std::size_t a, std::size_t b) {
      if (faces_[a].depth != faces_[b].depth) return faces_[a].depth > faces_[b].depth;
      return a < b;
    });
    return order_;
  }

 private:
  // A face being painted: its normal axis a and in-face axes b, c of the box, the side, the camera
  // normal, its painter's depth and owner.
  struct FaceFrame {
    int a, b, c;
    double sign;
    Eigen::Vector3d normal_cam;
    double depth;
    int owner;
  };

  // A frame distractor's bars in its own frame (top, bottom, left, right; half.x() = 0: no bar).
  static std::array<Box, gate_bar_count> frame_distractor_bars(const Distractor& d) {
    const double iw = d.opening_half_m.x(), ih = d.opening_half_m.y(), bw = d.bar_m, hd = 0.5 * d.bar_depth_m;
    std::array<Box, gate_bar_count> out{
        Box{Eigen::Vector3d(0, 0, -(ih + 0.5 * bw)), Eigen::Vector3d(iw + bw, hd, 0.5 * bw)},
        Box{Eigen::Vector3d(0, 0, ih + 0.5 * bw), Eigen::Vector3d(iw + bw, hd, 0.5 * bw)},
        Box{Eigen::Vector3d(-(iw + 0.5 * bw), 0, 0), Eigen::Vector3d(0.5 * bw, hd, ih)},
        Box{Eigen::Vector3d(iw + 0.5 * bw, 0, 0), Eigen::Vector3d(0.5 * bw, hd, ih)}};
    const std::array<unsigned, gate_bar_count> bit{frame_bar_top, frame_bar_bottom, frame_bar_left,
                                                   frame_bar_right};
    for (std::size_t k = 0; k < out.size(); ++k)
      if ((d.frame_bars & bit[k]) == 0) out[k].half.x() = 0.0;
    return out;
  }

  // Checker blocks (along the bar's long axis; two rows on its front and back) or a banner (the middle
  // half of the top bar's front and back) 1 mm in front of face `ff`, painted right after it.
  void add_decals(const Box& box, const FaceFrame& ff, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                  const GatePaint& paint, bool top_bar, const cv::Scalar& colour) {
    const int L = box.half[ff.b] >= box.half[ff.c] ? ff.b : ff.c;
    const int O = L == ff.b ? ff.c : ff.b;
    const bool front = ff.a == 2;
    auto quad = [&](double u0, double u1, double w0, double w1) {
      Face& d = next();
      const std::array<std::array<double, 2>, quad_vertex_count> uv{{{u0, w0}, {u1, w0}, {u1, w1}, {u0, w1}}};
      for (std::size_t k = 0; k < quad_vertex_count; ++k) {
        Eigen::Vector3d p = box.centre;
        p[ff.a] += ff.sign * (box.half[ff.a] + 1e-3);
        p[L] += uv[k][0] * box.half[L];
        p[O] += uv[k][1] * box.half[O];
        d.v[k] = R * p + t;
      }
      d.normal_cam = ff.normal_cam;
      d.depth = ff.depth - 1e-6;
      d.owner = ff.owner;
      d.occludes = false;
      d.bgr = colour;
    };
    if (paint.pattern == GatePattern::banner) {
      if (top_bar && front) quad(-0.5, 0.5, -0.8, 0.8);
      return;
    }
    const int n = std::max(2, paint.segments), rows = front ? 2 : 1;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < rows; ++j) {
        if (((i + j) & 1) == 0) continue;
        const double u0 = -1.0 + 2.0 * i / n, u1 = -1.0 + 2.0 * (i + 1) / n;
        const double w0 = -1.0 + 2.0 * j / rows, w1 = -1.0 + 2.0 * (j + 1) / rows;
        quad(u0, u1, w0, w1);
      }
    }
  }

  // The glow: a flat, slightly larger light ring in the gate plane at painter's depth `depth`.
  void add_glow(const GateModel& gate, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int gate_index,
                double depth, double gain) {
    const double ho = 0.5 * gate.outer_size_m + 0.22, hi = 0.5 * gate.inner_size_m - 0.05;
    const double m = 0.5 * (ho + hi), hw = 0.5 * (ho - hi);
    const std::array<Box, gate_bar_count> ring{
        Box{Eigen::Vector3d(0, -m, 0), Eigen::Vector3d(ho, hw, 0)},
        Box{Eigen::Vector3d(0, m, 0), Eigen::Vector3d(ho, hw, 0)},
        Box{Eigen::Vector3d(-m, 0, 0), Eigen::Vector3d(hw, hi + 0.0, 0)},
        Box{Eigen::Vector3d(m, 0, 0), Eigen::Vector3d(hw, hi + 0.0, 0)}};
    for (const Box& b : ring) {
      Face& face = next();
      for (std::size_t k = 0; k < quad_vertex_count; ++k) {
        face.v[k] =
            R * (b.centre + Eigen::Vector3d(square_[k][0] * b.half.x(), square_[k][1] * b.half.y(), 0.0)) + t;
      }
      face.normal_cam = R.col(2);
      face.depth = depth;  // always behind its own gate's bars
      face.owner = gate_index + halo_owner_offset;
      face.occludes = false;
      face.bgr = lit(cv::Vec3d(70, 175, 255), gain, 1.0);
    }
  }

  // Corners of a unit square, in the order of a face's vertices.
  static constexpr std::array<std::array<double, 2>, quad_vertex_count> square_{
      {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};

  std::vector<Face> faces_;
  std::size_t count_ = 0;
  std::vector<std::size_t> order_;
};

}  // namespace racetick::sim::detail
