// The error-state filter's recent past, for gate fixes that arrive late (a frame delivered after its
// capture): a fixed-capacity ring of the filter's state (nominal state, covariance, what the
// updates remember) after each step, with what made the step (an IMU sample, holding the last sample
// up to a frame's time, or a gate fix), so the filter can go back to a fix's capture time, take the
// fix there and re-run the steps since, the later fixes among them.
// Allocated once at construction; nothing after. docs/estimation.md, "Late gate fixes".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "racetick/concepts/state_estimator.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/estimation/detail/eskf_update.hpp"
#include "racetick/estimation/detail/gate_fix_model.hpp"

namespace racetick::detail {

/// What the filter's updates remember from one fix to the next (restored with a snapshot, so that
/// the fixes re-run after a late one see what they saw the first time, and are counted once).
struct EskfUpdateMemory {
  Sighting sighting{};  ///< the last sighting no map gate took (relative update)
  int consecutive_rejected = 0;
  int last_fix_gate = -1;
  double last_fix_t_s = -std::numeric_limits<double>::infinity();
  std::uint64_t accepted = 0;           ///< fixes taken (position-only ones included)
  std::uint64_t position_accepted = 0;  ///< of those, taken for the gate centre alone
  std::uint64_t rejected = 0;
  std::uint64_t outer_frame = 0;  ///< dropped as a gate's outer frame (EskfConfig::outer_frame_ratio)
  std::uint64_t relative_accepted = 0;
  std::uint64_t relocalisations = 0;
};

/// The filter's state at one time: nominal state, covariance, the IMU sample it holds, and what its
/// updates remember.
struct EskfSnapshot {
  double t_s = 0.0;
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_world_ned_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();
  EskfMatrix P = EskfMatrix::Zero();
  ImuSample last{};
  bool have_last = false;
  EskfUpdateMemory memory{};
};

/// What brought the filter to a snapshot: its start, an IMU sample (`sample`), holding the last
/// sample up to `t_s` (a frame's time), or a gate fix (`fix`, at the filter's time then).
enum class EskfStepKind : unsigned char { start, imu, hold, fix };

struct EskfStep {
  EskfStepKind kind = EskfStepKind::start;
  ImuSample sample{};  ///< imu: the sample; hold: sample.t_s is the time held to
  GateFix fix{};       ///< fix: the fix
};

class EskfHistory {
 public:
  explicit EskfHistory(std::size_t capacity = 64)
      : entries_(capacity > 0 ? capacity : 1), replay_(entries_.size()) {}

  [[nodiscard]] std::size_t capacity() const noexcept { return entries_.size(); }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  void clear() noexcept { size_ = 0; }

  /// Appends (the oldest entry goes when full).
  void push(const EskfStep& step, const EskfSnapshot& x) noexcept {
    if (size_ == entries_.size()) {
      head_ = (head_ + 1) % entries_.size();
      --size_;
    }
    Entry& e = entries_[(head_ + size_) % entries_.size()];
    e.step = step;
    e.x = x;
    ++size_;
  }
  /// The newest snapshot (an update at the filter's current time replaces it).
  [[nodiscard]] EskfSnapshot& newest() noexcept { return at(size_ - 1).x; }
  [[nodiscard]] double oldest_t_s() const noexcept { return at(0).x.t_s; }

  /// Index (0 = oldest) of the newest snapshot at or before t_s; -1 when all are later.
  [[nodiscard]] long find(double t_s) const noexcept {
    for (std::size_t i = size_; i-- > 0;)
      if (at(i).x.t_s <= t_s) return static_cast<long>(i);
    return -1;
  }

  /// Keeps the entries up to index i, returns the snapshot there and the steps after it (oldest
  /// first; valid until the next rewind).
  [[nodiscard]] const EskfSnapshot& rewind(std::size_t i, std::size_t& steps_after,
                                           const EskfStep*& steps) noexcept {
    steps_after = size_ - (i + 1);
    for (std::size_t k = 0; k < steps_after; ++k) replay_[k] = at(i + 1 + k).step;
    size_ = i + 1;
    steps = replay_.data();
    return at(i).x;
  }

 private:
  struct Entry {
    EskfStep step;
    EskfSnapshot x;
  };
  [[nodiscard]] Entry& at(std::size_t i) noexcept { return entries_[(head_ + i) % entries_.size()]; }
  [[nodiscard]] const Entry& at(std::size_t i) const noexcept {
    return entries_[(head_ + i) % entries_.size()];
  }

  std::vector<Entry> entries_;
  std::vector<EskfStep> replay_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace racetick::detail
