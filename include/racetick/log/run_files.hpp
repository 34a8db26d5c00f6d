// run_files: the files of a run directory and how they are written so a crash never tears them:
// ticks.jsonl lines go out with one write(2) each on an O_APPEND descriptor, frames and meta.json are
// written under a temporary name and rename(2)d into place. Also PNG/PPM encoding and meta.json.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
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
#include "racetick/runtime/race_tick.hpp"
#include "racetick/version.hpp"

namespace racetick {

inline constexpr const char* ticks_file_name = "ticks.jsonl";
inline constexpr const char* meta_file_name = "meta.json";
inline constexpr const char* summary_file_name = "summary.json";
inline constexpr const char* frames_dir_name = "frames";

/// PNG settings. Measured on noisy 640x360 frames (docs/logging.md, bench_log --png-study): giving
/// OpenCV a compression level switches libpng to adaptive row filtering (five filters tried per row),
/// which doubles the encode cost; leaving the level out keeps OpenCV's speed path (zlib level 1, the
/// SUB row filter) and the strategy can still be chosen. Huffman-only on that path is the fastest
/// lossless setting measured, at a size within a few percent of the best.
struct PngSettings {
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
  char buf[40];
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

/// ticks.jsonl: append-only, one write(2) per line. Kernel appends with O_APPEND are atomic with
/// respect to the file offset, and a line is only ever handed over whole, so a kill -9 can leave at
/// most a short last line (when the kernel itself was interrupted mid-copy: disk full, signal).
class LineFile {
 public:
  LineFile() = default;
  explicit LineFile(const std::filesystem::path& path) { open(path); }
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;
  LineFile(LineFile&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  LineFile& operator=(LineFile&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = o.fd_;
      o.fd_ = -1;
    }
    return *this;
  }
  ~LineFile() { close(); }

  void open(const std::filesystem::path& path) {
    close();
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) {
      throw std::runtime_error("racetick log: cannot open " + path.string() +
                               " for appending: " + std::strerror(errno));
    }
  }
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  /// Writes the whole line (it must end with '\n'). One write(2) in the normal case; a short write
  /// (disk full, signal) is continued so the line is not left torn when space comes back.
  bool append(std::string_view line) noexcept {
    if (fd_ < 0) return false;
    const char* p = line.data();
    std::size_t left = line.size();
    while (left > 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        return false;
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    return true;
  }
  bool sync() noexcept { return fd_ >= 0 && ::fdatasync(fd_) == 0; }
  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

/// Writes `bytes` to dir/name through dir/.name.tmp and rename(2): readers (and a crash) see either
/// no file or the whole file. Returns false on any error (the temporary is removed).
inline bool write_file_atomic(const std::filesystem::path& dir, const std::string& name, const void* bytes,
                              std::size_t size, bool fsync_file = false) noexcept {
  const std::string final_path = (dir / name).string();
  const std::string tmp_path = (dir / ("." + name + ".tmp")).string();
  const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  const char* p = static_cast<const char*>(bytes);
  std::size_t left = size;
  bool ok = true;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      ok = false;
      break;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (ok && fsync_file) ok = ::fdatasync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (ok) ok = ::rename(tmp_path.c_str(), final_path.c_str()) == 0;
  if (!ok) ::unlink(tmp_path.c_str());
  return ok;
}
inline bool write_file_atomic(const std::filesystem::path& dir, const std::string& name,
                              std::string_view text, bool fsync_file = false) noexcept {
  return write_file_atomic(dir, name, text.data(), text.size(), fsync_file);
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
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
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

inline nlohmann::json camera_to_json(const Camera& c) {
  nlohmann::json j;
  const auto& in = c.intrinsics;
  j["width_px"] = in.width_px;
  j["height_px"] = in.height_px;
  j["fx_px"] = in.fx_px;
  j["fy_px"] = in.fy_px;
  j["cx_px"] = in.cx_px;
  j["cy_px"] = in.cy_px;
  j["distortion"] = in.distortion;
  j["rate_hz"] = c.rate_hz;
  nlohmann::json T = nlohmann::json::array();
  const Eigen::Matrix4d M = c.T_body_cam.matrix();
  for (int r = 0; r < 4; ++r) {
    T.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
  }
  j["T_body_cam"] = T;  // row-major 4x4, p_body = T_body_cam * p_cam
  return j;
}

/// Reads the camera back from meta.json (throws naming the field when it is malformed).
inline Camera camera_from_json(const nlohmann::json& j, const std::string& file = "meta.json") {
  Camera c;
  try {
    auto& in = c.intrinsics;
    in.width_px = j.at("width_px").get<int>();
    in.height_px = j.at("height_px").get<int>();
    in.fx_px = j.at("fx_px").get<double>();
    in.fy_px = j.at("fy_px").get<double>();
    in.cx_px = j.at("cx_px").get<double>();
    in.cy_px = j.at("cy_px").get<double>();
    if (j.contains("distortion")) in.distortion = j["distortion"].get<std::array<double, 5>>();
    if (j.contains("rate_hz")) c.rate_hz = j["rate_hz"].get<double>();
    if (j.contains("T_body_cam")) {
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        for (int col = 0; col < 4; ++col)
          M(r, col) =
              j["T_body_cam"].at(static_cast<std::size_t>(r)).at(static_cast<std::size_t>(col)).get<double>();
      }
      c.T_body_cam.matrix() = M;
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file +
                             ": field 'camera': expected width_px, height_px, fx_px, fy_px, cx_px, cy_px "
                             "numbers (and optional distortion[5], T_body_cam 4x4): " +
                             e.what());
  }
  return c;
}

inline nlohmann::json gate_to_json(const GateModel& g) {
  return {{"inner_size_m", g.inner_size_m}, {"outer_size_m", g.outer_size_m}, {"depth_m", g.depth_m}};
}

/// The race configuration as meta.json records it.
/// A TrackMap in the track-file schema (docs/simulator.md), so TrackMap::from_json reads it back.
inline nlohmann::json track_map_to_json(const TrackMap& t) {
  constexpr double deg = 180.0 / 3.14159265358979323846;
  auto v3 = [](const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json gates = nlohmann::json::array();
  for (const TrackGate& g : t.gates) {
    gates.push_back({{"id", g.id},
                     {"position_ned_m", v3(g.p_world_ned_m)},
                     {"yaw_deg", g.yaw_rad * deg},
                     {"pitch_deg", g.pitch_rad * deg},
                     {"roll_deg", g.roll_rad * deg}});
  }
  return {{"name", t.name},
          {"laps", t.laps},
          {"start", {{"position_ned_m", v3(t.start_p_world_ned_m)}, {"yaw_deg", t.start_yaw_rad * deg}}},
          {"gates", gates}};
}

inline nlohmann::json race_config_to_json(const RaceTickConfig& c) {
  nlohmann::json j;
  const RaceStateConfig& s = c.state;
  j["state"] = {{"gate_count", s.gate_count},
                {"transit_distance_m", s.transit_distance_m},
                {"closing_per_frame_m", s.closing_per_frame_m},
                {"commit_frames", s.commit_frames},
                {"pass_margin_m", s.pass_margin_m},
                {"transit_timeout_frames", s.transit_timeout_frames},
                {"seek_after_missed_frames", s.seek_after_missed_frames},
                {"reacquire_frames", s.reacquire_frames},
                {"crash_accel_mps2", s.crash_accel_mps2},
                {"crash_tilt_rad", s.crash_tilt_rad},
                {"min_altitude_m", s.min_altitude_m},
                {"max_altitude_m", s.max_altitude_m},
                {"airborne_altitude_m", s.airborne_altitude_m},
                {"level_tilt_rad", s.level_tilt_rad},
                {"level_rate_radps", s.level_rate_radps},
                {"recover_min_frames", s.recover_min_frames}};
  const StateBehaviourConfig& b = c.behaviours;
  j["behaviours"] = {{"hover_throttle", b.hover_throttle},
                     {"seek_pitch", b.seek_pitch},
                     {"seek_yaw", b.seek_yaw},
                     {"done_descent_throttle_drop", b.done_descent_throttle_drop},
                     {"done_landed_altitude_m", b.done_landed_altitude_m},
                     {"done_descent_max_s", b.done_descent_max_s},
                     {"altitude_hold_gain", b.altitude_hold_gain}};
  const CommandLimits& l = c.limits;
  j["limits"] = {{"max_tilt_rad", l.max_tilt_rad},
                 {"max_yaw_rate_radps", l.max_yaw_rate_radps},
                 {"max_roll_rate_radps", l.max_roll_rate_radps},
                 {"max_pitch_rate_radps", l.max_pitch_rate_radps},
                 {"max_body_yaw_rate_radps", l.max_body_yaw_rate_radps},
                 {"throttle_min", l.throttle_min},
                 {"throttle_max", l.throttle_max},
                 {"hover_throttle", l.hover_throttle},
                 {"throttle_slew_per_s", l.throttle_slew_per_s},
                 {"attitude_slew_per_s", l.attitude_slew_per_s},
                 {"nominal_dt_s", l.nominal_dt_s},
                 {"max_dt_s", l.max_dt_s}};
  j["map_prior"] = {{"position_sigma_m", c.map_prior.position_sigma_m},
                    {"heading_sigma_rad", c.map_prior.heading_sigma_rad},
                    {"seed_first_gate", c.map_prior.seed_first_gate}};
  j["telemetry_velocity_sigma_mps"] = c.telemetry_velocity_sigma_mps;
  if (c.track_map) j["track_map"] = track_map_to_json(*c.track_map);
  return j;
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

/// Reads a binary PPM (P6, maxval 255) as written by cv::imencode(".ppm") into a BGR image; empty
/// on any error. The encoder threads use this rather than cv::imread: imread probes every decoder,
/// GDAL's among them, whose internal mutexes ThreadSanitizer reports as a lock-order inversion when
/// two threads decode at once.
inline cv::Mat read_ppm(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  std::vector<char> bytes;
  char chunk[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.insert(bytes.end(), chunk, chunk + n);
  }
  ::close(fd);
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
      if (v > 1000000) return -1;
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
  const cv::Mat rgb(static_cast<int>(h), static_cast<int>(w), CV_8UC3, bytes.data() + pos);
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

/// Wraps a tightly packed BGR buffer (no copy).
inline cv::Mat bgr_mat(const std::uint8_t* data, int width_px, int height_px, std::size_t stride_bytes) {
  return cv::Mat(height_px, width_px, CV_8UC3, const_cast<std::uint8_t*>(data), stride_bytes);
}

}  // namespace racetick
