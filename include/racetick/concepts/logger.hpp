// Logger (optional): takes one tick's record and frame without blocking the tick.
//   bool submit(const TickRecord&, const ImageView& frame) noexcept;  // false: not accepted
// The logger copies what it keeps; the views are only valid during the call.
#pragma once

#include <concepts>

#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"

namespace racetick {

template <class T>
concept Logger = requires(T& logger, const TickRecord& record, const ImageView& frame) {
  { logger.submit(record, frame) }
  noexcept->std::same_as<bool>;
};

/// No logging.
struct NullLogger {
  bool submit(const TickRecord&, const ImageView&) noexcept { return true; }
};

}  // namespace racetick
