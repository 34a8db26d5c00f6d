// The error-state filter's recent past, for gate fixes that arrive late (a frame delivered after its
// capture): a fixed-capacity ring of the nominal state and covariance after each propagation step,
// with what made the step (an IMU sample, or holding the last sample up to a frame's time), so the
// filter can go back to a fix's capture time, take the fix there and re-run the steps since.
// Allocated once at construction; nothing after. docs/estimation.md, "Late gate fixes".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <vector>

#include "racetick/core/telemetry.hpp"
#include "racetick/estimation/detail/eskf_update.hpp"

namespace racetick::detail {

/// The filter's state at one time: nominal state, covariance, and the IMU sample it holds.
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
};

/// What brought the filter to a snapshot: its start, an IMU sample (`sample`), or holding the last
/// sample up to `t_s` (a frame's time).
enum class EskfStepKind : unsigned char { start, imu, hold };

struct EskfStep {
  EskfStepKind kind = EskfStepKind::start;
  ImuSample sample{};  ///< imu: the sample; hold: sample.t_s is the time held to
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
