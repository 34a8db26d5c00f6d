// read_ppm: decodes a binary PPM (P6, maxval 255) as cv::imencode(".ppm") writes it, for the
// logger's spool converter. The encoder threads use it rather than cv::imread: imread probes every
// decoder, GDAL's among them, whose internal mutexes ThreadSanitizer reports as a lock-order
// inversion when two threads decode at once.
#pragma once

#include <cstddef>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "racetick/log/detail/posix_files.hpp"

namespace racetick::detail {

/// Largest width, height or maxval the header parser accepts (a guard against garbage headers).
inline constexpr long ppm_max_header_number = 1000000;

/// The BGR image of a PPM held in memory; empty on any error (not P6, maxval other than 255, short data).
inline cv::Mat decode_ppm(const std::vector<char>& bytes) {
  std::size_t pos = 0;
  auto skip_space = [&] {
    while (pos < bytes.size()) {
      if (bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
      } else if (bytes[pos] == ' ' || bytes[pos] == '\n' || bytes[pos] == '\r' || bytes[pos] == '\t') {
        ++pos;
      } else {
        break;
      }
    }
  };
  auto number = [&]() -> long {
    skip_space();
    long v = 0;
    bool any = false;
    while (pos < bytes.size() && bytes[pos] >= '0' && bytes[pos] <= '9') {
      v = v * 10 + (bytes[pos++] - '0');
      any = true;
      if (v > ppm_max_header_number) return -1;
    }
    return any ? v : -1;
  };
  if (bytes.size() < 2 || bytes[0] != 'P' || bytes[1] != '6') return {};
  pos = 2;
  const long w = number(), h = number(), maxval = number();
  if (w <= 0 || h <= 0 || maxval != 255 || pos >= bytes.size()) return {};
  ++pos;  // the single whitespace after maxval
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3;
  if (bytes.size() - pos < need) return {};
  const cv::Mat rgb(static_cast<int>(h), static_cast<int>(w), CV_8UC3, const_cast<char*>(bytes.data() + pos));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

/// The BGR image of the PPM file at `path`; empty on any error.
inline cv::Mat read_ppm(const std::filesystem::path& path) {
  return decode_ppm(read_file_bytes(path));
}

}  // namespace racetick::detail
