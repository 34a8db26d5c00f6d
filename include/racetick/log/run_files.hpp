// run_files: the files of a run directory and how they are written so a crash never tears them:
// ticks.jsonl lines go out with one write(2) each on an O_APPEND descriptor (LineFile), frames and
// meta.json are written under a temporary name and rename(2)d into place (write_file_atomic; both in
// log/detail/posix_files.hpp). Also frame names, PNG settings and meta.json.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"
#include "racetick/log/detail/posix_files.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/version.hpp"

namespace racetick {

inline constexpr const char* ticks_file_name = "ticks.jsonl";
inline constexpr const char* meta_file_name = "meta.json";
inline constexpr const char* summary_file_name = "summary.json";
inline constexpr const char* frames_dir_name = "frames";

/// PNG settings. The default leaves the compression level out, which keeps OpenCV's speed path (zlib
/// level 1, the SUB row filter; any level switches libpng to adaptive row filtering), with the
/// Huffman-only strategy: on noisy camera frames LZ77 matching finds little (docs/logging.md).
struct PngConfig {
  int compression = -1;  ///< cv::IMWRITE_PNG_COMPRESSION 0..9; < 0: not passed (OpenCV's speed path)
  int strategy = cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY;  ///< cv::IMWRITE_PNG_STRATEGY_*

  [[nodiscard]] std::vector<int> params() const {
    if (compression < 0) return {cv::IMWRITE_PNG_STRATEGY, strategy};
    return {cv::IMWRITE_PNG_COMPRESSION, compression, cv::IMWRITE_PNG_STRATEGY, strategy};
  }
};

inline const char* png_strategy_name(int strategy) {
  switch (strategy) {
    case cv::IMWRITE_PNG_STRATEGY_DEFAULT: return "default";
    case cv::IMWRITE_PNG_STRATEGY_FILTERED: return "filtered";
    case cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY: return "huffman_only";
    case cv::IMWRITE_PNG_STRATEGY_RLE: return "rle";
    case cv::IMWRITE_PNG_STRATEGY_FIXED: return "fixed";
    default: return "unknown";
  }
}

/// "000014" for frame 14: six digits at least, more when needed; a frame without an id (< 0) is
/// named by its sequence number instead, "seq000003".
inline std::string frame_stem(std::int64_t frame_id, std::uint64_t seq) {
  constexpr std::size_t max_stem_chars = 40;  // "seq" + 20 digits of a 64-bit number, with room
  char buf[max_stem_chars];
  if (frame_id >= 0) {
    std::snprintf(buf, sizeof buf, "%06lld", static_cast<long long>(frame_id));
  } else {
    std::snprintf(buf, sizeof buf, "seq%06llu", static_cast<unsigned long long>(seq));
  }
  return buf;
}
/// "frames/000014.png": the frame's path relative to the run directory.
inline std::string frame_rel_path(std::int64_t frame_id, std::uint64_t seq, std::string_view ext = ".png") {
  std::string s = std::string(frames_dir_name) + "/" + frame_stem(frame_id, seq);
  s += ext;
  return s;
}

/// What a run directory that already holds a log gets (AsyncLoggerConfig::existing_run).
enum class ExistingRun : std::uint8_t {
  refuse,     ///< throw, naming the file found: lines of two runs must never mix in one ticks.jsonl
  overwrite,  ///< remove the previous run's ticks.jsonl, meta.json, summary.json and frames/ first
};

/// The first file of a previous run's log in `run_dir` (ticks.jsonl, meta.json, summary.json, or a
/// file under frames/), or an empty path when there is none.
inline std::filesystem::path previous_run_file(const std::filesystem::path& run_dir) {
  std::error_code ec;
  for (const char* name : {ticks_file_name, meta_file_name, summary_file_name}) {
    if (std::filesystem::exists(run_dir / name, ec)) return run_dir / name;
  }
  const std::filesystem::path frames = run_dir / frames_dir_name;
  if (std::filesystem::is_directory(frames, ec)) {
    for (const auto& e : std::filesystem::directory_iterator(frames, ec)) return e.path();
  }
  return {};
}

/// Makes sure `run_dir` holds no previous run's log: refuses (throws std::runtime_error naming the
/// file and the ways out) or removes that run's files, as `existing` says. Other files (a host's
/// own, e.g. race_sim's budget.json) are left alone. `who` prefixes the message.
inline void prepare_run_dir(const std::filesystem::path& run_dir, ExistingRun existing, const char* who) {
  const std::filesystem::path found = previous_run_file(run_dir);
  if (found.empty()) return;
  if (existing == ExistingRun::refuse) {
    throw std::runtime_error(std::string(who) + ": " + run_dir.string() +
                             " already holds a previous run's log (" + found.string() +
                             " exists); lines of two runs would mix. Log into a new directory, remove that "
                             "run's files, or set existing_run = ExistingRun::overwrite to replace them");
  }
  std::error_code ec;
  for (const char* name : {ticks_file_name, meta_file_name, summary_file_name}) {
    std::filesystem::remove(run_dir / name, ec);
    if (ec) {
      throw std::runtime_error(std::string(who) + ": cannot remove the previous run's " +
                               (run_dir / name).string() + ": " + ec.message());
    }
  }
  std::filesystem::remove_all(run_dir / frames_dir_name, ec);
  if (ec) {
    throw std::runtime_error(std::string(who) + ": cannot remove the previous run's " +
                             (run_dir / frames_dir_name).string() + ": " + ec.message());
  }
}

/// Creates the run directory and its frames/ subdirectory (throws with the path on failure).
inline void create_run_dir(const std::filesystem::path& run_dir) {
  std::error_code ec;
  std::filesystem::create_directories(run_dir / frames_dir_name, ec);
  if (ec) {
    throw std::runtime_error("racetick log: cannot create run directory " + run_dir.string() + ": " +
                             ec.message());
  }
}

/// UTC wall-clock time, ISO 8601 with milliseconds ("2026-12-13T14:05:09.123Z").
inline std::string utc_now_iso8601() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t secs = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&secs, &tm);
  constexpr std::size_t seconds_chars = 40;               // "2026-12-13T14:05:09" and its NUL, with room
  constexpr std::size_t stamp_chars = seconds_chars + 8;  // + ".123Z"
  char buf[seconds_chars];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[stamp_chars];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
  return out;
}

/// The parts of meta.json a host provides.
struct RunMeta {
  Camera camera = Camera::ai_grand_prix();
  GateModel gate;
  nlohmann::json configuration = nlohmann::json::object();  ///< e.g. race_config_to_json(...)
  std::string host;                                         ///< who wrote the run ("race_sim", ...)
  nlohmann::json extra = nlohmann::json::object();          ///< any further host facts
};

/// meta.json's "camera" and "gate", through their field tables (core/camera.hpp, core/gate.hpp).
inline nlohmann::json camera_to_json(const Camera& c) {
  return config_to_json(c);
}
/// Reads the camera back from meta.json (throws naming the file and the field when it is malformed).
inline Camera camera_from_json(const nlohmann::json& j, const json_fields::Source& src = meta_file_name,
                               std::string prefix = "camera") {
  Camera c;
  config_from_json(j, src, std::move(prefix), c, /*strict=*/false);
  return c;
}
inline nlohmann::json gate_to_json(const GateModel& g) {
  return config_to_json(g);
}

/// The race configuration as meta.json records it ("configuration"), through RaceTickConfig's
/// field table (runtime/race_tick.hpp); race_config_from_meta reads it back.
inline nlohmann::json race_config_to_json(const RaceTickConfig& c) {
  return config_to_json(c);
}

/// The race configuration recorded in meta.json: camera and gate from their sections, the rest
/// from "configuration" (keys a host added there are skipped); absent fields keep their defaults.
/// Throws naming the field when one has the wrong type.
inline RaceTickConfig race_config_from_meta(const nlohmann::json& meta,
                                            const json_fields::Source& src = meta_file_name) {
  RaceTickConfig c;
  if (meta.contains("camera")) c.camera = camera_from_json(meta["camera"], src);
  if (meta.contains("gate")) config_from_json(meta["gate"], src, "gate", c.gate, /*strict=*/false);
  if (meta.contains("configuration") && meta["configuration"].is_object())
    config_from_json(meta["configuration"], src, "configuration", c, /*strict=*/false);
  return c;
}

/// meta.json: camera, mount, gate model, configuration, library version, start time, logger settings.
inline nlohmann::json meta_to_json(const RunMeta& m, const nlohmann::json& logger_settings) {
  nlohmann::json j;
  j["format"] = "racetick-run";
  j["format_version"] = 1;
  j["library_version"] = version_string;
  j["start_time_utc"] = utc_now_iso8601();
  j["host"] = m.host;
  j["camera"] = camera_to_json(m.camera);
  j["gate"] = gate_to_json(m.gate);
  j["configuration"] = m.configuration;
  j["logger"] = logger_settings;
  if (!m.extra.empty()) j["extra"] = m.extra;
  return j;
}

/// Wraps a tightly packed BGR buffer (no copy).
inline cv::Mat bgr_mat(const std::uint8_t* data, int width_px, int height_px, std::size_t stride_bytes) {
  return cv::Mat(height_px, width_px, CV_8UC3, const_cast<std::uint8_t*>(data), stride_bytes);
}

}  // namespace racetick
