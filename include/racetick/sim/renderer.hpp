// Camera renderer for the simulator: BGR frames of a track seen from a body pose through the library's
// Camera (intrinsics, distortion, mount), plus exact per-frame ground truth (gate ids, inner corners,
// boxes, visibility, gate pose in the camera frame). A polygon painter over precomputed colours:
// background, ground tiles, gate bars and distractors far to near, then blur and sensor noise.
// RenderConfig::randomise (sim/domain_randomisation.hpp) varies the paint, scene, light and sensor per
// frame for training data; off, the frames are the look's.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/sim/detail/frame_style.hpp"
#include "racetick/sim/detail/ground_truth.hpp"
#include "racetick/sim/detail/polygon_painter.hpp"
#include "racetick/sim/detail/row_exposure.hpp"
#include "racetick/sim/detail/scene_background.hpp"
#include "racetick/sim/detail/scene_faces.hpp"
#include "racetick/sim/detail/scene_lighting.hpp"
#include "racetick/sim/detail/sensor_effects.hpp"
#include "racetick/sim/distractors.hpp"
#include "racetick/sim/domain_randomisation.hpp"
#include "racetick/sim/frame_truth.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// vq1: gates highlighted (glowing orange with a halo) on a darker scene. vq2: plain grey gates,
/// lighting changes, distractor objects of gate-like colour, no visual aids.
enum class Look { vq1, vq2 };

struct RenderConfig {
  Look look = Look::vq1;
  double noise_sigma = 2.0;        ///< sensor noise, grey levels (std dev, per channel)
  bool motion_blur = false;        ///< blur along the image motion caused by the body rates (one kernel)
  double exposure_time_s = 0.006;  ///< used by the motion blur and by the sub-frame exposure below
  /// The exposure at speed (issue 16): > 1 renders this many sub-frames along the body's motion over
  /// the frame's exposure and readout (constant velocity and body rate) and integrates each row over
  /// its own exposure: motion blur from translation and rotation, right per pixel, and with
  /// rolling_readout_s > 0 a rolling shutter. Replaces `motion_blur`'s kernel. 0 or 1: one pose.
  int exposure_samples = 0;
  /// Rolling shutter: the time from the first row's exposure to the last row's (0: global shutter).
  /// The pose given to render() is the middle row's mid-exposure, and the ground truth is at it.
  double rolling_readout_s = 0.0;
  double exposure_jitter = 0.0;    ///< relative std dev of a per-frame exposure gain (0.1 = 10 %)
  int distractors = -1;            ///< number of distractor objects; -1 = the look's default (vq1 0, vq2 12)
  double lighting_variation = -1;  ///< amplitude of slow scene brightness changes; -1 = look default
  double lighting_period_s = 6.0;  ///< period of those changes (frame time = frame_index / camera rate)
  bool ground_texture = true;      ///< checker tiles on the ground (motion cues; not a flat colour)
  double ground_tile_m = 4.0;
  double ground_range_m = 70.0;   ///< tiles drawn up to this horizontal distance
  double near_plane_m = 0.05;     ///< polygons are clipped at z = near_plane_m in the camera frame
  DomainRandomisation randomise;  ///< off by default (training data; not for races)
};

class Renderer {
 public:
  /// The look's defaults for the vq2 look (distractors, lighting changes); vq1 has neither.
  static constexpr int vq2_distractors = 12;
  static constexpr double vq2_lighting_variation = 0.25;
  /// Faces reserved up front (gates x bars x visible faces + glow + distractors of a large track).
  static constexpr std::size_t face_reserve = 256;
  /// At most this many sub-frames per frame (RenderConfig::exposure_samples).
  static constexpr int max_exposure_samples = 64;

  Renderer(Camera camera, GateModel gate, RenderConfig options, std::uint64_t seed)
      : camera_(std::move(camera)),
        gate_(gate),
        options_(with_look_defaults(validated(options))),
        seed_(seed),
        width_(camera_.intrinsics.width_px),
        height_(camera_.intrinsics.height_px),
        painter_(camera_, options_.near_plane_m),
        noise_(width_, height_, options_.noise_sigma, seed_),
        bars_(detail::gate_bars(gate_)) {
    faces_.reserve(face_reserve);
  }

  [[nodiscard]] const Camera& camera() const noexcept { return camera_; }
  [[nodiscard]] const GateModel& gate_model() const noexcept { return gate_; }
  [[nodiscard]] const RenderConfig& options() const noexcept { return options_; }
  /// Distractors of the last rendered track (placed from the seed, away from the flight path).
  [[nodiscard]] const std::vector<Distractor>& distractors() const noexcept { return distractors_; }

  /// Renders the frame seen from body pose T_world_body into out_bgr (CV_8UC3, camera size) and returns
  /// the ground truth. Deterministic for (seed, frame_index). omega_frd_radps drives the motion blur;
  /// with exposure_samples > 1 the body's motion (v_world_ned_mps, omega_frd_radps) places the sub-frames.
  FrameTruth render(const Track& track, const Eigen::Isometry3d& T_world_body, std::uint64_t frame_index,
                    cv::Mat& out_bgr, const Eigen::Vector3d& omega_frd_radps = Eigen::Vector3d::Zero(),
                    const Eigen::Vector3d& v_world_ned_mps = Eigen::Vector3d::Zero()) {
    ensure_distractors(track);
    out_bgr.create(height_, width_, CV_8UC3);
    const Eigen::Isometry3d T_world_cam = T_world_body * camera_.T_body_cam;
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    const bool vq1 = options_.look == Look::vq1;
    const detail::FrameStyle style = detail::frame_style(options_.randomise, vq1, seed_, frame_index);
    const double gain =
        style.gain * detail::frame_gain({options_.lighting_variation, options_.lighting_period_s,
                                         options_.exposure_jitter, camera_.rate_hz},
                                        seed_, frame_index);
    const bool sub_frames = options_.exposure_samples > 1;
    if (sub_frames) {
      exposure_.begin(height_, width_);
      const detail::ExposureTimes times{options_.exposure_samples, options_.exposure_time_s,
                                        options_.rolling_readout_s};
      for (int i = 0; i < times.samples; ++i) {
        const double tau = times.sample_time_s(i);
        const Eigen::Isometry3d T_wb_i =
            detail::constant_motion_pose(T_world_body, v_world_ned_mps, omega_frd_radps, tau);
        paint_scene(track, T_wb_i, style, gain, sub_frame_);
        exposure_.add(sub_frame_, times, i);
      }
      exposure_.finish(out_bgr);
    }
    // The ground truth's occlusion test reads the faces of the pose given (painted, without sub-frames).
    paint_scene(track, T_world_body, style, gain, out_bgr, /*collect_only=*/sub_frames);

    FrameTruth truth;
    truth.gates.reserve(track.gates.size());
    for (std::size_t i = 0; i < track.gates.size(); ++i) {
      GateTruth g;
      if (detail::gate_truth(track, i, T_cam_world, camera_, gate_, options_.near_plane_m, faces_, painter_,
                             g))
        truth.gates.push_back(g);
    }
    detail::distractor_truth(faces_, distractors_.size(), painter_, width_, height_, truth.distractors);

    if (options_.motion_blur && !sub_frames)
      detail::apply_motion_blur(out_bgr, camera_, omega_frd_radps, options_.exposure_time_s);
    if (style.randomised && !style.omega_frd_radps.isZero())
      detail::apply_motion_blur(out_bgr, camera_, style.omega_frd_radps, options_.exposure_time_s);
    if (style.randomised) detail::apply_style_effects(out_bgr, style, seed_, frame_index);
    noise_.apply(out_bgr, frame_index);
    return truth;
  }

  /// Projects a camera-frame point with the camera's distortion (same as cv::projectPoints).
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const noexcept {
    return camera_.project(p_cam);
  }

 private:
  // Background, ground and the faces (gates, distractors) far to near, seen from T_world_body. With
  // collect_only the faces are only collected and projected (the ground truth's occlusion test reads
  // their projected polygons), nothing is painted.
  void paint_scene(const Track& track, const Eigen::Isometry3d& T_world_body, const detail::FrameStyle& style,
                   double gain, cv::Mat& out_bgr, bool collect_only = false) {
    const Eigen::Isometry3d T_world_cam = T_world_body * camera_.T_body_cam;
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    faces_.collect(track, gate_, bars_, distractors_, T_cam_world, style.gate, gain, style.sun_world);
    if (!collect_only) {
      out_bgr.create(height_, width_, CV_8UC3);
      detail::draw_background(out_bgr, painter_, T_cam_world, style.pal, gain);
      const bool ground = style.randomised ? style.ground_texture : options_.ground_texture;
      if (ground) {
        const double tile_m = style.randomised ? style.ground_tile_m : options_.ground_tile_m;
        detail::draw_ground_tiles(out_bgr, painter_, T_cam_world, T_world_cam.translation(),
                                  {tile_m, options_.ground_range_m, options_.near_plane_m}, style.pal, gain,
                                  seed_);
      }
    }
    for (std::size_t k : faces_.painter_order()) {
      detail::Face& f = faces_[k];
      painter_.clip_and_normalise(f.v.data(), static_cast<int>(f.v.size()), f.poly_norm);
      if (!collect_only) painter_.fill_normalised(out_bgr, f.poly_norm, f.bgr, false, /*inset=*/true);
    }
  }

  static RenderConfig validated(const RenderConfig& o) {
    if (o.exposure_samples < 0 || o.exposure_samples > max_exposure_samples)
      throw std::invalid_argument("RenderConfig: exposure_samples must be in 0.." +
                                  std::to_string(max_exposure_samples) + ", got " +
                                  std::to_string(o.exposure_samples));
    if (!std::isfinite(o.exposure_time_s) || o.exposure_time_s < 0.0 || o.exposure_time_s > 0.1)
      throw std::invalid_argument("RenderConfig: exposure_time_s must be in [0, 0.1] s, got " +
                                  std::to_string(o.exposure_time_s));
    if (!std::isfinite(o.rolling_readout_s) || o.rolling_readout_s < 0.0 || o.rolling_readout_s > 0.1)
      throw std::invalid_argument("RenderConfig: rolling_readout_s must be in [0, 0.1] s, got " +
                                  std::to_string(o.rolling_readout_s));
    return o;
  }

  static RenderConfig with_look_defaults(RenderConfig o) {
    if (o.distractors < 0) o.distractors = o.look == Look::vq2 ? vq2_distractors : 0;
    if (o.lighting_variation < 0) o.lighting_variation = o.look == Look::vq2 ? vq2_lighting_variation : 0.0;
    return o;
  }

  // Places distractors once per track (deterministic from the seed and the track's gates).
  void ensure_distractors(const Track& track) {
    std::uint64_t fp = distractor_fingerprint(track, seed_, options_.distractors);
    if (options_.randomise.enabled)
      fp =
          hash_words(fp, 0x72616e64ull, static_cast<std::uint64_t>(options_.randomise.gate_like_distractors));
    if (fp == track_fingerprint_ && track_fingerprint_valid_) return;
    track_fingerprint_ = fp;
    track_fingerprint_valid_ = true;
    distractors_ = place_distractors(track, seed_, options_.distractors);
    if (options_.randomise.enabled) {
      const auto more = place_gate_like_distractors(track, seed_, options_.randomise.gate_like_distractors,
                                                    detail::look_gate_paint(options_.look == Look::vq1).base);
      distractors_.insert(distractors_.end(), more.begin(), more.end());
    }
  }

  Camera camera_;
  GateModel gate_;
  RenderConfig options_;
  std::uint64_t seed_;
  int width_ = 0, height_ = 0;
  detail::PolygonPainter painter_;  ///< holds its own per-frame scratch
  detail::SensorNoise noise_;
  std::array<detail::Box, detail::gate_bar_count> bars_;
  std::vector<Distractor> distractors_;
  std::uint64_t track_fingerprint_ = 0;
  bool track_fingerprint_valid_ = false;
  detail::FaceList faces_;        ///< this frame's faces (storage reused)
  cv::Mat sub_frame_;             ///< one sub-frame of the exposure (exposure_samples > 1)
  detail::RowExposure exposure_;  ///< their per-row integral
};

}  // namespace racetick::sim
