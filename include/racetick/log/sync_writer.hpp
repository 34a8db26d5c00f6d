// SyncLogWriter: the same run directory as AsyncLogger, written synchronously on the caller's
// thread (PNG encode, frame rename, then the line). For tools, tests and offline conversions, never
// for the race loop: one write() costs a PNG encode (milliseconds).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/log/tick_json.hpp"

namespace racetick {

class SyncLogWriter {
 public:
  /// Creates the run directory and writes meta.json (throws naming the path on failure). A directory
  /// that already holds a log is refused (throws naming the file) unless `existing` says overwrite.
  explicit SyncLogWriter(const std::filesystem::path& run_dir, const RunMeta& meta = {}, PngConfig png = {},
                         ExistingRun existing = ExistingRun::refuse)
      : run_dir_(run_dir), png_(png) {
    prepare_run_dir(run_dir_, existing, "racetick SyncLogWriter");
    create_run_dir(run_dir_);
    const nlohmann::json settings = {{"kind", "sync"},
                                     {"png_compression", png_.compression},
                                     {"png_strategy", png_strategy_name(png_.strategy)}};
    if (!write_file_atomic(run_dir_, meta_file_name, meta_to_json(meta, settings).dump(2) + "\n", true)) {
      throw std::runtime_error("racetick SyncLogWriter: cannot write " +
                               (run_dir_ / meta_file_name).string());
    }
    lines_.open(run_dir_ / ticks_file_name);
    default_width_px_ = meta.camera.intrinsics.width_px;
    default_height_px_ = meta.camera.intrinsics.height_px;
  }

  /// Writes the frame (if any) and then the line that references it. A frame that cannot be written
  /// is recorded ("frame": null + a dropout record). Returns false when the line itself failed.
  bool write(const TickRecord& rec, const ImageView& frame, std::string_view extra_json = {}) {
    std::string path;
    const char* error = "no_frame";
    if (!frame.empty()) {
      error = "encode_failed";
      try {
        const cv::Mat img = bgr_mat(frame.data, frame.width_px, frame.height_px, frame.stride_bytes);
        bytes_.clear();
        if (cv::imencode(".png", img, bytes_, png_.params())) {
          const std::string rel = frame_rel_path(rec.frame_id, rec.sequence, ".png");
          if (write_file_atomic(run_dir_ / frames_dir_name, frame_stem(rec.frame_id, rec.sequence) + ".png",
                                bytes_.data(), bytes_.size())) {
            path = rel;
            ++frames_written_;
          } else {
            error = "write_failed";
          }
        }
      } catch (const cv::Exception&) {
      }
    }
    TickLineContext ctx;
    ctx.image_width_px = frame.empty() ? default_width_px_ : frame.width_px;
    ctx.image_height_px = frame.empty() ? default_height_px_ : frame.height_px;
    ctx.frame_path = path;
    ctx.frame_error = path.empty() ? error : "";
    ctx.t_capture_s = frame.empty() ? std::numeric_limits<double>::quiet_NaN() : frame.t_capture_s;
    ctx.extra_json = extra_json;
    const bool ok = lines_.append(tick_to_line(rec, ctx));
    if (ok) ++lines_written_;
    if (!frame.empty() && path.empty()) {
      ++frames_dropped_;
      lines_.append(dropout_to_line(
          Dropout{"frame", error, 1, rec.sequence, rec.sequence, rec.frame_id, rec.frame_id}));
    }
    return ok;
  }

  /// Writes a dropout record for ticks the caller could not log.
  bool write_dropout(const Dropout& d) { return lines_.append(dropout_to_line(d)); }

  /// The Logger concept (blocking: tools and tests only).
  bool submit(const TickRecord& rec, const ImageView& frame) noexcept {
    try {
      return write(rec, frame);
    } catch (...) {
      return false;
    }
  }

  void sync() { lines_.sync(); }

  [[nodiscard]] std::uint64_t lines_written() const noexcept { return lines_written_; }
  [[nodiscard]] std::uint64_t frames_written() const noexcept { return frames_written_; }
  [[nodiscard]] std::uint64_t frames_dropped() const noexcept { return frames_dropped_; }
  [[nodiscard]] const std::filesystem::path& run_dir() const noexcept { return run_dir_; }

 private:
  std::filesystem::path run_dir_;
  PngConfig png_;
  LineFile lines_;
  std::vector<uchar> bytes_;
  int default_width_px_ = 640;
  int default_height_px_ = 360;
  std::uint64_t lines_written_ = 0;
  std::uint64_t frames_written_ = 0;
  std::uint64_t frames_dropped_ = 0;
};

}  // namespace racetick
