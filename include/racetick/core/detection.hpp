// Detections: gate candidates of one frame, with YOLO-style normalised boxes, in a fixed-capacity
// container so the hot path never allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "racetick/core/assert.hpp"

namespace racetick {

/// Normalised box, YOLO style: centre and size as fractions of the image width / height.
struct BBoxNorm {
  double cx = 0.0;
  double cy = 0.0;
  double w = 0.0;
  double h = 0.0;
};

struct Detection {
  BBoxNorm bbox;
  double confidence = 0.0;  ///< [0, 1]
  int class_id = 0;
  /// Gate identity when the detector knows it (a learned detector with per-gate classes, ground
  /// truth); -1 when it does not (colour detectors).
  int gate_id = -1;
};

/// A fixed-capacity list of detections. push_back past capacity drops the candidate and counts it.
class Detections {
 public:
  static constexpr std::size_t capacity = 16;

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool full() const noexcept { return size_ == capacity; }
  [[nodiscard]] std::size_t overflow_count() const noexcept { return overflow_; }

  /// Returns false (and counts the drop) when the list is full.
  bool push_back(const Detection& d) noexcept {
    if (size_ == capacity) {
      ++overflow_;
      return false;
    }
    items_[size_++] = d;
    return true;
  }
  void clear() noexcept {
    size_ = 0;
    overflow_ = 0;
  }

  [[nodiscard]] const Detection& operator[](std::size_t i) const noexcept {
    RACETICK_ASSERT(i < size_);
    return items_[i];
  }
  [[nodiscard]] Detection& operator[](std::size_t i) noexcept {
    RACETICK_ASSERT(i < size_);
    return items_[i];
  }
  [[nodiscard]] const Detection* begin() const noexcept { return items_.data(); }
  [[nodiscard]] const Detection* end() const noexcept { return items_.data() + size_; }
  [[nodiscard]] Detection* begin() noexcept { return items_.data(); }
  [[nodiscard]] Detection* end() noexcept { return items_.data() + size_; }

 private:
  std::array<Detection, capacity> items_{};
  std::size_t size_ = 0;
  std::size_t overflow_ = 0;
};

}  // namespace racetick
