// The encoder threads' file work: one frame to frames/<stem>.png, or to raw .ppm when the spool is
// in use (lossless, far cheaper to encode than PNG), through a temporary name and rename(2).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/log/detail/posix_files.hpp"
#include "racetick/log/run_files.hpp"

namespace racetick::detail {

/// What became of a record's frame.
enum class FrameResult : std::uint8_t { none, png, ppm, failed };

struct EncodedFrame {
  FrameResult result = FrameResult::failed;
  const char* error = "encode_failed";  ///< a static string: the line's frame_error when failed
};

/// Encodes a packed BGR frame and writes it as frames_dir/<stem>.png (raw: <stem>.ppm). Never throws.
inline EncodedFrame write_frame_file(const std::filesystem::path& frames_dir, const std::string& stem,
                                     const std::uint8_t* bgr, int width_px, int height_px, bool raw,
                                     const PngConfig& png) noexcept {
  EncodedFrame out;
  try {
    const cv::Mat img =
        bgr_mat(bgr, width_px, height_px, static_cast<std::size_t>(width_px) * ImageView::channels);
    thread_local std::vector<uchar> bytes;  // keeps its capacity across frames
    bytes.clear();
    const bool ok = raw ? cv::imencode(".ppm", img, bytes) : cv::imencode(".png", img, bytes, png.params());
    if (ok) {
      if (write_file_atomic(frames_dir, stem + (raw ? ".ppm" : ".png"), bytes.data(), bytes.size())) {
        out.result = raw ? FrameResult::ppm : FrameResult::png;
      } else {
        out.error = "write_failed";
      }
    }
  } catch (...) {
  }
  return out;
}

/// One PNG and one PPM encode of a tiny image on the calling thread: OpenCV's codec registry (and
/// the GDAL plugin it initialises) is set up lazily by the first imencode; doing it before any
/// worker exists keeps that one-time work (and its locks) out of the encoder threads.
inline void warm_up_codecs(const PngConfig& png) {
  constexpr int probe_px = 8;
  const cv::Mat probe(probe_px, probe_px, CV_8UC3, cv::Scalar(1, 2, 3));
  std::vector<uchar> bytes;
  cv::imencode(".png", probe, bytes, png.params());
  cv::imencode(".ppm", probe, bytes);
}

}  // namespace racetick::detail
