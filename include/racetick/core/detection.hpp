// Detections: gate candidates of one frame, with YOLO-style normalised boxes, in a fixed-capacity
// container so the hot path never allocates.
#pragma once

#include <algorithm>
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

/// Area of the overlap of two boxes (in normalised units: a fraction of the image's area); 0 when
/// they do not overlap.
[[nodiscard]] inline double box_intersection(const BBoxNorm& a, const BBoxNorm& b) noexcept {
  const double ix =
      std::min(a.cx + 0.5 * a.w, b.cx + 0.5 * b.w) - std::max(a.cx - 0.5 * a.w, b.cx - 0.5 * b.w);
  const double iy =
      std::min(a.cy + 0.5 * a.h, b.cy + 0.5 * b.h) - std::max(a.cy - 0.5 * a.h, b.cy - 0.5 * b.h);
  return ix > 0.0 && iy > 0.0 ? ix * iy : 0.0;
}

/// Intersection over union of two boxes; 0 when they do not overlap.
[[nodiscard]] inline double box_iou(const BBoxNorm& a, const BBoxNorm& b) noexcept {
  const double inter = box_intersection(a, b);
  return inter > 0.0 ? inter / (a.w * a.h + b.w * b.h - inter) : 0.0;
}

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
