// The race log of a simulated race: SimRaceLogger is RaceTick's Logger policy for racetick::sim. It
// hands each tick to an AsyncLogger (the same non-blocking hand-over a flight host uses) and adds the
// simulator's ground truth to the line ("truth": position, velocity, attitude, gate) plus the IMU
// samples the tick was given ("imu": since the last ticked frame, so a full-pipeline replay re-runs the
// fuser and the state estimator exactly).
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>

#include "racetick/core/assert.hpp"
#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/log/async_logger.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::harness {

/// meta.json for a simulated race: camera, gate, the RaceTick configuration (so replays rebuild the
/// same loop), and under "extra" the track (gates in world NED, for the plots) and the host's own
/// facts (`host_facts`, e.g. controller, seed).
inline RunMeta sim_run_meta(const sim::Simulator& sim, const RaceTickConfig& config,
                            const nlohmann::json& host_facts = nlohmann::json::object()) {
  RunMeta m;
  m.camera = sim.config().camera;
  m.gate = sim.config().gate;
  m.configuration = race_config_to_json(config);
  for (auto it = host_facts.begin(); it != host_facts.end(); ++it) m.configuration[it.key()] = it.value();
  m.host = "racetick::sim";
  nlohmann::json gates = nlohmann::json::array();
  for (const sim::GateSpec& g : sim.track().gates) {
    gates.push_back({{"id", g.id},
                     {"p_ned", {g.p_world_ned_m.x(), g.p_world_ned_m.y(), g.p_world_ned_m.z()}},
                     {"yaw_rad", g.yaw_rad},
                     {"pitch_rad", g.pitch_rad},
                     {"roll_rad", g.roll_rad}});
  }
  const Eigen::Vector3d& s = sim.track().start_p_world_ned_m;
  m.extra["track"] = {{"name", sim.track().name},
                      {"laps", sim.track().laps},
                      {"start_p_ned", {s.x(), s.y(), s.z()}},
                      {"gates", gates}};
  m.extra["sim"] = {{"seed", sim.config().seed},
                    {"imu_rate_hz", sim.config().imu_rate_hz},
                    {"hover_throttle", sim.hover_throttle()}};
  return m;
}

/// Room for one tick's truth extra: truth (~0.8 KiB) + 4-8 IMU samples (~0.3 KiB each).
inline constexpr std::size_t sim_truth_extra_bytes = 8192;

/// The AsyncLogger settings a simulated race uses: the defaults, with room for the truth extra.
inline AsyncLoggerConfig sim_logger_config(const std::filesystem::path& run_dir, RunMeta meta) {
  AsyncLoggerConfig c;
  c.run_dir = run_dir;
  c.meta = std::move(meta);
  c.max_frame_width_px = std::max(c.max_frame_width_px, c.meta.camera.intrinsics.width_px);
  c.max_frame_height_px = std::max(c.max_frame_height_px, c.meta.camera.intrinsics.height_px);
  c.extra_capacity_bytes = sim_truth_extra_bytes;
  return c;
}

/// RaceTick's Logger policy for simulated races. submit() runs inside the tick (timed as the log
/// stage): it formats the truth of the step being ticked (Simulator::last()) into a fixed buffer
/// (no allocation) and calls AsyncLogger::submit, which copies record and frame and returns.
class SimRaceLogger {
 public:
  /// `log_frames` false: lines only (the frame is not handed over; lines say "frame": null,
  /// "frame_error": "no_frame").
  /// A run directory the logger cannot open (not writable, full, already holding a log) does not
  /// stop the race: logging() is false, error() says why, and every submit() is rejected (counted
  /// by RaceTick::log_rejections()).
  SimRaceLogger(AsyncLoggerConfig config, const sim::Simulator* sim, bool log_frames = true)
      : sim_(sim), log_frames_(log_frames) {
    try {
      logger_.emplace(std::move(config));
    } catch (const std::exception& e) {
      error_ = e.what();
    }
  }

  bool submit(const TickRecord& record, const ImageView& frame) noexcept {
    if (!logger_) return false;
    const std::string_view extra = sim_ ? format_truth(sim_->last()) : std::string_view{};
    tick_imu_.reset();
    if (truncated_) ++extras_truncated_;
    return logger_->submit(record, log_frames_ ? frame : ImageView{}, extra);
  }

  /// The IMU samples the next tick is given (run_race sets them before every tick). After a dropped
  /// or repeated frame they include that frame's, which the simulator's step does not hold, and the
  /// line's "imu" must too, or a replay's estimator misses them. Valid until the next submit(); not
  /// set: the step's own samples.
  void set_tick_imu(std::span<const ImuSample> samples) noexcept { tick_imu_ = samples; }

  /// False when the run directory could not be opened (see error()).
  [[nodiscard]] bool logging() const noexcept { return logger_.has_value(); }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

  /// Between ticks, never inside one: waits while more than `frame_fill` of the frame buffers (or
  /// half the record queue) are waiting. A simulator owns time, so it may let the logger catch up
  /// instead of spooling or dropping; a flight host cannot (it relies on the overflow policy).
  /// Returns the seconds waited.
  double wait_for_backlog_below(double frame_fill = 0.2) const {
    if (!logger_) return 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      const AsyncLogger::Backlog b = logger_->backlog();
      if (static_cast<double>(b.frames_waiting) <= frame_fill * static_cast<double>(b.frame_buffers) &&
          2 * b.records_waiting <= b.record_capacity)
        break;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  /// The AsyncLogger; only while logging().
  AsyncLogger& logger() noexcept {
    RACETICK_ASSERT(logger_.has_value());
    return *logger_;
  }
  [[nodiscard]] const AsyncLogger& logger() const noexcept {
    RACETICK_ASSERT(logger_.has_value());
    return *logger_;
  }
  /// Ticks whose truth did not fit the format buffer (their line then has no truth: never expected).
  [[nodiscard]] std::uint64_t extras_truncated() const noexcept { return extras_truncated_; }

 private:
  // Appends printf-formatted text to buf_; marks the extra truncated when it does not fit.
  template <class... Args>
  void put(const char* fmt, Args... args) noexcept {
    if (truncated_) return;
    const std::size_t room = buf_.size() - len_;
    const int n = std::snprintf(buf_.data() + len_, room, fmt, args...);
    if (n < 0 || static_cast<std::size_t>(n) >= room) {
      truncated_ = true;
      return;
    }
    len_ += static_cast<std::size_t>(n);
  }
  void put_vec(const char* key, const Eigen::Vector3d& v) noexcept {
    put("\"%s\":[%.17g,%.17g,%.17g]", key, v.x(), v.y(), v.z());
  }
  void put_quat(const char* key, const Eigen::Quaterniond& q) noexcept {
    put("\"%s\":[%.17g,%.17g,%.17g,%.17g]", key, q.w(), q.x(), q.y(), q.z());
  }

  std::string_view format_truth(const sim::SimStep& s) noexcept {
    len_ = 0;
    truncated_ = false;
    put("{\"truth\":{");
    put_vec("p_ned", s.state.p_world_ned_m);
    put(",");
    put_vec("v_ned", s.state.v_world_ned_mps);
    put(",");
    put_quat("q_wb", s.state.q_wb);
    put(",");
    put_vec("omega", s.state.omega_frd_radps);
    put(",\"t\":%.17g,\"next_gate\":%d,\"gates_passed\":%d,\"collisions\":%d", s.t_s, s.next_gate_index,
        s.gates_passed, s.collisions);
    if (s.gate_passed_this_step) put(",\"gate_passed_id\":%d", s.passed_gate_id);
    if (s.collided_this_step) put(",\"collided\":true");
    // The gate to fly next, as the camera sees it (when it overlaps the image).
    const auto& gates = sim_->track().gates;
    const int next_id =
        gates.empty() ? -1 : gates[static_cast<std::size_t>(s.next_gate_index) % gates.size()].id;
    for (const sim::GateTruth& g : s.truth.gates) {
      if (g.gate_id != next_id) continue;
      put(",\"gate\":{\"id\":%d,", g.gate_id);
      put_vec("p_cam_m", g.p_cam_gate_m);
      put(",\"bbox\":[%.6g,%.6g,%.6g,%.6g],\"fully_visible\":%s,\"kp_px\":[", g.bbox.cx, g.bbox.cy, g.bbox.w,
          g.bbox.h, g.fully_visible ? "true" : "false");
      for (std::size_t k = 0; k < 4; ++k)
        put("%s%.6g,%.6g", k ? "," : "", g.inner_corners_px[k].x(), g.inner_corners_px[k].y());
      put("]}");
      break;
    }
    put("},\"imu\":[");
    const std::span<const ImuSample> imu =
        tick_imu_ ? *tick_imu_ : std::span<const ImuSample>(s.imu_since_last_frame);
    for (std::size_t i = 0; i < imu.size(); ++i) {
      const ImuSample& m = imu[i];
      put("%s{\"t\":%.17g,", i ? "," : "", m.t_s);
      put_vec("omega", m.omega_frd_radps);
      put(",");
      put_vec("accel", m.accel_frd_mps2);
      if (m.q_wb) {
        put(",");
        put_quat("q", *m.q_wb);
      }
      put("}");
    }
    put("]}");
    if (truncated_) return {};
    return {buf_.data(), len_};
  }

  std::optional<AsyncLogger> logger_;
  std::string error_;
  const sim::Simulator* sim_;
  bool log_frames_;
  std::array<char, sim_truth_extra_bytes> buf_{};
  std::size_t len_ = 0;
  bool truncated_ = false;
  std::uint64_t extras_truncated_ = 0;
  std::optional<std::span<const ImuSample>> tick_imu_;
};

static_assert(Logger<SimRaceLogger>);

}  // namespace racetick::harness
