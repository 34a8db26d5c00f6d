// FrameLease: one of AsyncLogger's preallocated frame buffers lent to the host, so it captures or
// renders the next frame straight into the logger's memory and submit() hands it over without a copy.
#pragma once

#include <cstddef>
#include <cstdint>

#include "racetick/core/image_view.hpp"

namespace racetick {

/// Packed BGR rows; empty (valid() false) when the logger had no free buffer.
struct FrameLease {
  std::uint8_t* data = nullptr;
  int max_width_px = 0;
  int max_height_px = 0;
  int buffer = -1;  ///< index of the buffer in the logger's arena
  [[nodiscard]] bool valid() const noexcept { return data != nullptr; }
  /// The frame in the lease, packed rows (stride = 3 * width_px), width/height up to the maximum.
  [[nodiscard]] ImageView view(int width_px, int height_px, std::int64_t frame_id,
                               double t_capture_s) const noexcept {
    return ImageView{data,      width_px,
                     height_px, static_cast<std::size_t>(width_px) * ImageView::channels,
                     frame_id,  t_capture_s};
  }
};

}  // namespace racetick
