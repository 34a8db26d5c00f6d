// ImageView: a non-owning view of one camera frame (8-bit BGR, row stride in bytes) plus its
// capture time. The core stays free of OpenCV; OpenCV policies wrap it in a cv::Mat without copying.
#pragma once

#include <cstddef>
#include <cstdint>

namespace racetick {

struct ImageView {
  const std::uint8_t* data = nullptr;  ///< first byte of row 0, BGR interleaved
  int width_px = 0;
  int height_px = 0;
  std::size_t stride_bytes = 0;  ///< bytes from one row to the next (>= 3 * width_px)
  std::int64_t frame_id = -1;    ///< host's frame counter; names the frame's PNG in the log
  double t_capture_s = 0.0;      ///< capture time on the telemetry clock (s, monotonic)

  static constexpr int channels = 3;

  [[nodiscard]] bool empty() const noexcept {
    return data == nullptr || width_px <= 0 || height_px <= 0 ||
           stride_bytes < static_cast<std::size_t>(width_px) * channels;
  }
  [[nodiscard]] const std::uint8_t* row(int y) const noexcept {
    return data + static_cast<std::size_t>(y) * stride_bytes;
  }
};

}  // namespace racetick
