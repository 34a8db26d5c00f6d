// MapGateTarget: which gate of the map a map-following controller flies to, from the state
// machine's pass count and the drone's position estimate. The count alone is not enough at speed:
// the seed's pass rule counts a gate up to ~2.5 m before its plane (a controller that turned to the
// next gate there would cut through the counted one's frame), and it can count a pass a few frames
// late (the controller must already fly to the next gate). Used by TrajectoryPilot and by
// PolicyController for policies whose gate observation comes from the map. Allocation-free after
// construction, noexcept.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "racetick/core/drone_state.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/planning/gate_sequence_planner.hpp"

namespace racetick {

/// How far before a counted gate's plane the drone keeps it as its target (m).
inline constexpr double counted_gate_hold_m = 4.0;

/// Whether a map-following controller can fly on this estimate: position and velocity valid, and
/// position, velocity and attitude finite (a zero quaternion cannot be normalised).
[[nodiscard]] inline bool map_estimate_usable(const DroneState& d) noexcept {
  return d.position_valid && d.velocity_valid && d.p_world_ned_m.allFinite() &&
         d.v_world_ned_mps.allFinite() && d.q_wb.coeffs().allFinite() && d.q_wb.norm() > 1e-6;
}

class MapGateTarget {
 public:
  MapGateTarget() = default;
  /// `opening_half_m`: half the opening's side; the opening grown by 1 m is "about inside".
  MapGateTarget(const TrackMap& map, double opening_half_m) : opening_half_m_(opening_half_m) {
    if (map.gates.empty()) return;
    planning::openings_of(map, 1, [&](const planning::GateOpening& g) { gates_.push_back(g); });
    total_gates_ = map.gate_count_total();
  }

  [[nodiscard]] bool empty() const noexcept { return gates_.empty(); }
  [[nodiscard]] int total_gates() const noexcept { return total_gates_; }
  /// One lap of openings, race order.
  [[nodiscard]] const std::vector<planning::GateOpening>& gates() const noexcept { return gates_; }
  /// The opening of race-order gate `race_index` (any lap). Precondition: !empty().
  [[nodiscard]] const planning::GateOpening& gate(int race_index) const noexcept {
    return gates_[static_cast<std::size_t>(std::max(0, race_index)) % gates_.size()];
  }

  /// The race-order index of the gate to fly to (total_gates() when none is left): the state
  /// machine's count, moved on when the estimate crossed the target's plane inside (about) its
  /// opening before the machine counted it, and held on a counted gate whose plane is still ahead.
  int update(int gates_passed, const Eigen::Vector3d& p_world_ned_m) noexcept {
    if (gates_.empty()) return gates_passed;
    const Eigen::Vector3d& p = p_world_ned_m;
    if (gates_passed != last_gates_passed_) {
      ahead_ = std::max(0, ahead_ - (gates_passed - last_gates_passed_));
      last_gates_passed_ = gates_passed;
      side_valid_ = false;
    }
    const int target = gates_passed + ahead_;
    const double lateral = opening_half_m_ + 1.0;
    // The state machine counts a pass up to ~2.5 m before the gate's plane (the seed's rule): until
    // the estimate crosses that plane the counted gate stays the target.
    // Once the estimate is past that plane the hold is over for good: a drone that turns back
    // behind it (a split-S reverses just after the gate) must not fly through it again.
    if (ahead_ == 0 && target > 0 && target <= total_gates_ && crossed_ != target - 1) {
      const planning::GateOpening& c = gate(target - 1);
      const Eigen::Vector3d q = c.R_world_gate.transpose() * (p - c.centre_world_ned_m);
      if (q.z() >= 0.0) {
        crossed_ = target - 1;
      } else if (q.z() > -counted_gate_hold_m && std::abs(q.x()) < lateral && std::abs(q.y()) < lateral) {
        return target - 1;
      }
    }
    if (target >= total_gates_) return target;
    const planning::GateOpening& g = gate(target);
    const Eigen::Vector3d q = g.R_world_gate.transpose() * (p - g.centre_world_ned_m);
    const bool near = std::abs(q.x()) < lateral && std::abs(q.y()) < lateral;
    if (side_valid_ && target == side_target_ && last_side_z_ < 0.0 && q.z() >= 0.0 && near && ahead_ < 2) {
      crossed_ = target;
      ++ahead_;
      side_valid_ = false;
      return gates_passed + ahead_;
    }
    side_target_ = target;
    last_side_z_ = q.z();
    side_valid_ = true;
    return target;
  }

 private:
  std::vector<planning::GateOpening> gates_;  ///< one lap, race order
  double opening_half_m_ = 0.75;
  int total_gates_ = 0;
  int ahead_ = 0;     ///< plane crossings the state machine has not counted yet
  int crossed_ = -1;  ///< the last gate whose plane the estimate crossed (no hold on it again)
  int last_gates_passed_ = 0;
  int side_target_ = -1;
  double last_side_z_ = 0.0;
  bool side_valid_ = false;
};

}  // namespace racetick
