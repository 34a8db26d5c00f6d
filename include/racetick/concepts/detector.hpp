// Detector: finds gate candidates in one frame.
//   Detections detect(const ImageView& frame) noexcept;
// Boxes are normalised YOLO style; several gates per frame; an empty list when nothing is found.
#pragma once

#include <concepts>

#include "racetick/core/detection.hpp"
#include "racetick/core/image_view.hpp"

namespace racetick {

template <class T>
concept Detector = requires(T& detector, const ImageView& frame) {
  { detector.detect(frame) }
  noexcept->std::same_as<Detections>;
};

}  // namespace racetick
