// SamdDepthRefiner: scale-aware monocular depth (SAMD). Refines the gate's range along its bearing
// from the apparent size of the known 1.5 m opening over a sliding window of recent frames,
// motion-compensated and robustly fused; its estimate replaces the PnP position at long range,
// where square PnP is noisy and biased short. Models racetick::DepthRefiner.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "racetick/concepts/depth_refiner.hpp"
#include "racetick/geometry/square_pnp.hpp"

namespace racetick {

struct SamdConfig {
  static constexpr std::size_t capacity = 16;  ///< ring size (the window is at most this)
  std::size_t window = 12;                     ///< frames fused (<= capacity)
  std::size_t min_samples = 5;                 ///< has_estimate() needs this many inliers ...
  double min_inlier_fraction = 0.6;            ///< ... and this share of the window
  double max_age_s = 0.6;                      ///< older samples leave the window (a detection gap)
  double mad_k = 3.0;                          ///< inliers: |u - median| <= mad_k * 1.4826 * MAD ...
  double min_spread_rel = 0.01;                ///< ... with the MAD floored at this fraction of the median
  int flush_after_outliers = 3;  ///< newest sample an outlier this often in a row: flush (a jump)
  double min_range_m = 4.0;      ///< closer than this, PnP is better than any window: no estimate
  /// Motion compensation: the range rate is a least-squares line through the window, pulled
  /// towards an ego-motion prior when there is one: the host's velocity telemetry (VQ1) projected
  /// on the bearing, with this standard deviation ...
  double telemetry_rate_sigma_mps = 0.3;
  /// ... or, when `use_fuser_rate`, the fuser's closing rate. Off by default: the fuser's velocity
  /// comes from these very ranges, and the loop (SAMD leans on IGPP's rate, IGPP is fed SAMD's
  /// ranges) locks in a wrong velocity for longer after a cold start (measured: closing-rate error
  /// 0.42 vs 0.16 m/s at 20 m, docs/estimation.md).
  bool use_fuser_rate = false;
  double fuser_rate_sigma_mps = 1.0;
  double max_pnp_disagreement = 0.35;  ///< a sample whose size range is this far (rel.) from PnP: rejected
};

/// Diagnostics of the last estimate.
struct SamdInfo {
  std::size_t samples = 0;
  std::size_t inliers = 0;
  double range_m = 0.0;         ///< refined range at the newest frame
  double range_rate_mps = 0.0;  ///< d(range)/dt used for motion compensation
  double size_range_m = 0.0;    ///< the newest frame's own size-based range
  bool used_prior_rate = false;
};

class SamdDepthRefiner {
 public:
  explicit SamdDepthRefiner(SamdConfig config = {}) noexcept : config_(config) {
    config_.window = std::clamp<std::size_t>(config_.window, 1, SamdConfig::capacity);
    config_.min_samples = std::clamp<std::size_t>(config_.min_samples, 1, config_.window);
  }

  [[nodiscard]] const SamdConfig& config() const noexcept { return config_; }
  [[nodiscard]] const SamdInfo& info() const noexcept { return info_; }

  void observe(const DepthObservation& obs) noexcept {
    has_estimate_ = false;
    if (!obs.corners.complete() || !std::isfinite(obs.t_s)) return;
    Sample s;
    if (!measure(obs, s)) return;
    // Samples from the past (or a time reset) invalidate the window.
    if (count_ > 0 && !(obs.t_s > newest().t_s)) clear();
    push(s);
    expire(obs.t_s);
    // Ego-motion prior on d(range)/dt: r' = -b . v for a gate fixed in the world.
    prior_rate_valid_ = false;
    if (obs.drone.velocity_valid && obs.drone.v_world_ned_mps.allFinite()) {
      prior_rate_valid_ = true;
      prior_rate_mps_ = -(newest().R_wc * newest().b_cam).dot(obs.drone.v_world_ned_mps);
      prior_rate_sigma_ = config_.telemetry_rate_sigma_mps;
    } else if (config_.use_fuser_rate && obs.prior.valid && std::isfinite(obs.prior.closing_rate_mps)) {
      prior_rate_valid_ = true;
      prior_rate_mps_ = -obs.prior.closing_rate_mps;
      prior_rate_sigma_ = config_.fuser_rate_sigma_mps;
    }
    fuse(obs);
  }

  [[nodiscard]] bool has_estimate() const noexcept { return has_estimate_; }
  [[nodiscard]] Eigen::Vector3d estimate() const noexcept { return estimate_; }

  void reset() noexcept {
    clear();
    has_estimate_ = false;
    info_ = SamdInfo{};
  }

  /// The size cue alone: range (m) of a square of side `side_m` whose undistorted normalised image
  /// has area `area_norm`, seen along unit bearing `b_cam` with unit normal `n_cam`. For a plane at
  /// distance d = n.p, the image area element is dA * d / Z^3, so to second order in side/range
  /// area = S^2 (n.b) / (r^2 b_z^3) * (1 + S^2 sin^2(n, z) / (2 Z^2)).
  [[nodiscard]] static double size_range(double area_norm, const Eigen::Vector3d& b_cam,
                                         const Eigen::Vector3d& n_cam, double side_m) noexcept {
    const double cos_view = std::abs(n_cam.dot(b_cam));
    const double bz = b_cam.z();
    if (!(area_norm > 0.0) || !(bz > 0.05) || !(cos_view > 0.05)) return 0.0;
    double r = side_m * std::sqrt(cos_view / (area_norm * bz * bz * bz));
    const double sin2 = std::max(0.0, 1.0 - n_cam.z() * n_cam.z());
    const double z = r * bz;
    r *= std::sqrt(1.0 + side_m * side_m * sin2 / (2.0 * z * z));
    return r;
  }

 private:
  struct Sample {
    double t_s = 0.0;
    double area_norm = 0.0;  ///< shoelace area of the undistorted normalised corners
    Eigen::Vector3d b_cam = Eigen::Vector3d::UnitZ();    ///< bearing of the gate centre
    Eigen::Matrix3d R_wc = Eigen::Matrix3d::Identity();  ///< camera -> world-aligned axes
    Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();  ///< PnP normal, world-aligned, facing away
    double pnp_range_m = 0.0;
    double range_m = 0.0;  ///< size range (filled by fuse)
    double u = 0.0;        ///< 1 / range compensated to the newest frame
    bool inlier = false;
  };

  bool measure(const DepthObservation& obs, Sample& s) const noexcept {
    std::array<Eigen::Vector2d, corner_count> x;
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = SquarePnpSolver::undistort_normalized(obs.camera, obs.corners.px[i]);
      if (!x[i].allFinite()) return false;
    }
    double area2 = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const auto& a = x[i];
      const auto& b = x[(i + 1) % x.size()];
      area2 += a.x() * b.y() - b.x() * a.y();
    }
    // Bearing of the gate centre: the diagonals' intersection is the centre's image under any
    // perspective, unlike the corner centroid.
    const Eigen::Vector3d d0 =
        Eigen::Vector3d(x[0].x(), x[0].y(), 1.0).cross(Eigen::Vector3d(x[2].x(), x[2].y(), 1.0));
    const Eigen::Vector3d d1 =
        Eigen::Vector3d(x[1].x(), x[1].y(), 1.0).cross(Eigen::Vector3d(x[3].x(), x[3].y(), 1.0));
    const Eigen::Vector3d c = d0.cross(d1);
    if (!(std::abs(c.z()) > 1e-12)) return false;
    const Eigen::Vector3d b_cam = Eigen::Vector3d(c.x() / c.z(), c.y() / c.z(), 1.0).normalized();
    if (!b_cam.allFinite() || !obs.drone.attitude_valid || !obs.drone.q_wb.coeffs().allFinite()) return false;
    const Eigen::Matrix3d R_wc =
        obs.drone.q_wb.normalized().toRotationMatrix() * obs.camera.T_body_cam.linear();
    s.t_s = obs.t_s;
    s.area_norm = 0.5 * std::abs(area2);
    s.b_cam = b_cam;
    s.R_wc = R_wc;
    Eigen::Vector3d n = R_wc * obs.pnp.R_cam_gate.col(2);
    if (n.dot(R_wc * b_cam) < 0.0) n = -n;
    s.n_world = n;
    s.pnp_range_m = obs.pnp.range_m();
    return s.area_norm > 0.0 && std::isfinite(s.pnp_range_m) && n.allFinite();
  }

  void fuse(const DepthObservation& obs) noexcept {
    info_ = SamdInfo{};
    info_.samples = count_;
    // Gate normal: the window's mean PnP normal (world-aligned axes, where the gate does not
    // turn). One frame's normal at 25 m is off by 10-20 deg and always tilted, which is what biases
    // PnP short; the mean is not. At long range square PnP also flips between its two branches,
    // whose normals are mirror images about the line of sight (tilt t = n - (n.b)b and -t): each
    // normal is first put on the branch of the window's dominant tilt direction, else a mix of
    // branches would average to a gate seen too square-on.
    Eigen::Matrix3d T = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& s = at(i);
      const Eigen::Vector3d b = s.R_wc * s.b_cam;
      const Eigen::Vector3d t = s.n_world - s.n_world.dot(b) * b;
      T += t * t.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(T);
    const Eigen::Vector3d tilt_axis = eig.eigenvectors().col(2);
    Eigen::Vector3d n_sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& s = at(i);
      const Eigen::Vector3d b = s.R_wc * s.b_cam;
      const double nb = s.n_world.dot(b);
      const Eigen::Vector3d t = s.n_world - nb * b;
      n_sum += t.dot(tilt_axis) >= 0.0 ? s.n_world : Eigen::Vector3d(nb * b - t);
    }
    // The aligned mean still leans away from square-on when the true tilt is small against the
    // noise. The tilt's size comes from the scatter matrix instead: its largest eigenvalue is
    // sin^2(tilt) + noise, the middle one (across the tilt) the noise alone.
    const double sin2_tilt =
        std::clamp((eig.eigenvalues()(2) - eig.eigenvalues()(1)) / static_cast<double>(count_), 0.0, 0.98);
    const Eigen::Vector3d b_new = newest().R_wc * newest().b_cam;
    Eigen::Vector3d tilt_dir = n_sum - n_sum.dot(b_new) * b_new;
    tilt_dir = tilt_dir.norm() > 1e-9 ? Eigen::Vector3d(tilt_dir.normalized()) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d n_world = std::sqrt(1.0 - sin2_tilt) * b_new + std::sqrt(sin2_tilt) * tilt_dir;
    const double side = obs.gate.inner_size_m;

    // Per-sample size ranges, with the mean normal seen from each sample's camera.
    std::size_t valid = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      Sample& s = at(i);
      const Eigen::Vector3d n_cam = s.R_wc.transpose() * n_world;
      s.range_m = size_range(s.area_norm, s.b_cam, n_cam, side);
      if (s.range_m > 0.0 &&
          std::abs(s.range_m - s.pnp_range_m) <= config_.max_pnp_disagreement * s.pnp_range_m) {
        ++valid;
      } else {
        s.range_m = 0.0;
      }
    }
    const Sample& last = newest();
    info_.size_range_m = last.range_m;
    if (valid < config_.min_samples) return;

    // Robust fusion. (1) A Theil-Sen slope (median of pairwise slopes: a third of the window can
    // be outliers) compensates every sample to the newest frame; (2) median / MAD in the
    // inverse-range domain, where pixel noise on the size is additive (u = 1/r ~ size), marks the
    // inliers; (3) a least-squares line through the inliers, its slope pulled towards the fuser's
    // range rate when there is one, compensates them again and their mean u is the estimate.
    std::array<double, SamdConfig::capacity*(SamdConfig::capacity - 1) / 2> slopes{};
    std::size_t n_slopes = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& a = at(i);
      if (!(a.range_m > 0.0)) continue;
      for (std::size_t j = i + 1; j < count_; ++j) {
        const Sample& b = at(j);
        if (!(b.range_m > 0.0) || !(b.t_s - a.t_s > 1e-6)) continue;
        slopes[n_slopes++] = (b.range_m - a.range_m) / (b.t_s - a.t_s);
      }
    }
    double rate = prior_rate_valid_ ? prior_rate_mps_ : 0.0;
    if (n_slopes > 0) {
      auto mid = slopes.begin() + static_cast<std::ptrdiff_t>(n_slopes / 2);
      std::nth_element(slopes.begin(), mid, slopes.begin() + static_cast<std::ptrdiff_t>(n_slopes));
      rate = *mid;
    }
    std::array<double, SamdConfig::capacity> u{};
    std::size_t n_u = compensate(rate, last.t_s, u);
    if (n_u < config_.min_samples) return;
    const double med = median(u, n_u);
    for (std::size_t i = 0; i < n_u; ++i) u[i] = std::abs(u[i] - med);
    const double mad = median(u, n_u);
    const double spread = std::max(1.4826 * mad, config_.min_spread_rel * med);
    std::size_t inliers = 0;
    bool newest_inlier = false;
    for (std::size_t i = 0; i < count_; ++i) {
      Sample& s = at(i);
      s.inlier = s.u > 0.0 && std::abs(s.u - med) <= config_.mad_k * spread;
      if (s.inlier) {
        ++inliers;
        if (i + 1 == count_) newest_inlier = true;
      }
    }

    // (3) Least squares on the inliers: r(t) = r0 + rate * (t - t_new), sigma_r = sigma_u r^2
    // (sigma_u: ~0.5 px over the gate's side in px, the same model as IGPP's), prior on the rate.
    const double r_ref = last.range_m > 0.0 ? last.range_m : last.pnp_range_m;
    const double size_px = obs.camera.intrinsics.fx_px * side / std::max(r_ref, 1e-3);
    const double sigma_rel = 0.5 / std::max(size_px, 1.0);
    double a00 = 0.0, a01 = 0.0, a11 = 0.0, b0 = 0.0, b1 = 0.0;
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& s = at(i);
      if (!s.inlier) continue;
      const double sr = sigma_rel * s.range_m;
      const double w = 1.0 / (sr * sr);
      const double tau = s.t_s - last.t_s;
      a00 += w;
      a01 += w * tau;
      a11 += w * tau * tau;
      b0 += w * s.range_m;
      b1 += w * tau * s.range_m;
    }
    if (prior_rate_valid_) {
      const double wp = 1.0 / (prior_rate_sigma_ * prior_rate_sigma_);
      a11 += wp;
      b1 += wp * prior_rate_mps_;
      info_.used_prior_rate = true;
    }
    const double det = a00 * a11 - a01 * a01;
    if (inliers >= 2 && std::abs(det) > 1e-12 * std::max(1.0, a00 * a11)) {
      const double ls_rate = (a00 * b1 - a01 * b0) / det;
      if (std::isfinite(ls_rate)) rate = ls_rate;
    }
    info_.range_rate_mps = rate;
    double sum = 0.0;
    std::size_t used = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const Sample& s = at(i);
      if (!s.inlier) continue;
      const double r_now = s.range_m + rate * (last.t_s - s.t_s);
      if (!(r_now > 0.1)) continue;
      sum += 1.0 / r_now;
      ++used;
    }
    inliers = used;
    info_.inliers = inliers;
    if (newest_inlier) {
      consecutive_outliers_ = 0;
    } else if (++consecutive_outliers_ >= config_.flush_after_outliers) {
      // The newest samples keep disagreeing with the window: the range jumped (another gate, a
      // bad stretch). Keep only the recent ones.
      keep_newest(static_cast<std::size_t>(config_.flush_after_outliers));
      consecutive_outliers_ = 0;
      return;
    }
    if (inliers < config_.min_samples ||
        static_cast<double>(inliers) < config_.min_inlier_fraction * static_cast<double>(count_)) {
      return;
    }
    const double range = static_cast<double>(inliers) / sum;
    info_.range_m = range;
    if (!std::isfinite(range) || range < config_.min_range_m) return;
    estimate_ = newest().b_cam * range;
    has_estimate_ = estimate_.allFinite();
  }

  // u = 1 / range compensated to t_new with `rate` for every sample with a size range.
  std::size_t compensate(double rate, double t_new, std::array<double, SamdConfig::capacity>& u) noexcept {
    std::size_t n = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      Sample& s = at(i);
      s.u = 0.0;
      if (!(s.range_m > 0.0)) continue;
      const double r_now = s.range_m + rate * (t_new - s.t_s);
      if (!(r_now > 0.1)) continue;
      s.u = 1.0 / r_now;
      u[n++] = s.u;
    }
    return n;
  }

  static double median(std::array<double, SamdConfig::capacity> v, std::size_t n) noexcept {
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(n));
    if (n % 2 == 1) return *mid;
    const double hi = *mid;
    const double lo = *std::max_element(v.begin(), mid);
    return 0.5 * (lo + hi);
  }

  // Ring buffer: at(0) is the oldest, at(count_ - 1) the newest.
  Sample& at(std::size_t i) noexcept { return ring_[(head_ + i) % SamdConfig::capacity]; }
  [[nodiscard]] const Sample& at(std::size_t i) const noexcept {
    return ring_[(head_ + i) % SamdConfig::capacity];
  }
  [[nodiscard]] const Sample& newest() const noexcept { return at(count_ - 1); }
  void push(const Sample& s) noexcept {
    if (count_ == config_.window) {
      head_ = (head_ + 1) % SamdConfig::capacity;
      --count_;
    }
    ring_[(head_ + count_) % SamdConfig::capacity] = s;
    ++count_;
  }
  void expire(double t_now) noexcept {
    while (count_ > 1 && t_now - at(0).t_s > config_.max_age_s) {
      head_ = (head_ + 1) % SamdConfig::capacity;
      --count_;
    }
  }
  void keep_newest(std::size_t n) noexcept {
    while (count_ > n) {
      head_ = (head_ + 1) % SamdConfig::capacity;
      --count_;
    }
  }
  void clear() noexcept {
    head_ = 0;
    count_ = 0;
    consecutive_outliers_ = 0;
  }

  SamdConfig config_;
  std::array<Sample, SamdConfig::capacity> ring_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  int consecutive_outliers_ = 0;
  bool prior_rate_valid_ = false;
  double prior_rate_mps_ = 0.0;
  double prior_rate_sigma_ = 1.0;
  Eigen::Vector3d estimate_ = Eigen::Vector3d::Zero();
  bool has_estimate_ = false;
  SamdInfo info_;
};

static_assert(DepthRefiner<SamdDepthRefiner>);

}  // namespace racetick
