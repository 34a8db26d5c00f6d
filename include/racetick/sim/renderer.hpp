// Camera renderer for the simulator: BGR frames of a track seen from a body pose through the library's
// Camera (intrinsics, distortion, mount), plus exact per-frame ground truth (gate ids, inner corners,
// boxes, visibility, gate pose in the camera frame). Polygon painter over precomputed colours: fast.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/sim/gate_projection.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// vq1: gates highlighted (glowing orange with a halo) on a darker scene. vq2: plain grey gates,
/// lighting changes, distractor objects of gate-like colour, no visual aids.
enum class Look { vq1, vq2 };

struct RenderOptions {
  Look look = Look::vq1;
  double noise_sigma = 2.0;        ///< sensor noise, grey levels (std dev, per channel)
  bool motion_blur = false;        ///< blur along the image motion caused by the body rates
  double exposure_time_s = 0.006;  ///< used by the motion blur
  double exposure_jitter = 0.0;    ///< relative std dev of a per-frame exposure gain (0.1 = 10 %)
  int distractors = -1;            ///< number of distractor objects; -1 = the look's default (vq1 0, vq2 12)
  double lighting_variation = -1;  ///< amplitude of slow scene brightness changes; -1 = look default
  double lighting_period_s = 6.0;  ///< period of those changes (frame time = frame_index / camera rate)
  bool ground_texture = true;      ///< checker tiles on the ground (motion cues; not a flat colour)
  double ground_tile_m = 4.0;
  double ground_range_m = 70.0;  ///< tiles drawn up to this horizontal distance
  double near_plane_m = 0.05;    ///< polygons are clipped at z = near_plane_m in the camera frame
};

/// Ground truth of one gate in one frame.
struct GateTruth {
  int gate_id = -1;
  /// Inner opening corners, TL TR BR BL, distorted pixels, also when outside the image
  /// (meaningless for corners behind the camera: see in_front).
  std::array<Eigen::Vector2d, 4> inner_corners_px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                                  Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<bool, 4> corner_in_image{false, false, false, false};  ///< in front and inside the image
  bool in_front = false;        ///< all four inner corners in front of the near plane
  bool fully_visible = false;   ///< all 4 inner corners in image, in front, not occluded by a nearer object
  BBoxNorm bbox;                ///< YOLO box of the (near-clipped) inner opening, clipped to the image
  double inner_width_px = 0.0;  ///< mean length of the top and bottom inner edges
  Eigen::Vector3d p_cam_gate_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_cam_gate = Eigen::Matrix3d::Identity();
};

struct FrameTruth {
  std::vector<GateTruth> gates;       ///< gates whose frame overlaps the image, in track order
  std::vector<BBoxNorm> distractors;  ///< boxes of visible distractors (never a gate id)
};

/// A non-gate object in the scene (vq2 distractors): an axis-aligned (in yaw) box standing on the ground.
struct Distractor {
  Eigen::Vector3d centre_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size_m = Eigen::Vector3d::Constant(0.5);  ///< along its own x, y, z
  double yaw_rad = 0.0;
  cv::Vec3d bgr{0, 128, 255};
};

class Renderer {
 public:
  Renderer(Camera camera, GateModel gate, RenderOptions options, std::uint64_t seed)
      : camera_(std::move(camera)), gate_(gate), options_(options), seed_(seed) {
    const auto& in = camera_.intrinsics;
    width_ = in.width_px;
    height_ = in.height_px;
    distorted_ = in.has_distortion();
    if (options_.distractors < 0) options_.distractors = options_.look == Look::vq2 ? 12 : 0;
    if (options_.lighting_variation < 0)
      options_.lighting_variation = options_.look == Look::vq2 ? 0.25 : 0.0;
    setup_guard_rect();
    setup_noise();
    setup_bars();
    faces_.reserve(256);
    order_.reserve(256);
  }

  [[nodiscard]] const Camera& camera() const noexcept { return camera_; }
  [[nodiscard]] const GateModel& gate_model() const noexcept { return gate_; }
  [[nodiscard]] const RenderOptions& options() const noexcept { return options_; }
  /// Distractors of the last rendered track (placed from the seed, away from the flight path).
  [[nodiscard]] const std::vector<Distractor>& distractors() const noexcept { return distractors_; }

  /// Renders the frame seen from body pose T_world_body into out_bgr (CV_8UC3, camera size) and returns
  /// the ground truth. Deterministic for (seed, frame_index). omega_frd_radps drives the motion blur.
  FrameTruth render(const Track& track, const Eigen::Isometry3d& T_world_body, std::uint64_t frame_index,
                    cv::Mat& out_bgr, const Eigen::Vector3d& omega_frd_radps = Eigen::Vector3d::Zero()) {
    ensure_distractors(track);
    out_bgr.create(height_, width_, CV_8UC3);
    const Eigen::Isometry3d T_world_cam = T_world_body * camera_.T_body_cam;
    T_cam_world_ = T_world_cam.inverse();
    cam_pos_world_ = T_world_cam.translation();
    gain_ = frame_gain(frame_index);
    frame_index_ = frame_index;

    draw_background(out_bgr);
    if (options_.ground_texture) draw_ground_tiles(out_bgr);
    collect_faces(track);
    draw_faces(out_bgr);

    FrameTruth truth;
    truth.gates.reserve(track.gates.size());
    for (std::size_t i = 0; i < track.gates.size(); ++i) {
      GateTruth g;
      if (gate_truth(track, i, g)) truth.gates.push_back(g);
    }
    distractor_truth(truth.distractors);

    if (options_.motion_blur) apply_motion_blur(out_bgr, omega_frd_radps);
    apply_noise(out_bgr, frame_index);
    return truth;
  }

  /// Projects a camera-frame point with the camera's distortion (same as cv::projectPoints).
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const noexcept {
    return camera_.project(p_cam);
  }

 private:
  // A face to paint: its polygon in the camera frame, its plane, colour and owner.
  struct Face {
    std::array<Eigen::Vector3d, 4> v;
    Eigen::Vector3d normal_cam;
    double depth = 0.0;  ///< distance of the centroid (painter's key)
    cv::Scalar bgr;
    int owner = -1;  ///< gate index >= 0, distractor -(k+2), halo = gate index + halo_owner_offset
    bool occludes = true;
    std::vector<Eigen::Vector2d> poly_norm;  ///< after near clipping, normalised image coords
  };
  static constexpr int halo_owner_offset = 100000;

  struct Box {
    Eigen::Vector3d centre;
    Eigen::Vector3d half;
  };

  // ---------- setup ----------
  void setup_guard_rect() {
    const auto& in = camera_.intrinsics;
    if (!distorted_) {
      const double m = 2.0;  // px margin so the clipped fill covers the border pixels
      gx0_ = (-m - in.cx_px) / in.fx_px;
      gx1_ = (width_ + m - in.cx_px) / in.fx_px;
      gy0_ = (-m - in.cy_px) / in.fy_px;
      gy1_ = (height_ + m - in.cy_px) / in.fy_px;
      return;
    }
    // Undistort the image border and take its bounding box (plus a margin): inside it the distortion
    // polynomial is well behaved, and its distorted image covers the whole frame.
    std::vector<cv::Point2d> border;
    const int n = 40;
    for (int k = 0; k <= n; ++k) {
      const double a = static_cast<double>(k) / n;
      border.emplace_back(a * width_, 0.0);
      border.emplace_back(a * width_, height_);
      border.emplace_back(0.0, a * height_);
      border.emplace_back(width_, a * height_);
    }
    cv::Matx33d K(in.fx_px, 0, in.cx_px, 0, in.fy_px, in.cy_px, 0, 0, 1);
    std::vector<double> dist(in.distortion.begin(), in.distortion.end());
    std::vector<cv::Point2d> und;
    cv::undistortPoints(border, und, K, dist);
    gx0_ = gy0_ = std::numeric_limits<double>::infinity();
    gx1_ = gy1_ = -std::numeric_limits<double>::infinity();
    for (const auto& p : und) {
      gx0_ = std::min(gx0_, p.x);
      gx1_ = std::max(gx1_, p.x);
      gy0_ = std::min(gy0_, p.y);
      gy1_ = std::max(gy1_, p.y);
    }
    const double mx = 0.06 * (gx1_ - gx0_), my = 0.06 * (gy1_ - gy0_);
    gx0_ -= mx;
    gx1_ += mx;
    gy0_ -= my;
    gy1_ += my;
  }

  void setup_noise() {
    if (options_.noise_sigma <= 0.0) return;
    // A Gaussian noise texture larger than the frame, split into a positive and a negative part so
    // it can be applied with two saturating 8-bit passes; each frame uses a different offset.
    const int pad = 96;
    noise_pos_.create(height_ + pad, width_ + pad, CV_8UC3);
    noise_neg_.create(height_ + pad, width_ + pad, CV_8UC3);
    Rng rng(hash_words(seed_, 0x6e6f697365ull));
    for (int y = 0; y < noise_pos_.rows; ++y) {
      auto* pp = noise_pos_.ptr<std::uint8_t>(y);
      auto* pn = noise_neg_.ptr<std::uint8_t>(y);
      for (int x = 0; x < noise_pos_.cols * 3; ++x) {
        const double v = std::clamp(std::round(rng.normal() * options_.noise_sigma), -255.0, 255.0);
        pp[x] = static_cast<std::uint8_t>(v > 0 ? v : 0);
        pn[x] = static_cast<std::uint8_t>(v < 0 ? -v : 0);
      }
    }
    noise_pad_ = pad;
  }

  void setup_bars() {
    const double hi = 0.5 * gate_.inner_size_m;
    const double ho = 0.5 * gate_.outer_size_m;
    const double w = ho - hi;
    const double d = 0.5 * gate_.depth_m;
    const double mid = hi + 0.5 * w;
    bars_[0] = {Eigen::Vector3d(0, -mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)};  // top
    bars_[1] = {Eigen::Vector3d(0, mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)};   // bottom
    bars_[2] = {Eigen::Vector3d(-mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)};  // left
    bars_[3] = {Eigen::Vector3d(mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)};   // right
  }

  // Places distractors once per track (deterministic from the seed and the track's gates).
  void ensure_distractors(const Track& track) {
    std::uint64_t fp =
        hash_words(seed_, track.gates.size(), static_cast<std::uint64_t>(options_.distractors));
    for (const auto& g : track.gates) {
      for (int k = 0; k < 3; ++k)
        fp = hash_words(fp, static_cast<std::uint64_t>(std::llround(g.p_world_ned_m[k] * 1000.0)));
    }
    if (fp == track_fingerprint_ && track_fingerprint_valid_) return;
    track_fingerprint_ = fp;
    track_fingerprint_valid_ = true;
    distractors_.clear();
    if (options_.distractors <= 0 || track.gates.empty()) return;
    Eigen::Vector2d lo = track.start_p_world_ned_m.head<2>(), hi = lo;
    for (const auto& g : track.gates) {
      lo = lo.cwiseMin(g.p_world_ned_m.head<2>());
      hi = hi.cwiseMax(g.p_world_ned_m.head<2>());
    }
    lo -= Eigen::Vector2d::Constant(8.0);
    hi += Eigen::Vector2d::Constant(8.0);
    // Path segments (start -> gate 0 -> ... -> last -> gate 0) that distractors keep clear of.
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
    Rng rng(hash_words(seed_, 0x64697374ull, fp));
    for (int tries = 0; tries < 4000 && static_cast<int>(distractors_.size()) < options_.distractors;
         ++tries) {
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
        d.half_size_m =
            Eigen::Vector3d(rng.uniform(0.25, 0.7), rng.uniform(0.25, 0.7), rng.uniform(0.25, 0.8));
      }
      d.centre_world_ned_m = Eigen::Vector3d(p.x(), p.y(), -d.half_size_m.z());
      d.yaw_rad = rng.uniform(0.0, 2.0 * std::numbers::pi);
      // Mostly gate-orange, some gate-grey: colour alone cannot tell a gate from a distractor.
      if (rng.uniform() < 0.7) {
        d.bgr = cv::Vec3d(rng.uniform(0, 40), rng.uniform(100, 160), rng.uniform(210, 255));
      } else {
        const double g = rng.uniform(90, 150);
        d.bgr = cv::Vec3d(g, g, g);
      }
      distractors_.push_back(d);
    }
  }

  // ---------- per-frame lighting ----------
  [[nodiscard]] double frame_gain(std::uint64_t frame_index) const {
    double gain = 1.0;
    if (options_.lighting_variation > 0.0) {
      const double t = static_cast<double>(frame_index) / std::max(1.0, camera_.rate_hz);
      const double ph = static_cast<double>(mix64(seed_ ^ 0x6c69676874ull) % 6283) * 1e-3;
      gain *= 1.0 +
              options_.lighting_variation *
                  (0.7 * std::sin(2.0 * std::numbers::pi * t / options_.lighting_period_s + ph) +
                   0.3 * std::sin(2.0 * std::numbers::pi * t / (0.37 * options_.lighting_period_s) + 2 * ph));
    }
    if (options_.exposure_jitter > 0.0) {
      Rng rng(hash_words(seed_, frame_index, 0x6578706full));
      gain *= std::clamp(1.0 + options_.exposure_jitter * rng.normal(), 0.3, 2.0);
    }
    return std::clamp(gain, 0.2, 2.5);
  }
  [[nodiscard]] cv::Scalar lit(const cv::Vec3d& bgr, double factor = 1.0) const {
    const double g = gain_ * factor;
    return cv::Scalar(std::min(255.0, bgr[0] * g), std::min(255.0, bgr[1] * g), std::min(255.0, bgr[2] * g));
  }

  struct Palette {
    cv::Vec3d sky_zenith, sky_horizon, ground, ground_alt, fog;
  };
  [[nodiscard]] Palette palette() const {
    if (options_.look == Look::vq1) {
      return {{70, 38, 22}, {125, 105, 90}, {38, 50, 42}, {58, 74, 62}, {95, 92, 88}};
    }
    return {{225, 180, 130}, {225, 220, 212}, {70, 112, 96}, {92, 132, 112}, {190, 192, 190}};
  }

  // ---------- background ----------
  void draw_background(cv::Mat& img) {
    const Palette pal = palette();
    // World down in the camera frame: a direction d = (x, y, 1) points below the horizon iff n.d > 0.
    const Eigen::Vector3d n = T_cam_world_.linear() * Eigen::Vector3d::UnitZ();
    // Bands of constant n.d approximate elevation; many narrow bands read as a smooth gradient.
    constexpr int sky_bands = 18, ground_bands = 10;
    for (int k = 0; k < sky_bands; ++k) {
      const double a0 = static_cast<double>(k) / sky_bands, a1 = static_cast<double>(k + 1) / sky_bands;
      const double c_hi = -0.9 * a0 * a0, c_lo = (k + 1 == sky_bands) ? -1e9 : -0.9 * a1 * a1;
      const cv::Vec3d c = pal.sky_horizon * (1.0 - a0) + pal.sky_zenith * a0;
      band(img, n, c_lo, c_hi, lit(c));
    }
    for (int k = 0; k < ground_bands; ++k) {
      const double a0 = static_cast<double>(k) / ground_bands, a1 = static_cast<double>(k + 1) / ground_bands;
      const double c_lo = 0.4 * a0 * a0, c_hi = (k + 1 == ground_bands) ? 1e9 : 0.4 * a1 * a1;
      const double f = std::sqrt(a0);
      const cv::Vec3d c = pal.fog * (1.0 - f) + pal.ground * f;
      band(img, n, c_lo, c_hi, lit(c));
    }
  }
  // Fills the directions with c_lo <= n.(x, y, 1) < c_hi.
  void band(cv::Mat& img, const Eigen::Vector3d& n, double c_lo, double c_hi, const cv::Scalar& colour) {
    poly_a_.assign({{gx0_, gy0_}, {gx1_, gy0_}, {gx1_, gy1_}, {gx0_, gy1_}});
    clip_half_plane(poly_a_, poly_b_, n.x(), n.y(), n.z() - c_lo);
    clip_half_plane(poly_b_, poly_a_, -n.x(), -n.y(), c_hi - n.z());
    fill_normalised(img, poly_a_, colour, /*already_guarded=*/true);
  }

  void draw_ground_tiles(cv::Mat& img) {
    const Palette pal = palette();
    const double s = options_.ground_tile_m;
    const double R = options_.ground_range_m;
    const Eigen::Matrix3d& Rcw = T_cam_world_.linear();
    const Eigen::Vector3d tcw = T_cam_world_.translation();
    const double cn = cam_pos_world_.x(), ce = cam_pos_world_.y();
    const int i0 = static_cast<int>(std::floor((cn - R) / s)), i1 = static_cast<int>(std::ceil((cn + R) / s));
    const int j0 = static_cast<int>(std::floor((ce - R) / s)), j1 = static_cast<int>(std::ceil((ce + R) / s));
    const double fog_d = 0.45 * R;
    for (int i = i0; i < i1; ++i) {
      for (int j = j0; j < j1; ++j) {
        if (((i + j) & 1) == 0) continue;
        const double n0 = i * s, e0 = j * s;
        const double dn = n0 + 0.5 * s - cn, de = e0 + 0.5 * s - ce;
        const double dist = std::sqrt(dn * dn + de * de);
        if (dist > R) continue;
        std::array<Eigen::Vector3d, 4> v{
            Rcw * Eigen::Vector3d(n0, e0, 0) + tcw, Rcw * Eigen::Vector3d(n0 + s, e0, 0) + tcw,
            Rcw * Eigen::Vector3d(n0 + s, e0 + s, 0) + tcw, Rcw * Eigen::Vector3d(n0, e0 + s, 0) + tcw};
        if (v[0].z() < options_.near_plane_m && v[1].z() < options_.near_plane_m &&
            v[2].z() < options_.near_plane_m && v[3].z() < options_.near_plane_m)
          continue;
        const double fog = 1.0 - std::exp(-dist / fog_d);
        // Per-tile shade variation (hash of the tile) so the ground reads as texture, not a pattern.
        const double var = 0.85 + 0.3 *
                                      static_cast<double>(hash_words(seed_, static_cast<std::uint64_t>(i),
                                                                     static_cast<std::uint64_t>(j)) %
                                                          1000) *
                                      1e-3;
        const cv::Vec3d c = pal.ground_alt * var * (1.0 - fog) + pal.fog * fog;
        draw_polygon3d(img, v.data(), 4, lit(c));
      }
    }
  }

  // ---------- objects ----------
  void add_box_faces(const Box& box, const Eigen::Matrix3d& R_cam_obj, const Eigen::Vector3d& t_cam_obj,
                     int owner, const cv::Vec3d& base, bool emissive) {
    static constexpr std::array<std::array<int, 3>, 6> axes{
        {{0, 1, 2}, {0, 1, 2}, {1, 2, 0}, {1, 2, 0}, {2, 0, 1}, {2, 0, 1}}};
    // Sun direction (world, pointing from the sun): high, from the south-west.
    const Eigen::Vector3d sun_world = Eigen::Vector3d(0.4, 0.3, 0.87).normalized();
    const Eigen::Matrix3d R_world_cam = T_cam_world_.linear().transpose();
    for (int f = 0; f < 6; ++f) {
      const int a = axes[static_cast<std::size_t>(f)][0];  // normal axis
      const int b = axes[static_cast<std::size_t>(f)][1];
      const int c = axes[static_cast<std::size_t>(f)][2];
      const double sign = (f % 2 == 0) ? 1.0 : -1.0;
      Eigen::Vector3d nrm_obj = Eigen::Vector3d::Zero();
      nrm_obj[a] = sign;
      const Eigen::Vector3d nrm_cam = R_cam_obj * nrm_obj;
      Eigen::Vector3d centre_obj = box.centre;
      centre_obj[a] += sign * box.half[a];
      const Eigen::Vector3d centre_cam = R_cam_obj * centre_obj + t_cam_obj;
      if (nrm_cam.dot(centre_cam) >= 0.0) continue;  // back face
      Face& face = next_face();
      const std::array<std::array<double, 2>, 4> sq{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
      for (std::size_t k = 0; k < 4; ++k) {
        Eigen::Vector3d p = centre_obj;
        p[b] += sq[k][0] * box.half[b];
        p[c] += sq[k][1] * box.half[c];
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
      face.bgr = lit(base, shade);
    }
  }

  Face& next_face() {
    if (face_count_ == faces_.size()) faces_.emplace_back();
    return faces_[face_count_++];
  }

  void collect_faces(const Track& track) {
    face_count_ = 0;
    const bool vq1 = options_.look == Look::vq1;
    const cv::Vec3d gate_bgr = vq1 ? cv::Vec3d(0, 140, 255) : cv::Vec3d(118, 118, 122);
    for (std::size_t i = 0; i < track.gates.size(); ++i) {
      const Eigen::Isometry3d T_cam_gate = T_cam_world_ * track.T_world_gate(i);
      const Eigen::Vector3d t = T_cam_gate.translation();
      if (t.norm() > 150.0) continue;
      const Eigen::Matrix3d R = T_cam_gate.linear();
      const std::size_t first_bar_face = face_count_;
      for (const Box& b : bars_) add_box_faces(b, R, t, static_cast<int>(i), gate_bgr, vq1);
      // The painter's key of the farthest bar face: the glow is painted just before it, so it stays
      // behind all of its own gate's bars also in oblique views (where a far bar's face can lie
      // more than a metre behind the gate's centre).
      double farthest_bar_m = t.norm();
      for (std::size_t k = first_bar_face; k < face_count_; ++k)
        farthest_bar_m = std::max(farthest_bar_m, faces_[k].depth);
      if (vq1) {
        // The glow: a flat, slightly larger light ring in the gate plane, painted before the bars.
        const double ho = 0.5 * gate_.outer_size_m + 0.22, hi = 0.5 * gate_.inner_size_m - 0.05;
        const double m = 0.5 * (ho + hi), hw = 0.5 * (ho - hi);
        const std::array<Box, 4> ring{Box{Eigen::Vector3d(0, -m, 0), Eigen::Vector3d(ho, hw, 0)},
                                      Box{Eigen::Vector3d(0, m, 0), Eigen::Vector3d(ho, hw, 0)},
                                      Box{Eigen::Vector3d(-m, 0, 0), Eigen::Vector3d(hw, hi + 0.0, 0)},
                                      Box{Eigen::Vector3d(m, 0, 0), Eigen::Vector3d(hw, hi + 0.0, 0)}};
        for (const Box& b : ring) {
          Face& face = next_face();
          const std::array<std::array<double, 2>, 4> sq{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
          for (std::size_t k = 0; k < 4; ++k) {
            face.v[k] =
                R * (b.centre + Eigen::Vector3d(sq[k][0] * b.half.x(), sq[k][1] * b.half.y(), 0.0)) + t;
          }
          face.normal_cam = R.col(2);
          face.depth = farthest_bar_m + 0.01;  // always behind its own gate's bars
          face.owner = static_cast<int>(i) + halo_owner_offset;
          face.occludes = false;
          face.bgr = lit(cv::Vec3d(70, 175, 255), 1.0);
        }
      }
    }
    for (std::size_t k = 0; k < distractors_.size(); ++k) {
      const Distractor& d = distractors_[k];
      const Eigen::Matrix3d R_world_obj =
          Eigen::AngleAxisd(d.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Eigen::Matrix3d R = T_cam_world_.linear() * R_world_obj;
      const Eigen::Vector3d t = T_cam_world_ * d.centre_world_ned_m;
      if (t.norm() > 150.0) continue;
      add_box_faces(Box{Eigen::Vector3d::Zero(), d.half_size_m}, R, t, -static_cast<int>(k) - 2, d.bgr,
                    false);
    }
  }

  void draw_faces(cv::Mat& img) {
    order_.clear();
    for (std::size_t k = 0; k < face_count_; ++k) order_.push_back(k);
    std::sort(order_.begin(), order_.end(), [this](std::size_t a, std::size_t b) {
      if (faces_[a].depth != faces_[b].depth) return faces_[a].depth > faces_[b].depth;
      return a < b;  // deterministic tie-break
    });
    for (std::size_t k : order_) {
      Face& f = faces_[k];
      clip_near(f.v.data(), 4, clip3_);
      to_normalised(clip3_, f.poly_norm);
      fill_normalised(img, f.poly_norm, f.bgr, false, /*inset=*/true);
    }
  }

  // ---------- ground truth ----------
  bool gate_truth(const Track& track, std::size_t i, GateTruth& g) {
    const Eigen::Isometry3d T_cam_gate = T_cam_world_ * track.T_world_gate(i);
    g.gate_id = track.gates[i].id;
    g.p_cam_gate_m = T_cam_gate.translation();
    g.R_cam_gate = T_cam_gate.linear();
    // The renderer's visibility rule: a corner is in front when not clipped by the near plane.
    const GateProjection p = project_gate(camera_, gate_, T_cam_gate, options_.near_plane_m);
    const std::array<Eigen::Vector3d, corner_count>& c_cam = p.corners_cam_m;
    g.inner_corners_px = p.corners_px;
    g.corner_in_image = p.in_image;
    g.in_front = p.all_in_front;
    // Is any of the frame in the image? Clip the outer square at the near plane and test its box.
    const auto outer = gate_.outer_corners_gate();
    std::array<Eigen::Vector3d, 4> o_cam;
    for (std::size_t k = 0; k < 4; ++k) o_cam[k] = T_cam_gate * outer[k];
    double ox0, oy0, ox1, oy1;
    if (!projected_box(o_cam.data(), ox0, oy0, ox1, oy1)) return false;
    if (ox1 < 0.0 || oy1 < 0.0 || ox0 > width_ || oy0 > height_) return false;

    double x0, y0, x1, y1;
    if (projected_box(c_cam.data(), x0, y0, x1, y1)) {
      x0 = std::clamp(x0, 0.0, static_cast<double>(width_));
      x1 = std::clamp(x1, 0.0, static_cast<double>(width_));
      y0 = std::clamp(y0, 0.0, static_cast<double>(height_));
      y1 = std::clamp(y1, 0.0, static_cast<double>(height_));
      g.bbox = BBoxNorm{0.5 * (x0 + x1) / width_, 0.5 * (y0 + y1) / height_, (x1 - x0) / width_,
                        (y1 - y0) / height_};
    }
    if (g.in_front) {
      g.inner_width_px = 0.5 * ((g.inner_corners_px[1] - g.inner_corners_px[0]).norm() +
                                (g.inner_corners_px[2] - g.inner_corners_px[3]).norm());
    }
    bool all_in = g.in_front;
    for (bool b : g.corner_in_image) all_in = all_in && b;
    g.fully_visible = all_in;
    if (all_in) {
      for (std::size_t k = 0; k < 4 && g.fully_visible; ++k) {
        if (occluded(c_cam[k], static_cast<int>(i))) g.fully_visible = false;
      }
    }
    return true;
  }

  // True when a painted face of another object lies between the camera and p_cam.
  [[nodiscard]] bool occluded(const Eigen::Vector3d& p_cam, int owner) const {
    const Eigen::Vector2d q(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
    const Eigen::Vector3d ray(q.x(), q.y(), 1.0);
    for (std::size_t k = 0; k < face_count_; ++k) {
      const Face& f = faces_[k];
      if (!f.occludes || f.owner == owner || f.poly_norm.size() < 3) continue;
      const double den = f.normal_cam.dot(ray);
      if (std::abs(den) < 1e-12) continue;
      const double z_hit = f.normal_cam.dot(f.v[0]) / den;  // depth of the face plane along the ray
      if (z_hit <= 0.0 || z_hit >= p_cam.z() - 1e-6) continue;
      if (inside_convex(f.poly_norm, q)) return true;
    }
    return false;
  }

  static bool inside_convex(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q) {
    int sign = 0;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const Eigen::Vector2d& a = poly[k];
      const Eigen::Vector2d& b = poly[(k + 1) % poly.size()];
      const double cr = (b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x());
      if (cr == 0.0) continue;
      const int s = cr > 0 ? 1 : -1;
      if (sign == 0) sign = s;
      if (s != sign) return false;
    }
    return true;
  }

  void distractor_truth(std::vector<BBoxNorm>& out) {
    // Union of the painted faces of each distractor, clipped to the image.
    for (std::size_t d = 0; d < distractors_.size(); ++d) {
      double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
      bool any = false;
      const int owner = -static_cast<int>(d) - 2;
      for (std::size_t k = 0; k < face_count_; ++k) {
        const Face& f = faces_[k];
        if (f.owner != owner || f.poly_norm.size() < 3) continue;
        for (const auto& q : f.poly_norm) {
          const Eigen::Vector2d px = normalised_to_px(q);
          x0 = std::min(x0, px.x());
          y0 = std::min(y0, px.y());
          x1 = std::max(x1, px.x());
          y1 = std::max(y1, px.y());
          any = true;
        }
      }
      if (!any) continue;
      x0 = std::clamp(x0, 0.0, static_cast<double>(width_));
      x1 = std::clamp(x1, 0.0, static_cast<double>(width_));
      y0 = std::clamp(y0, 0.0, static_cast<double>(height_));
      y1 = std::clamp(y1, 0.0, static_cast<double>(height_));
      if (x1 - x0 < 1.0 || y1 - y0 < 1.0) continue;
      out.push_back(BBoxNorm{0.5 * (x0 + x1) / width_, 0.5 * (y0 + y1) / height_, (x1 - x0) / width_,
                             (y1 - y0) / height_});
    }
  }

  // Pixel bounding box of a near-clipped camera-frame quad (edges subdivided when distorted).
  bool projected_box(const Eigen::Vector3d* v, double& x0, double& y0, double& x1, double& y1) {
    clip_near(v, 4, clip3_);
    to_normalised(clip3_, poly_a_);
    if (poly_a_.size() < 3) return false;
    clip_guard(poly_a_, poly_b_);
    if (poly_a_.size() < 3) return false;
    subdivide_and_project(poly_a_, px_);
    if (px_.empty()) return false;
    x0 = y0 = 1e18;
    x1 = y1 = -1e18;
    for (const auto& p : px_) {
      x0 = std::min(x0, p.x());
      y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x());
      y1 = std::max(y1, p.y());
    }
    return true;
  }

  // ---------- polygon pipeline ----------
  void clip_near(const Eigen::Vector3d* v, int n, std::vector<Eigen::Vector3d>& out) const {
    out.clear();
    const double zn = options_.near_plane_m;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d& a = v[k];
      const Eigen::Vector3d& b = v[(k + 1) % n];
      const bool ia = a.z() >= zn, ib = b.z() >= zn;
      if (ia) out.push_back(a);
      if (ia != ib) {
        const double t = (zn - a.z()) / (b.z() - a.z());
        Eigen::Vector3d p = a + t * (b - a);
        p.z() = zn;
        out.push_back(p);
      }
    }
  }
  static void to_normalised(const std::vector<Eigen::Vector3d>& in, std::vector<Eigen::Vector2d>& out) {
    out.clear();
    for (const auto& p : in) out.emplace_back(p.x() / p.z(), p.y() / p.z());
  }
  // Keeps the part of poly with a*x + b*y + c >= 0.
  static void clip_half_plane(const std::vector<Eigen::Vector2d>& in, std::vector<Eigen::Vector2d>& out,
                              double a, double b, double c) {
    out.clear();
    const std::size_t n = in.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d& p = in[k];
      const Eigen::Vector2d& q = in[(k + 1) % n];
      const double fp = a * p.x() + b * p.y() + c, fq = a * q.x() + b * q.y() + c;
      if (fp >= 0) out.push_back(p);
      if ((fp >= 0) != (fq >= 0)) out.push_back(p + (fp / (fp - fq)) * (q - p));
    }
  }
  // Clips poly (in/out) to the guard rectangle; tmp is scratch.
  void clip_guard(std::vector<Eigen::Vector2d>& poly, std::vector<Eigen::Vector2d>& tmp) const {
    clip_half_plane(poly, tmp, 1, 0, -gx0_);
    clip_half_plane(tmp, poly, -1, 0, gx1_);
    clip_half_plane(poly, tmp, 0, 1, -gy0_);
    clip_half_plane(tmp, poly, 0, -1, gy1_);
  }
  [[nodiscard]] Eigen::Vector2d normalised_to_px(const Eigen::Vector2d& q) const noexcept {
    return camera_.project(Eigen::Vector3d(q.x(), q.y(), 1.0));
  }
  void subdivide_and_project(const std::vector<Eigen::Vector2d>& poly,
                             std::vector<Eigen::Vector2d>& px) const {
    px.clear();
    const std::size_t n = poly.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d& a = poly[k];
      if (!distorted_) {
        px.push_back(normalised_to_px(a));
        continue;
      }
      // Straight edges in the scene are curves in a distorted image: subdivide (~8 px steps at f=320).
      const Eigen::Vector2d& b = poly[(k + 1) % n];
      const int steps = std::clamp(static_cast<int>(std::ceil((b - a).norm() / 0.025)), 1, 64);
      for (int s = 0; s < steps; ++s)
        px.push_back(normalised_to_px(a + (b - a) * (static_cast<double>(s) / steps)));
    }
  }
  // `inset`: the faces of objects (gates, distractors) are inset by half a pixel (inset_half_pixel);
  // the sky and ground bands and tiles are not, they tile the image without gaps.
  void fill_normalised(cv::Mat& img, std::vector<Eigen::Vector2d>& poly, const cv::Scalar& colour,
                       bool already_guarded, bool inset = false) {
    if (poly.size() < 3) return;
    if (!already_guarded) {
      poly_c_ = poly;
      clip_guard(poly_c_, poly_b_);
      if (poly_c_.size() < 3) return;
      subdivide_and_project(poly_c_, px_);
    } else {
      subdivide_and_project(poly, px_);
    }
    if (inset && !inset_half_pixel(px_)) return;
    constexpr int shift = 3;
    constexpr double scale = 1 << shift;
    ipts_.clear();
    // OpenCV convention (also the camera model's): pixel centres at integer coordinates.
    for (const auto& p : px_) {
      ipts_.emplace_back(static_cast<int>(std::lround(p.x() * scale)),
                         static_cast<int>(std::lround(p.y() * scale)));
    }
    if (distorted_) {
      const cv::Point* pts = ipts_.data();
      const int npts = static_cast<int>(ipts_.size());
      cv::fillPoly(img, &pts, &npts, 1, colour, cv::LINE_8, shift);
    } else {
      cv::fillConvexPoly(img, ipts_.data(), static_cast<int>(ipts_.size()), colour, cv::LINE_8, shift);
    }
  }
  // cv::fillConvexPoly / fillPoly fill every pixel the boundary touches: a polygon comes out about
  // half a pixel larger on every side (+0.99 px on the width of a filled square, averaged over
  // sub-pixel positions). A camera integrates area, and the truth (projected corners) has no such
  // bias, so each polygon is moved inward by half a pixel first: each vertex goes to where its two
  // neighbouring edges, offset by 0.5 px, meet (capped at 2 px on sharp corners). False when the
  // polygon vanishes (thinner than a pixel: it would cover no pixel centre).
  bool inset_half_pixel(std::vector<Eigen::Vector2d>& poly) {
    const std::size_t n = poly.size();
    if (n < 3) return false;
    const auto twice_signed_area = [n](const std::vector<Eigen::Vector2d>& q) {
      double a2 = 0.0;
      for (std::size_t i = 0; i < n; ++i) a2 += q[i].x() * q[(i + 1) % n].y() - q[i].y() * q[(i + 1) % n].x();
      return a2;
    };
    const double area2 = twice_signed_area(poly);
    if (std::abs(area2) < 1e-9) return false;
    const double orient = area2 > 0.0 ? 1.0 : -1.0;  // inward normal of edge d: orient * (-d.y, d.x)
    std::vector<Eigen::Vector2d>& out = inset_;
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d& p = poly[i];
      Eigen::Vector2d d1 = p - poly[(i + n - 1) % n];
      Eigen::Vector2d d2 = poly[(i + 1) % n] - p;
      const double l1 = d1.norm(), l2 = d2.norm();
      if (l1 < 1e-9 || l2 < 1e-9) {
        out[i] = p;
        continue;
      }
      d1 /= l1;
      d2 /= l2;
      const Eigen::Vector2d n1 = orient * Eigen::Vector2d(-d1.y(), d1.x());
      const Eigen::Vector2d n2 = orient * Eigen::Vector2d(-d2.y(), d2.x());
      Eigen::Vector2d shift = 0.5 * (n1 + n2) / std::max(1e-3, 1.0 + n1.dot(n2));
      if (shift.norm() > 2.0) shift *= 2.0 / shift.norm();
      out[i] = p + shift;
    }
    if (twice_signed_area(out) * orient <= 0.0) return false;
    poly.swap(out);
    return true;
  }
  void draw_polygon3d(cv::Mat& img, const Eigen::Vector3d* v, int n, const cv::Scalar& colour) {
    clip_near(v, n, clip3_);
    to_normalised(clip3_, poly_d_);
    fill_normalised(img, poly_d_, colour, false);
  }

  // ---------- sensor ----------
  void apply_motion_blur(cv::Mat& img, const Eigen::Vector3d& omega_frd_radps) {
    // A camera rotating at w sees the image centre move at f * (-w_y, w_x) (camera frame).
    const Eigen::Vector3d w_cam = camera_.T_body_cam.linear().transpose() * omega_frd_radps;
    const double vx = -camera_.intrinsics.fx_px * w_cam.y(), vy = camera_.intrinsics.fy_px * w_cam.x();
    const double lx = vx * options_.exposure_time_s, ly = vy * options_.exposure_time_s;
    const double len = std::hypot(lx, ly);
    if (len < 1.5) return;
    const int ksize = std::min(31, 2 * static_cast<int>(std::ceil(0.5 * len)) + 1);
    cv::Mat k = cv::Mat::zeros(ksize, ksize, CV_32F);
    const double c = 0.5 * (ksize - 1);
    const double sx = lx / len * 0.5 * std::min(len, ksize - 1.0),
                 sy = ly / len * 0.5 * std::min(len, ksize - 1.0);
    cv::line(k, cv::Point(static_cast<int>(std::lround(c - sx)), static_cast<int>(std::lround(c - sy))),
             cv::Point(static_cast<int>(std::lround(c + sx)), static_cast<int>(std::lround(c + sy))),
             cv::Scalar(1.0));
    k /= cv::sum(k)[0];
    cv::filter2D(img, img, -1, k);
  }
  void apply_noise(cv::Mat& img, std::uint64_t frame_index) {
    if (noise_pos_.empty()) return;
    const std::uint64_t h = hash_words(seed_, frame_index, 0x6f6666ull);
    const int ox = static_cast<int>(h % static_cast<std::uint64_t>(noise_pad_));
    const int oy = static_cast<int>((h >> 20) % static_cast<std::uint64_t>(noise_pad_));
    const cv::Rect roi(ox, oy, width_, height_);
    cv::add(img, noise_pos_(roi), img);
    cv::subtract(img, noise_neg_(roi), img);
  }

  Camera camera_;
  GateModel gate_;
  RenderOptions options_;
  std::uint64_t seed_;
  int width_ = 0, height_ = 0;
  bool distorted_ = false;
  double gx0_ = 0, gx1_ = 0, gy0_ = 0, gy1_ = 0;  // guard rectangle, normalised image coords
  cv::Mat noise_pos_, noise_neg_;
  int noise_pad_ = 1;
  std::array<Box, 4> bars_{};
  std::vector<Distractor> distractors_;
  std::uint64_t track_fingerprint_ = 0;
  bool track_fingerprint_valid_ = false;

  // Per-frame state and scratch (reused: no allocation after warm-up).
  Eigen::Isometry3d T_cam_world_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d cam_pos_world_ = Eigen::Vector3d::Zero();
  double gain_ = 1.0;
  std::uint64_t frame_index_ = 0;
  std::vector<Face> faces_;
  std::size_t face_count_ = 0;
  std::vector<std::size_t> order_;
  std::vector<Eigen::Vector3d> clip3_;
  std::vector<Eigen::Vector2d> poly_a_, poly_b_, poly_c_, poly_d_, px_, inset_;
  std::vector<cv::Point> ipts_;
};

}  // namespace racetick::sim
