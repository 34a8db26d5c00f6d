// GateSequencePlanner: a minimum-time point-mass trajectory from a state through a sequence of gate
// openings. Each gate is passed at a point of its opening (inside a margin of the 1.5 m square, not
// only the centre) with a velocity through it; between gates the segments are synchronised per-axis
// bang-bang profiles (point_mass_trajectory.hpp). The passing points and velocities are found by
// projected descent on the total time (forward-difference gradient, backtracking step), warm-started
// from the previous plan, so that replanning every frame costs a few iterations. Fixed capacity:
// allocation-free after construction, noexcept.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>

#include "racetick/core/track_map.hpp"
#include "racetick/planning/point_mass_trajectory.hpp"

namespace racetick::planning {

/// A gate to fly through: centre and orientation (gate frame: x right, y down, z through, world NED).
struct GateOpening {
  Eigen::Vector3d centre_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_world_gate = Eigen::Matrix3d::Identity();
};

/// The track's gates in race order, lap after lap (`laps` copies), as openings.
template <class Out>
void openings_of(const TrackMap& track, int laps, Out&& push) {
  for (int lap = 0; lap < laps; ++lap)
    for (const TrackGate& g : track.gates) push(GateOpening{g.p_world_ned_m, g.R_world_gate()});
}

struct PlannerConfig {
  double opening_half_m = 0.75;        ///< half the side of the square opening (GateModel::inner_size_m / 2)
  double gate_margin_m = 0.35;         ///< the passing point stays this far inside the opening's edge
  double through_speed_min_mps = 1.0;  ///< velocity component through each gate at least this
  /// The velocity through a gate stays within this angle of the gate's axis (the frame is 0.26 m
  /// deep: a steep crossing of the plane inside the opening still touches a bar); >= pi/2: any.
  double through_cone_rad = 0.6;
  /// The frame is solid: within tube_depth_m of a gate's plane (either side) the path stays inside
  /// the square of half-side tube_half_m about the centre (the opening less the drone's radius and a
  /// margin). The passing point alone would let a bang-bang path swing into the frame just before
  /// or after the plane. Each metre outside costs tube_weight_s_per_m seconds in the descent
  /// (0: unchecked).
  double tube_half_m = 0.5;
  double tube_depth_m = 0.35;
  double tube_weight_s_per_m = 0.0;
  double tube_window_s = 0.6;           ///< the segment's first and last this many seconds are checked
  int cold_iterations = 60;             ///< descent iterations without a previous plan
  int warm_iterations = 4;              ///< descent iterations per replan
  int redistribution_rounds = 2;        ///< thrust ball shared between axes (plan_segment)
  double initial_step_m = 0.3;          ///< first step of the descent (m for the passing points)
  double velocity_step_scale = 5.0;     ///< velocity steps (m/s) are this many times the position step
  double initial_speed_fraction = 0.6;  ///< cold start: speed sqrt(a d) times this at each gate
};

/// The planner, for at most MaxGates gates per plan.
template <std::size_t MaxGates>
class GateSequencePlanner {
 public:
  using Trajectory = PointMassTrajectory<MaxGates>;

  GateSequencePlanner(PlannerConfig config, PointMassLimits limits) noexcept
      : config_(config), limits_(limits), step_(config.initial_step_m) {}

  [[nodiscard]] const PlannerConfig& config() const noexcept { return config_; }
  [[nodiscard]] const PointMassLimits& limits() const noexcept { return limits_; }
  [[nodiscard]] const Trajectory& trajectory() const noexcept { return trajectory_; }
  [[nodiscard]] std::size_t gate_count() const noexcept { return n_; }
  /// Passing point of gate i of the last plan (world NED) and the velocity there.
  [[nodiscard]] Eigen::Vector3d passing_point(std::size_t i) const noexcept { return waypoint(i); }
  [[nodiscard]] const Eigen::Vector3d& passing_velocity(std::size_t i) const noexcept { return vel_[i]; }

  /// Forget the previous solution: the next plan starts cold.
  void invalidate() noexcept {
    warm_ = 0;
    continuable_ = false;
    step_ = config_.initial_step_m;
    delta_ = 0.1;
  }
  /// The first `k` gates of the previous solution were passed: keep the rest as the warm start.
  void drop_front(std::size_t k) noexcept {
    continuable_ = false;
    if (k >= warm_) {
      warm_ = 0;
      return;
    }
    for (std::size_t i = 0; i + k < warm_; ++i) {
      off_[i] = off_[i + k];
      vel_[i] = vel_[i + k];
    }
    warm_ -= k;
  }

  /// Plans from (p0, v0) through `gates` (the first min(size, MaxGates)); `iterations` < 0: the
  /// config's warm or cold count. Returns the trajectory (also kept: trajectory()).
  ///
  /// `continued_s` > 0: (p0, v0) is the last plan's state that many seconds on, and its first gate
  /// is still the first. The rest of the last plan's first segment is then kept as the solution for
  /// the same passing point and velocity: re-solving that segment from a point on itself can be
  /// longer (the per-axis synchronisation is a heuristic, not consistent along its own solution), and
  /// a replan must not take longer than flying on along the old one (before: the planned time could
  /// jump by a second between two frames, the pass speed falling from 11 to 5 m/s).
  const Trajectory& plan(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                         std::span<const GateOpening> gates, int iterations = -1,
                         double continued_s = 0.0) noexcept {
    prepare_continuation(p0, gates, continued_s);
    n_ = std::min(gates.size(), MaxGates);
    p0_ = p0;
    v0_ = v0;
    trajectory_.clear();
    if (n_ == 0 || !p0.allFinite() || !v0.allFinite()) {
      warm_ = 0;
      return trajectory_;
    }
    for (std::size_t i = 0; i < n_; ++i) gates_[i] = gates[i];
    const std::size_t warm = std::min(warm_, n_);
    for (std::size_t i = warm; i < n_; ++i) initial_guess(i);
    for (std::size_t i = 0; i < n_; ++i) project(i);
    if (iterations < 0) iterations = warm > 0 ? config_.warm_iterations : config_.cold_iterations;
    double total = evaluate_all();
    if (warm > 0) {
      // The previous solution can be a poor start from a state it did not expect (a local optimum
      // that brakes for nothing): start from the fresh guess when that is already faster.
      save();
      for (std::size_t i = 0; i < n_; ++i) {
        initial_guess(i);
        project(i);
      }
      const double fresh = evaluate_all();
      if (fresh < total) {
        total = fresh;
      } else {
        restore();
        total = evaluate_all();
      }
    }
    delta_ = 0.1;  // the sweep starts coarse on every plan (a stalled one shrinks it to nothing)
    double step = std::max(step_, 0.1 * config_.initial_step_m);
    for (int it = 0; it < iterations; ++it) {
      // A gradient step, halved until the total time drops (at most 3 times)...
      gradient();
      bool improved = false;
      for (int tries = 0; tries < 3 && !improved; ++tries) {
        save();
        for (std::size_t i = 0; i < n_; ++i) {
          off_[i] -= step * grad_off_[i];
          vel_[i] -= step * config_.velocity_step_scale * config_.velocity_step_scale * grad_vel_[i];
          project(i);
        }
        const double t = evaluate_all();
        if (t < total) {
          total = t;
          improved = true;
          step *= 1.5;
        } else {
          restore();
          step *= 0.5;
        }
      }
      if (!improved) evaluate_all();
      // ...then a coordinate sweep: the time is a maximum over axes, not smooth, and a gradient step
      // stalls at the kinks where a coordinate move still helps.
      total = coordinate_sweep(total);
    }
    step_ = std::clamp(step, 1e-4, 4.0 * config_.initial_step_m);
    for (std::size_t i = 0; i < n_; ++i) trajectory_.push(seg_[i]);
    warm_ = n_;
    continuable_ = true;
    first_gate_centre_ = gates_[0].centre_world_ned_m;
    total_ = trajectory_.duration_s();
    penalty_ = total - total_;
    return trajectory_;
  }

  /// Total time of the last plan.
  [[nodiscard]] double total_time_s() const noexcept { return total_; }
  /// The frame penalty the last plan still pays (0: its path stays inside every gate's tube).
  [[nodiscard]] double tube_penalty_s() const noexcept { return penalty_; }

 private:
  /// The last plan's first segment from `continued_s` on, if (p0, gates) continue it.
  void prepare_continuation(const Eigen::Vector3d& p0, std::span<const GateOpening> gates,
                            double continued_s) noexcept {
    have_continuation_ = false;
    if (!(continued_s > 0.0) || !continuable_ || warm_ == 0 || trajectory_.size() == 0 || gates.empty() ||
        (gates[0].centre_world_ned_m - first_gate_centre_).norm() > 1e-9)
      return;
    const Segment& first = trajectory_.segment(0);
    if (!first.feasible || continued_s >= first.duration_s) return;
    Segment s = first;
    for (auto& a : s.axis) a = detail::shifted(a, continued_s);
    s.duration_s = first.duration_s - continued_s;
    Eigen::Vector3d start;
    for (std::size_t k = 0; k < 3; ++k) start[static_cast<Eigen::Index>(k)] = s.axis[k].p0;
    if ((start - p0).norm() > 1e-6) return;
    cont_segment_ = s;
    cont_off_ = off_[0];
    cont_vel_ = vel_[0];
    have_continuation_ = true;
  }

  [[nodiscard]] Eigen::Vector3d waypoint(std::size_t i) const noexcept {
    return gates_[i].centre_world_ned_m + gates_[i].R_world_gate.col(0) * off_[i].x() +
           gates_[i].R_world_gate.col(1) * off_[i].y();
  }
  [[nodiscard]] Segment segment_into(std::size_t i) const noexcept {
    if (i == 0 && have_continuation_ && (off_[0] - cont_off_).cwiseAbs().maxCoeff() < 1e-9 &&
        (vel_[0] - cont_vel_).cwiseAbs().maxCoeff() < 1e-9)
      return cont_segment_;
    const Eigen::Vector3d pa = i == 0 ? p0_ : waypoint(i - 1);
    const Eigen::Vector3d va = i == 0 ? v0_ : vel_[i - 1];
    return plan_segment(pa, va, waypoint(i), vel_[i], limits_, config_.redistribution_rounds);
  }
  /// The descent's cost: the total time plus the frame penalties.
  double evaluate_all() noexcept {
    double t = 0.0;
    for (std::size_t i = 0; i < n_; ++i) {
      seg_[i] = segment_into(i);
      pen_[i] = tube_penalty(i, seg_[i]);
      t += seg_[i].duration_s + pen_[i];
    }
    return t;
  }
  [[nodiscard]] double cost(std::size_t i, const Segment& s) const noexcept {
    return s.duration_s + tube_penalty(i, s);
  }
  /// Cost of the segments gate i's variables touch (into i and out of i).
  [[nodiscard]] double local_time(std::size_t i) const noexcept {
    double t = cost(i, segment_into(i));
    if (i + 1 < n_) t += cost(i + 1, segment_into(i + 1));
    return t;
  }
  [[nodiscard]] double stored_cost(std::size_t i) const noexcept { return seg_[i].duration_s + pen_[i]; }
  /// How far (m) segment i leaves the tube of the gate it ends at and of the one it starts from,
  /// times the weight: sampled over the first and last tube_window_s of the segment. (Fewer samples
  /// over a window scaled to the crossing speed halve the cost but flipped racer_5inch_twr8 circuit
  /// to a collision: the landscape is that narrow.)
  [[nodiscard]] double tube_penalty(std::size_t i, const Segment& s) const noexcept {
    if (!(config_.tube_weight_s_per_m > 0.0) || !s.feasible) return 0.0;
    constexpr int samples = 16;
    const double span = std::min(s.duration_s, config_.tube_window_s);
    double worst = 0.0;
    auto check = [&](const GateOpening& g, double t) {
      Eigen::Vector3d p;
      double v = 0.0, a = 0.0;
      for (std::size_t k = 0; k < 3; ++k) s.axis[k].sample(t, p[static_cast<Eigen::Index>(k)], v, a);
      const Eigen::Vector3d q = g.R_world_gate.transpose() * (p - g.centre_world_ned_m);
      if (std::abs(q.z()) > config_.tube_depth_m) return;
      worst = std::max(worst, std::max(std::abs(q.x()), std::abs(q.y())) - config_.tube_half_m);
    };
    for (int k = 0; k < samples; ++k) {
      const double u = span * static_cast<double>(k) / (samples - 1);
      check(gates_[i], s.duration_s - u);
      if (i > 0) check(gates_[i - 1], u);
    }
    return config_.tube_weight_s_per_m * worst;
  }
  /// Tries +-delta on every variable (accepting what lowers the time); delta grows on success and
  /// shrinks when a whole sweep finds nothing. Returns the new total.
  double coordinate_sweep(double total) noexcept {
    bool any = false;
    for (std::size_t i = 0; i < n_; ++i) {
      for (int k = 0; k < 5; ++k) {
        double& x = k < 2 ? off_[i][k] : vel_[i][k - 2];
        const double delta = k < 2 ? delta_ : delta_ * config_.velocity_step_scale;
        const double base = stored_cost(i) + (i + 1 < n_ ? stored_cost(i + 1) : 0.0);
        const Eigen::Vector2d keep_off = off_[i];
        const Eigen::Vector3d keep_vel = vel_[i];
        for (const double sgn : {1.0, -1.0}) {
          x += sgn * delta;
          project(i);
          const Segment into = segment_into(i);
          const Segment out = i + 1 < n_ ? segment_into(i + 1) : Segment{};
          const double pen_into = tube_penalty(i, into);
          const double pen_out = i + 1 < n_ ? tube_penalty(i + 1, out) : 0.0;
          const double t = into.duration_s + pen_into + (i + 1 < n_ ? out.duration_s + pen_out : 0.0);
          if (into.feasible && (i + 1 >= n_ || out.feasible) && t < base - 1e-12) {
            total += t - base;
            seg_[i] = into;
            pen_[i] = pen_into;
            if (i + 1 < n_) {
              seg_[i + 1] = out;
              pen_[i + 1] = pen_out;
            }
            any = true;
            break;
          }
          off_[i] = keep_off;
          vel_[i] = keep_vel;
        }
      }
    }
    delta_ = std::clamp(any ? delta_ * 1.5 : delta_ * 0.5, 1e-4, 1.0);
    return total;
  }

  void gradient() noexcept {
    constexpr double h = 1e-4;
    for (std::size_t i = 0; i < n_; ++i) {
      const double base = stored_cost(i) + (i + 1 < n_ ? stored_cost(i + 1) : 0.0);
      for (int k = 0; k < 2; ++k) {
        const double keep = off_[i][k];
        off_[i][k] = keep + h;
        grad_off_[i][k] = finite_or_zero((local_time(i) - base) / h);
        off_[i][k] = keep;
      }
      for (int k = 0; k < 3; ++k) {
        const double keep = vel_[i][k];
        vel_[i][k] = keep + h;
        grad_vel_[i][k] = finite_or_zero((local_time(i) - base) / h);
        vel_[i][k] = keep;
      }
    }
  }
  static double finite_or_zero(double v) noexcept {
    return std::isfinite(v) ? std::clamp(v, -1e3, 1e3) : 0.0;
  }
  void save() noexcept {
    saved_off_ = off_;
    saved_vel_ = vel_;
  }
  void restore() noexcept {
    off_ = saved_off_;
    vel_ = saved_vel_;
  }
  void project(std::size_t i) noexcept {
    const double h = std::max(0.0, config_.opening_half_m - config_.gate_margin_m);
    off_[i] = off_[i].cwiseMax(-h).cwiseMin(h);
    const Eigen::Vector3d n = gates_[i].R_world_gate.col(2);
    const double tan_cone =
        config_.through_cone_rad < 0.5 * std::numbers::pi ? std::tan(config_.through_cone_rad) : 1e9;
    for (int pass = 0; pass < 2; ++pass) {
      const double through = vel_[i].dot(n);
      if (through < config_.through_speed_min_mps) vel_[i] += (config_.through_speed_min_mps - through) * n;
      const double along = vel_[i].dot(n);
      const Eigen::Vector3d lateral = vel_[i] - along * n;
      if (lateral.norm() > tan_cone * along)
        vel_[i] = along * n + lateral * (tan_cone * along / lateral.norm());
      vel_[i] = vel_[i].cwiseMax(-limits_.speed_max_mps).cwiseMin(limits_.speed_max_mps);
    }
    if (!off_[i].allFinite()) off_[i].setZero();
    if (!vel_[i].allFinite()) vel_[i] = config_.through_speed_min_mps * n;
  }
  void initial_guess(std::size_t i) noexcept {
    off_[i].setZero();
    const Eigen::Vector3d c = gates_[i].centre_world_ned_m;
    const Eigen::Vector3d prev = i == 0 ? p0_ : gates_[i - 1].centre_world_ned_m;
    const Eigen::Vector3d n = gates_[i].R_world_gate.col(2);
    Eigen::Vector3d d_in = c - prev;
    const double len_in = d_in.norm();
    d_in = len_in > 1e-6 ? Eigen::Vector3d(d_in / len_in) : n;
    Eigen::Vector3d dir = d_in + n;
    double len = len_in;
    if (i + 1 < n_) {
      const Eigen::Vector3d d_out = gates_[i + 1].centre_world_ned_m - c;
      len = std::min(len, d_out.norm());
      if (d_out.norm() > 1e-6) dir += d_out.normalized();
    }
    dir = dir.norm() > 1e-6 ? Eigen::Vector3d(dir.normalized()) : n;
    const double a = 0.5 * limits_.thrust_accel_max_mps2;
    const double speed = std::min(limits_.speed_max_mps, config_.initial_speed_fraction * std::sqrt(a * len));
    vel_[i] = speed * dir;
  }

  PlannerConfig config_;
  PointMassLimits limits_;
  std::array<GateOpening, MaxGates> gates_{};
  std::array<Eigen::Vector2d, MaxGates> off_{};
  std::array<Eigen::Vector3d, MaxGates> vel_{};
  std::array<Eigen::Vector2d, MaxGates> saved_off_{};
  std::array<Eigen::Vector3d, MaxGates> saved_vel_{};
  std::array<Eigen::Vector2d, MaxGates> grad_off_{};
  std::array<Eigen::Vector3d, MaxGates> grad_vel_{};
  std::array<Segment, MaxGates> seg_{};
  std::array<double, MaxGates> pen_{};
  Segment cont_segment_{};  ///< the rest of the last plan's first segment (plan's continued_s)
  Eigen::Vector2d cont_off_ = Eigen::Vector2d::Zero();
  Eigen::Vector3d cont_vel_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d first_gate_centre_ = Eigen::Vector3d::Zero();
  bool have_continuation_ = false;
  bool continuable_ = false;
  Trajectory trajectory_;
  Eigen::Vector3d p0_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v0_ = Eigen::Vector3d::Zero();
  std::size_t n_ = 0;
  std::size_t warm_ = 0;
  double step_ = 0.3;
  double delta_ = 0.1;  ///< coordinate-sweep step (m; velocities: x velocity_step_scale)
  double total_ = 0.0;
  double penalty_ = 0.0;
};

}  // namespace racetick::planning
