// FrameSpool: the frames written as raw PPM under backlog, waiting to be converted to PNG when an
// encoder is idle (and at shutdown). Shared by the encoder threads under a mutex.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "racetick/log/detail/posix_files.hpp"
#include "racetick/log/detail/ppm_reader.hpp"
#include "racetick/log/run_files.hpp"

namespace racetick::detail {

class FrameSpool {
 public:
  enum class Step : std::uint8_t {
    empty,      ///< nothing was waiting
    converted,  ///< one frame is PNG now, its PPM removed
    kept,       ///< one frame could not be converted: its PPM stays (lossless; the reader resolves it)
  };

  /// A frame written as frames_dir/<stem>.ppm.
  void push(std::string stem) {
    std::lock_guard<std::mutex> lock(mutex_);
    stems_.push_back(std::move(stem));
  }

  /// Converts the oldest waiting frame (tmp + rename, then the PPM goes).
  Step convert_one(const std::filesystem::path& frames_dir, const PngConfig& png) {
    std::string stem;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stems_.empty()) return Step::empty;
      stem = std::move(stems_.front());
      stems_.pop_front();
    }
    try {
      const std::filesystem::path ppm = frames_dir / (stem + ".ppm");
      const cv::Mat img = read_ppm(ppm);  // not cv::imread: see ppm_reader.hpp
      thread_local std::vector<uchar> bytes;
      bytes.clear();
      if (!img.empty() && cv::imencode(".png", img, bytes, png.params()) &&
          write_file_atomic(frames_dir, stem + ".png", bytes.data(), bytes.size())) {
        remove_file(ppm);
        return Step::converted;
      }
    } catch (...) {
    }
    return Step::kept;
  }

 private:
  std::mutex mutex_;
  std::deque<std::string> stems_;
};

}  // namespace racetick::detail
