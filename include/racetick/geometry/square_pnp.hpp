// SquarePnpSolver: the gate's pose in the camera frame from its four inner corners (square PnP).
// Undistorts the corners, solves with OpenCV's IPPE_SQUARE (or ITERATIVE / SQPNP for comparison),
// resolves IPPE's planar two-fold ambiguity (reprojection error, then consistency with the previous
// pose) and rejects corner sets that cannot give a trustworthy pose. Models racetick::PoseSolver.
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
#include <optional>
#include <vector>

#include "racetick/concepts/pose_solver.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"

namespace racetick {

enum class PnpMethod : std::uint8_t {
  /// IPPE (Collins & Bartoli 2014) in fixed-size Eigen: the algorithm of SOLVEPNP_IPPE_SQUARE
  /// (homography, its Jacobian at the gate centre, the two closed-form rotations, least-squares
  /// translations) without OpenCV's heap allocations. The default; matches OpenCV to ~1e-9.
  ippe_square_eigen,
  ippe_square,  ///< cv::solvePnPGeneric with SOLVEPNP_IPPE_SQUARE: closed form, two solutions
  iterative,    ///< cv::SOLVEPNP_ITERATIVE: homography init + Levenberg-Marquardt, one solution
  sqpnp,        ///< cv::SOLVEPNP_SQPNP: globally optimal, one solution
};

[[nodiscard]] inline const char* to_string(PnpMethod m) noexcept {
  switch (m) {
    case PnpMethod::ippe_square_eigen: return "IPPE_SQUARE (Eigen)";
    case PnpMethod::ippe_square: return "IPPE_SQUARE (OpenCV)";
    case PnpMethod::iterative: return "ITERATIVE";
    case PnpMethod::sqpnp: return "SQPNP";
  }
  return "?";
}

struct SquarePnpConfig {
  PnpMethod method = PnpMethod::ippe_square_eigen;
  /// Corners may lie this far outside the image (px) before the set is rejected: keypoints at the
  /// border are sub-pixel estimates and can land a little outside.
  double image_margin_px = 2.0;
  double min_side_px = 4.0;  ///< a shorter side: too small to solve (a few px of a far gate)
  /// Minimum |sin| of the angle at every corner: rejects collinear / degenerate quadrilaterals.
  double min_corner_sin = 0.15;
  /// Ambiguity: when the worse solution's error is below ratio * best + slack, the two are not
  /// distinguishable by reprojection and the previous pose's orientation decides.
  double ambiguity_ratio = 1.8;
  double ambiguity_slack_px = 0.25;
  /// ... or when the worse one's extra squared residual over the 4 corners is within
  /// `ambiguity_chi2` * corner_noise^2: both fit the corners to within the noise. (With 8
  /// measurements and 6 pose parameters the true pose itself leaves ~0.35 sigma RMS.)
  double corner_noise_px = 0.5;
  double ambiguity_chi2 = 9.0;
  double max_range_m = 250.0;
  double max_reprojection_px = 25.0;  ///< a solution worse than this is not a square gate
};

/// What the last solve() did (for tests, logs and benchmarks).
struct SquarePnpDiagnostics {
  enum class Outcome : std::uint8_t {
    ok,
    not_complete,
    not_finite,
    out_of_image,
    too_small,
    degenerate,         ///< collinear corners or a corner angle too acute
    self_intersecting,  ///< wrong winding / crossed edges: corners out of TL TR BR BL order
    solver_failed,
    bad_solution,  ///< behind the camera, too far or too large a reprojection error
  };
  Outcome outcome = Outcome::not_complete;
  int solutions = 0;
  std::array<double, 2> reprojection_px{0.0, 0.0};  ///< RMS of each solution, as returned
  std::array<GatePose, 2> candidates{};             ///< the solutions (IPPE_SQUARE: both branches)
  int chosen = -1;
  bool decided_by_previous = false;  ///< the ambiguity was resolved by the previous pose
};

class SquarePnpSolver {
 public:
  explicit SquarePnpSolver(SquarePnpConfig config = {}) : config_(config) {
    // Output containers sized once: OpenCV re-uses same-shaped Mats where it can.
    rvecs_.reserve(4);
    tvecs_.reserve(4);
  }

  [[nodiscard]] const SquarePnpConfig& config() const noexcept { return config_; }
  [[nodiscard]] const SquarePnpDiagnostics& diagnostics() const noexcept { return diag_; }
  void set_method(PnpMethod m) noexcept { config_.method = m; }

  std::optional<GatePose> solve(const PoseQuery& q) noexcept {
    diag_ = SquarePnpDiagnostics{};
    if (!q.corners.complete()) return fail(SquarePnpDiagnostics::Outcome::not_complete);
    const auto outcome = check_corners(q.corners, q.camera);
    if (outcome != SquarePnpDiagnostics::Outcome::ok) return fail(outcome);

    // Undistorted normalised coordinates: every method then sees a pinhole.
    const CameraIntrinsics& in = q.camera.intrinsics;
    std::array<Eigen::Vector2d, corner_count> norm;
    for (std::size_t i = 0; i < norm.size(); ++i) {
      norm[i] = undistort_normalized(q.camera, q.corners.px[i]);
      if (!norm[i].allFinite()) return fail(SquarePnpDiagnostics::Outcome::not_finite);
    }
    const std::array<Eigen::Vector3d, corner_count> model = q.gate.inner_corners_gate();

    std::array<GatePose, 2> cand;
    int count = 0;
    if (config_.method == PnpMethod::ippe_square_eigen) {
      count = ippe_planar(model, norm, cand);
    } else {
      // IPPE_SQUARE wants object points (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2). In the
      // gate frame (y down) those are BL, BR, TR, TL: feeding the corners in that order makes
      // OpenCV's solution R_cam_gate / p_cam_gate directly, with no change of frame.
      static constexpr std::array<int, corner_count> ippe_order{3, 2, 1, 0};
      for (int k = 0; k < corner_count; ++k) {
        const auto src = static_cast<std::size_t>(ippe_order[static_cast<std::size_t>(k)]);
        const auto dst = static_cast<std::size_t>(k);
        object_[dst] = cv::Point3d(model[src].x(), model[src].y(), 0.0);
        image_[dst] = cv::Point2d(in.fx_px * norm[src].x() + in.cx_px, in.fy_px * norm[src].y() + in.cy_px);
      }
      const cv::Matx33d K(in.fx_px, 0.0, in.cx_px, 0.0, in.fy_px, in.cy_px, 0.0, 0.0, 1.0);
      try {
        const cv::Mat object(corner_count, 1, CV_64FC3, object_.data());
        const cv::Mat image(corner_count, 1, CV_64FC2, image_.data());
        count = cv::solvePnPGeneric(object, image, K, cv::noArray(), rvecs_, tvecs_, false,
                                    cv_flag(config_.method));
      } catch (...) {
        return fail(SquarePnpDiagnostics::Outcome::solver_failed);
      }
      count = std::min(count, 2);
      for (int k = 0; k < count; ++k) {
        cand[static_cast<std::size_t>(k)] =
            to_pose(rvecs_[static_cast<std::size_t>(k)], tvecs_[static_cast<std::size_t>(k)], q.t_s);
      }
    }
    if (count <= 0) return fail(SquarePnpDiagnostics::Outcome::solver_failed);
    diag_.solutions = count;
    for (int k = 0; k < count; ++k) {
      const auto si = static_cast<std::size_t>(k);
      cand[si].t_s = q.t_s;
      cand[si].reprojection_error_px = reprojection_rms(cand[si], q.corners, q.camera, q.gate);
      diag_.reprojection_px[si] = cand[si].reprojection_error_px;
      diag_.candidates[si] = cand[si];
    }

    int best = 0;
    if (count == 2 && cand[1].reprojection_error_px < cand[0].reprojection_error_px) best = 1;
    if (count == 2 && q.previous) {
      const int other = 1 - best;
      const double e_best = cand[static_cast<std::size_t>(best)].reprojection_error_px;
      const double e_other = cand[static_cast<std::size_t>(other)].reprojection_error_px;
      const double extra_ssr_px2 = 4.0 * (e_other * e_other - e_best * e_best);
      const bool ambiguous =
          e_other <= config_.ambiguity_ratio * e_best + config_.ambiguity_slack_px ||
          extra_ssr_px2 <= config_.ambiguity_chi2 * config_.corner_noise_px * config_.corner_noise_px;
      if (ambiguous) {
        // Indistinguishable by the image: the gate does not turn between frames, so the solution
        // whose normal is closer to the previous pose's normal is the real one.
        const Eigen::Vector3d n_prev = q.previous->R_cam_gate.col(2);
        const double c_best = cand[static_cast<std::size_t>(best)].R_cam_gate.col(2).dot(n_prev);
        const double c_other = cand[static_cast<std::size_t>(other)].R_cam_gate.col(2).dot(n_prev);
        if (c_other > c_best) {
          best = other;
          diag_.decided_by_previous = true;
        }
      }
    }
    const GatePose& chosen = cand[static_cast<std::size_t>(best)];
    if (!chosen.p_cam_gate_m.allFinite() || !chosen.R_cam_gate.allFinite() ||
        chosen.p_cam_gate_m.z() <= 0.0 || chosen.range_m() > config_.max_range_m ||
        !(chosen.reprojection_error_px <= config_.max_reprojection_px)) {
      return fail(SquarePnpDiagnostics::Outcome::bad_solution);
    }
    diag_.chosen = best;
    diag_.outcome = SquarePnpDiagnostics::Outcome::ok;
    return chosen;
  }

  /// Normalised, undistorted image coordinates of a distorted pixel: Camera::undistort_normalized.
  [[nodiscard]] static Eigen::Vector2d undistort_normalized(const Camera& camera,
                                                            const Eigen::Vector2d& px) noexcept {
    return camera.undistort_normalized(px);
  }

  /// RMS distance (px) between the observed corners and the model's corners projected with `pose`
  /// through the camera's distortion model.
  [[nodiscard]] static double reprojection_rms(const GatePose& pose, const GateCorners& corners,
                                               const Camera& camera, const GateModel& gate) noexcept {
    const auto model = gate.inner_corners_gate();
    double sum = 0.0;
    for (std::size_t i = 0; i < model.size(); ++i) {
      const Eigen::Vector3d p = pose.R_cam_gate * model[i] + pose.p_cam_gate_m;
      if (!(p.z() > 1e-6)) return std::numeric_limits<double>::infinity();
      sum += (camera.project(p) - corners.px[i]).squaredNorm();
    }
    return std::sqrt(sum / static_cast<double>(model.size()));
  }

  /// Geometric checks on the raw corners (TL TR BR BL, pixels).
  [[nodiscard]] SquarePnpDiagnostics::Outcome check_corners(const GateCorners& c,
                                                            const Camera& camera) const noexcept {
    using O = SquarePnpDiagnostics::Outcome;
    const double w = camera.intrinsics.width_px;
    const double hgt = camera.intrinsics.height_px;
    const double m = config_.image_margin_px;
    for (const auto& p : c.px) {
      if (!p.allFinite()) return O::not_finite;
    }
    for (const auto& p : c.px) {
      if (p.x() < -m || p.y() < -m || p.x() > w - 1.0 + m || p.y() > hgt - 1.0 + m) return O::out_of_image;
    }
    // Image y is down, so TL -> TR -> BR -> BL turns the same way at every corner (positive z of
    // the edge cross products). A crossed or mirrored order flips at least one.
    bool any_negative = false;
    for (std::size_t i = 0; i < 4; ++i) {
      const Eigen::Vector2d e0 = c.px[(i + 1) % 4] - c.px[i];
      const Eigen::Vector2d e1 = c.px[(i + 2) % 4] - c.px[(i + 1) % 4];
      const double l0 = e0.norm();
      const double l1 = e1.norm();
      if (l0 < config_.min_side_px) return O::too_small;
      const double cross = e0.x() * e1.y() - e0.y() * e1.x();
      const double sin_angle = cross / (l0 * l1);
      if (std::abs(sin_angle) < config_.min_corner_sin) return O::degenerate;
      if (sin_angle < 0.0) any_negative = true;
    }
    if (any_negative) return O::self_intersecting;
    return O::ok;
  }

 private:
  static cv::SolvePnPMethod cv_flag(PnpMethod m) noexcept {
    switch (m) {
      case PnpMethod::ippe_square_eigen: return cv::SOLVEPNP_IPPE_SQUARE;
      case PnpMethod::ippe_square: return cv::SOLVEPNP_IPPE_SQUARE;
      case PnpMethod::iterative: return cv::SOLVEPNP_ITERATIVE;
      case PnpMethod::sqpnp: return cv::SOLVEPNP_SQPNP;
    }
    return cv::SOLVEPNP_IPPE_SQUARE;
  }

  // Planar IPPE on normalised image points; the model's origin (the gate centre) must be inside
  // the square, its points on z = 0. Returns the number of solutions (2, or 0 on failure).
  static int ippe_planar(const std::array<Eigen::Vector3d, corner_count>& model,
                         const std::array<Eigen::Vector2d, corner_count>& img,
                         std::array<GatePose, 2>& out) noexcept {
    // Homography model (x, y) -> image (u, v), h22 = 1: the 8x8 DLT of four correspondences.
    Eigen::Matrix<double, 8, 8> A;
    Eigen::Matrix<double, 8, 1> b;
    for (int i = 0; i < corner_count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double x = model[k].x(), y = model[k].y(), u = img[k].x(), v = img[k].y();
      A.row(2 * i) << x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y;
      A.row(2 * i + 1) << 0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y;
      b(2 * i) = u;
      b(2 * i + 1) = v;
    }
    const Eigen::Matrix<double, 8, 1> h = A.fullPivLu().solve(b);
    if (!h.allFinite()) return 0;
    // Image of the model origin and the homography's Jacobian there.
    const double p0 = h(2), p1 = h(5);
    const double j00 = h(0) - h(6) * p0, j01 = h(1) - h(7) * p0;
    const double j10 = h(3) - h(6) * p1, j11 = h(4) - h(7) * p1;
    // Rv rotates the optical axis onto the ray through the origin's image.
    const Eigen::Vector3d t = Eigen::Vector3d(p0, p1, 1.0).normalized();
    Eigen::Matrix3d Rv = Eigen::Matrix3d::Identity();
    const double s_axis = std::hypot(t.x(), t.y());
    if (s_axis > 1e-14) {
      const Eigen::Vector3d axis(-t.y() / s_axis, t.x() / s_axis, 0.0);
      Rv = Eigen::AngleAxisd(std::atan2(s_axis, t.z()), axis).toRotationMatrix();
    }
    // B = [I | -p] Rv(:, 0:1); A = B^-1 J; R22 = A / its largest singular value.
    Eigen::Matrix2d B;
    B << Rv(0, 0) - p0 * Rv(2, 0), Rv(0, 1) - p0 * Rv(2, 1), Rv(1, 0) - p1 * Rv(2, 0),
        Rv(1, 1) - p1 * Rv(2, 1);
    Eigen::Matrix2d J;
    J << j00, j01, j10, j11;
    if (!(std::abs(B.determinant()) > 1e-14)) return 0;
    const Eigen::Matrix2d Am = B.inverse() * J;
    const Eigen::Matrix2d AtA = Am.transpose() * Am;
    const double tr = AtA.trace();
    const double disc = std::max(0.0, tr * tr - 4.0 * AtA.determinant());
    const double gamma = std::sqrt(0.5 * (tr + std::sqrt(disc)));
    if (!(gamma > 1e-14)) return 0;
    const Eigen::Matrix2d R22 = Am / gamma;
    const double b0 = std::sqrt(std::max(0.0, 1.0 - R22(0, 0) * R22(0, 0) - R22(1, 0) * R22(1, 0)));
    double b1 = std::sqrt(std::max(0.0, 1.0 - R22(0, 1) * R22(0, 1) - R22(1, 1) * R22(1, 1)));
    if (-R22(0, 0) * R22(0, 1) - R22(1, 0) * R22(1, 1) < 0.0) b1 = -b1;
    for (int sgn = 0; sgn < 2; ++sgn) {
      const double s = sgn == 0 ? 1.0 : -1.0;
      const Eigen::Vector3d c0(R22(0, 0), R22(1, 0), s * b0);
      const Eigen::Vector3d c1(R22(0, 1), R22(1, 1), s * b1);
      Eigen::Matrix3d R;
      R.col(0) = c0;
      R.col(1) = c1;
      R.col(2) = c0.cross(c1);
      R = Rv * R;
      // Translation: linear least squares of x_i (R X_i + t)_z = (R X_i + t)_xy over the corners.
      Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < model.size(); ++i) {
        Eigen::Matrix<double, 2, 3> M;
        M << 1.0, 0.0, -img[i].x(), 0.0, 1.0, -img[i].y();
        N += M.transpose() * M;
        rhs -= M.transpose() * (M * (R * model[i]));
      }
      const Eigen::Vector3d tr_vec = N.ldlt().solve(rhs);
      GatePose& pose = out[static_cast<std::size_t>(sgn)];
      pose.R_cam_gate = R;
      pose.p_cam_gate_m = tr_vec;
    }
    return out[0].R_cam_gate.allFinite() && out[1].R_cam_gate.allFinite() ? 2 : 0;
  }

  static GatePose to_pose(const cv::Mat& rvec, const cv::Mat& tvec, double t_s) noexcept {
    GatePose pose;
    pose.t_s = t_s;
    const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
    const double angle = r.norm();
    pose.R_cam_gate =
        angle > 1e-14 ? Eigen::AngleAxisd(angle, r / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    pose.p_cam_gate_m = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    return pose;
  }

  std::optional<GatePose> fail(SquarePnpDiagnostics::Outcome o) noexcept {
    diag_.outcome = o;
    return std::nullopt;
  }

  SquarePnpConfig config_;
  SquarePnpDiagnostics diag_;
  std::array<cv::Point3d, corner_count> object_{};
  std::array<cv::Point2d, corner_count> image_{};
  std::vector<cv::Mat> rvecs_;
  std::vector<cv::Mat> tvecs_;
};

static_assert(PoseSolver<SquarePnpSolver>);

}  // namespace racetick
