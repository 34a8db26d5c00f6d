// RaceStateMachine: the six race states and their transitions (docs/architecture.md, "The race state
// machine"), deterministic: a pure function of its inputs and its own counters, no clocks, no I/O. The
// pass-through rule is the seed design's: a plain distance threshold false-triggers on PnP noise at close
// range, so commitment needs closing motion over several consecutive frames. With a drone position and
// the map (StateInput::p_gate_target_m), a crossing of the target's plane inside its opening that the
// seed rule has not counted within a few frames is counted too: at speed only ~3 frames fall inside
// 2.5 m, and a fused range that lags, or a crash trigger right after the plane, would lose the pass.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>

#include "racetick/core/drone_state.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct RaceStateConfig {
  /// Gates to pass in the run (gates per lap x laps); DONE after the last. 0: never DONE.
  int gate_count = 0;

  // Pass-through rule (seed defaults).
  double transit_distance_m = 2.5;   ///< close_enough = dist < this
  double closing_per_frame_m = 0.1;  ///< closing = prev_dist - dist > this
  int commit_frames = 3;             ///< consecutive close_enough AND closing frames to commit
  /// After commit, the distance must rise this far above its minimum to count as "increasing";
  /// it keeps one noisy frame at the closest point from ending TRANSIT before the gate is behind.
  double pass_margin_m = 0.15;
  int transit_timeout_frames = 90;  ///< TRANSIT without a pass for this long -> SEEK (3 s at 30 Hz)

  // Map-confirmed pass (only with StateInput::p_gate_target_m): the drone state crossed the target
  // gate's plane (through direction) within this half-size of its centre (the opening's half plus the
  // position error)...
  double map_pass_half_m = 1.0;
  /// ...and the seed rule did not count it within this many frames (or a crash trigger came first):
  /// then it counts. The seed rule keeps the pass in slow flight, where it counts within a frame or
  /// two of the plane. < 0: off.
  int map_pass_grace_frames = 3;

  int seek_after_missed_frames = 12;  ///< N of "no gate detected for N frames"
  int reacquire_frames = 1;           ///< consecutive detections to leave SEEK

  // RECOVER triggers (in SEEK, APPROACH, TRANSIT; a collision in RECOVER restarts it).
  double crash_accel_mps2 = 6.0 * gravity_mps2;             ///< |specific force| spike (max thrust is ~4.5 g)
  double crash_tilt_rad = 80.0 * std::numbers::pi / 180.0;  ///< attitude excursion
  double min_altitude_m = 0.25;  ///< when altitude is known and the drone has been airborne
  double max_altitude_m = 60.0;
  double airborne_altitude_m = 0.6;  ///< altitude that arms the low-altitude trigger

  // RECOVER exit.
  double level_tilt_rad = 15.0 * std::numbers::pi / 180.0;
  double level_rate_radps = 1.5;
  int recover_min_frames = 6;  ///< level-off is held at least this long
};

/// The field table (io/config_json.hpp): one line per member, its JSON key as in meta.json.
template <class V>
void fields(V& v, RaceStateConfig& c) {
  v.field("gate_count", c.gate_count);
  v.field("transit_distance_m", c.transit_distance_m);
  v.field("closing_per_frame_m", c.closing_per_frame_m);
  v.field("commit_frames", c.commit_frames);
  v.field("pass_margin_m", c.pass_margin_m);
  v.field("transit_timeout_frames", c.transit_timeout_frames);
  v.field("map_pass_half_m", c.map_pass_half_m);
  v.field("map_pass_grace_frames", c.map_pass_grace_frames);
  v.field("seek_after_missed_frames", c.seek_after_missed_frames);
  v.field("reacquire_frames", c.reacquire_frames);
  v.field("crash_accel_mps2", c.crash_accel_mps2);
  v.field("crash_tilt_rad", c.crash_tilt_rad);
  v.field("min_altitude_m", c.min_altitude_m);
  v.field("max_altitude_m", c.max_altitude_m);
  v.field("airborne_altitude_m", c.airborne_altitude_m);
  v.field("level_tilt_rad", c.level_tilt_rad);
  v.field("level_rate_radps", c.level_rate_radps);
  v.field("recover_min_frames", c.recover_min_frames);
}

/// What the state machine sees each frame.
struct StateInput {
  bool target_detected = false;          ///< perception found the target gate in this frame
  std::optional<double> distance_m;      ///< fused range to the target gate, when it has an estimate
  const Telemetry* telemetry = nullptr;  ///< may be null (no crash checks then)
  /// The StateEstimator's state: the tilt checks read its attitude. Null: the telemetry's attitude.
  const DroneState* drone = nullptr;
  /// The drone state's position in the target gate's frame (x right, y down, z through; the map's
  /// gate the race needs next), when the host has a map and a position. Nullopt: seed rule only.
  std::optional<Eigen::Vector3d> p_gate_target_m{};
};

/// Tilt of the body z axis from the world down axis, radians. A quaternion that is not unit length
/// is normalised first; a zero, non-finite or overflowing one is no attitude at all: NaN (never
/// "level", never a crash by attitude).
inline double tilt_rad(const Eigen::Quaterniond& q_wb) noexcept {
  const double norm = q_wb.norm();
  if (!std::isfinite(norm) || !(norm > 1e-9)) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d z_body_in_world = Eigen::Quaterniond(q_wb.coeffs() / norm) * Eigen::Vector3d::UnitZ();
  return std::acos(std::clamp(z_body_in_world.z(), -1.0, 1.0));
}

/// Tilt of the drone's attitude as a StateInput gives it (the DroneState's, else the telemetry's);
/// NaN when neither has one (no crash by attitude; RECOVER does not end on it).
inline double tilt_rad(const StateInput& in) noexcept {
  if (in.drone != nullptr) {
    return in.drone->attitude_valid ? tilt_rad(in.drone->q_wb) : std::numeric_limits<double>::quiet_NaN();
  }
  if (in.telemetry != nullptr && in.telemetry->q_wb) return tilt_rad(*in.telemetry->q_wb);
  return std::numeric_limits<double>::quiet_NaN();
}

class RaceStateMachine {
 public:
  explicit RaceStateMachine(RaceStateConfig config = {}) noexcept : config_(config) {}

  [[nodiscard]] RaceState state() const noexcept { return state_; }
  [[nodiscard]] int gates_passed() const noexcept { return gates_passed_; }
  [[nodiscard]] int missed_frames() const noexcept { return missed_frames_; }
  [[nodiscard]] int commit_streak() const noexcept { return commit_streak_; }
  [[nodiscard]] bool committed() const noexcept { return state_ == RaceState::transit; }
  /// True when a step without the target detected would take APPROACH to SEEK (the missed-frames
  /// rule); RaceTick reseeds the target from the map then instead.
  [[nodiscard]] bool seeks_on_next_miss() const noexcept {
    return state_ == RaceState::approach && missed_frames_ + 1 >= config_.seek_after_missed_frames;
  }
  [[nodiscard]] RecoverCause last_recover_cause() const noexcept { return recover_cause_; }
  [[nodiscard]] const RaceStateConfig& config() const noexcept { return config_; }

  /// Back to IDLE with no gates passed.
  void reset() noexcept { *this = RaceStateMachine(config_); }

  StateStep step(const StateInput& in) noexcept {
    StateStep out;
    out.from = state_;
    ++frames_in_state_;  // frames since this state was entered (the entering frame is 0)
    missed_frames_ = in.target_detected ? 0 : missed_frames_ + 1;
    detected_streak_ = in.target_detected ? detected_streak_ + 1 : 0;
    update_airborne(in.telemetry);
    const bool crossed = track_plane(in.p_gate_target_m);

    if (state_ != RaceState::idle && state_ != RaceState::done) {
      const RecoverCause cause = crash_cause(in.telemetry, tilt_rad(in));
      const bool crash =
          cause != RecoverCause::none && (state_ != RaceState::recover || cause == RecoverCause::collision);
      // A crossing the seed rule has not counted: after the grace frames, or before a crash resets it.
      if (crossed && (crash || crossed_frames_ >= config_.map_pass_grace_frames)) {
        count_pass(out);
        if (state_ == RaceState::done) {
          finish(out, in);
          return out;
        }
        if (!crash) {
          // APPROACH and TRANSIT move on to the next gate; SEEK and RECOVER carry on.
          if (state_ == RaceState::approach || state_ == RaceState::transit) enter(RaceState::approach);
          finish(out, in);
          return out;
        }
      }
      if (crash) {
        recover_cause_ = cause;
        out.recover_cause = cause;
        enter(RaceState::recover);
        finish(out, in);
        return out;
      }
    }

    switch (state_) {
      case RaceState::idle:
        if (in.target_detected) enter(RaceState::approach);
        break;
      case RaceState::seek:
        if (detected_streak_ >= std::max(1, config_.reacquire_frames)) enter(RaceState::approach);
        break;
      case RaceState::approach:
        if (commit_rule(in.distance_m)) {
          enter(RaceState::transit);
        } else if (missed_frames_ >= config_.seek_after_missed_frames) {
          enter(RaceState::seek);
        }
        break;
      case RaceState::transit:
        if (in.distance_m) min_distance_since_commit_ = std::min(min_distance_since_commit_, *in.distance_m);
        if (in.distance_m && *in.distance_m > min_distance_since_commit_ + config_.pass_margin_m) {
          count_pass(out);
          if (state_ != RaceState::done) enter(RaceState::approach);
        } else if (frames_in_state_ >= config_.transit_timeout_frames) {
          enter(RaceState::seek);
        }
        break;
      case RaceState::recover:
        if (frames_in_state_ >= config_.recover_min_frames && is_level(in.telemetry, tilt_rad(in))) {
          if (in.target_detected) {
            enter(RaceState::approach);
          } else if (missed_frames_ >= config_.seek_after_missed_frames) {
            enter(RaceState::seek);
          }
        }
        break;
      case RaceState::done: break;
    }
    finish(out, in);
    return out;
  }

 private:
  // One pass counted (by either rule): the next gate is the target, its plane not yet seen.
  void count_pass(StateStep& out) noexcept {
    ++gates_passed_;
    out.gate_passed = true;
    crossed_frames_ = -1;
    previous_p_gate_.reset();
    if (config_.gate_count > 0 && gates_passed_ >= config_.gate_count) enter(RaceState::done);
  }

  // Follows the drone through the target gate's frame; true while a crossing of its plane inside
  // map_pass_half_m (from before it to past it, in APPROACH, TRANSIT or SEEK) is waiting to be counted.
  // crossed_frames_ counts the frames since that crossing.
  bool track_plane(const std::optional<Eigen::Vector3d>& p) noexcept {
    if (config_.map_pass_grace_frames < 0) return false;
    if (crossed_frames_ >= 0) {
      ++crossed_frames_;
      return true;
    }
    // Crossings count flying at the gate or searching for it (a drone at speed flies on through a
    // SEEK frame, and the crossing in it is a pass), not levelling off in RECOVER.
    if (!p || !p->allFinite() ||
        (state_ != RaceState::approach && state_ != RaceState::transit && state_ != RaceState::seek)) {
      previous_p_gate_.reset();
      return false;
    }
    if (previous_p_gate_ && previous_p_gate_->z() < 0.0 && p->z() >= 0.0) {
      const double s = -previous_p_gate_->z() / (p->z() - previous_p_gate_->z());
      const Eigen::Vector3d at = *previous_p_gate_ + s * (*p - *previous_p_gate_);
      if (std::abs(at.x()) <= config_.map_pass_half_m && std::abs(at.y()) <= config_.map_pass_half_m) {
        crossed_frames_ = 0;
      }
    }
    previous_p_gate_ = *p;
    return crossed_frames_ >= 0;
  }

  void enter(RaceState next) noexcept {
    state_ = next;
    frames_in_state_ = 0;
    commit_streak_ = 0;
    closest_m_ = std::numeric_limits<double>::infinity();
    previous_distance_m_.reset();
    min_distance_since_commit_ = std::numeric_limits<double>::infinity();
  }

  void finish(StateStep& out, const StateInput& in) noexcept {
    // On the frame of a pass the distance is still the passed gate's: it says nothing of the next.
    if (in.distance_m && !out.gate_passed) {
      previous_distance_m_ = *in.distance_m;
      closest_m_ = std::min(closest_m_, *in.distance_m);
    }
    out.to = state_;
    out.gates_passed = gates_passed_;
  }

  // close_enough AND closing for commit_frames consecutive frames (seed rule). A closing frame must
  // also reach a new closest approach to this gate: noise that jitters inside a band can step
  // down three times in a row, but it cannot keep beating its own minimum.
  bool commit_rule(const std::optional<double>& distance_m) noexcept {
    if (!distance_m || !previous_distance_m_) {
      commit_streak_ = 0;
      return false;
    }
    const bool close_enough = *distance_m < config_.transit_distance_m;
    const bool closing =
        (*previous_distance_m_ - *distance_m) > config_.closing_per_frame_m && *distance_m < closest_m_;
    commit_streak_ = (close_enough && closing) ? commit_streak_ + 1 : 0;
    return commit_streak_ >= config_.commit_frames;
  }

  void update_airborne(const Telemetry* tel) noexcept {
    if (tel != nullptr && tel->altitude_m && *tel->altitude_m > config_.airborne_altitude_m) {
      airborne_ = true;
    }
  }

  [[nodiscard]] RecoverCause crash_cause(const Telemetry* tel, double tilt) const noexcept {
    if (tel == nullptr) return RecoverCause::none;
    if (tel->collision) return RecoverCause::collision;
    const double a = tel->accel_frd_mps2.norm();
    if (std::isfinite(a) && a > config_.crash_accel_mps2) return RecoverCause::accel_spike;
    if (std::isfinite(tilt) && tilt > config_.crash_tilt_rad) return RecoverCause::attitude;
    if (tel->altitude_m && std::isfinite(*tel->altitude_m)) {
      const double alt = *tel->altitude_m;
      if ((airborne_ && alt < config_.min_altitude_m) || alt > config_.max_altitude_m) {
        return RecoverCause::altitude;
      }
    }
    return RecoverCause::none;
  }

  [[nodiscard]] bool is_level(const Telemetry* tel, double tilt) const noexcept {
    if (tel == nullptr) return true;
    const double rate = tel->omega_frd_radps.norm();
    // No attitude known (NaN tilt): not level, RECOVER holds.
    bool ok = std::isfinite(tilt) && tilt < config_.level_tilt_rad && std::isfinite(rate) &&
              rate < config_.level_rate_radps;
    if (tel->altitude_m && std::isfinite(*tel->altitude_m) && airborne_) {
      ok = ok && *tel->altitude_m >= config_.min_altitude_m;
    }
    return ok;
  }

  RaceStateConfig config_;
  RaceState state_ = RaceState::idle;
  int gates_passed_ = 0;
  int frames_in_state_ = 0;
  int missed_frames_ = 0;
  int detected_streak_ = 0;
  int commit_streak_ = 0;
  bool airborne_ = false;
  RecoverCause recover_cause_ = RecoverCause::none;
  std::optional<double> previous_distance_m_;
  double closest_m_ = std::numeric_limits<double>::infinity();  ///< closest approach in this state
  double min_distance_since_commit_ = std::numeric_limits<double>::infinity();
  std::optional<Eigen::Vector3d> previous_p_gate_;  ///< last position in the target gate's frame
  int crossed_frames_ = -1;  ///< frames since an uncounted crossing of the target's plane (-1: none)
};

}  // namespace racetick
