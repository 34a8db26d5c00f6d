// KeypointModel: the four inner corners of one detected gate, TL TR BR BL, in pixels.
//   std::optional<GateCorners> locate(const ImageView& frame, const Detection& target) noexcept;
// nullopt when the corners cannot be found; a partial result flags the corners it did not see.
#pragma once

#include <concepts>
#include <optional>

#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"

namespace racetick {

template <class T>
concept KeypointModel = requires(T& model, const ImageView& frame, const Detection& target) {
  { model.locate(frame, target) }
  noexcept->std::same_as<std::optional<GateCorners>>;
};

}  // namespace racetick
