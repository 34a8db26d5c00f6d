// replay: re-runs a RaceTick over a recorded run (logged frames + telemetry, in log order) and diffs
// its commands and states against the log, so a recorded run becomes a regression test.
//   auto result = racetick::replay(run_dir, my_race_tick);   // any RaceTick<...> composition
// Also the "logged" policies: stand-ins that feed a RaceTick the perception, fused estimate and raw
// controller output the log recorded, so the decision layer (target hand-off, state machine, fixed
// behaviours, command guard) can be replayed on any log, whatever policies produced it.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "racetick/core/image_view_mat.hpp"
#include "racetick/io/json_fields.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/tick_json.hpp"
#include "racetick/runtime/race_tick.hpp"

namespace racetick {

struct ReplayLine {
  std::size_t line = 0;  ///< line in ticks.jsonl
  std::uint64_t seq = 0;
  std::int64_t frame_id = -1;
  Command logged;
  Command replayed;
  RaceState logged_state = RaceState::idle;
  RaceState replayed_state = RaceState::idle;
  bool frame_missing = false;  ///< the line had no frame (replayed with an empty image)
  [[nodiscard]] double max_abs_diff() const noexcept {
    return std::max({std::abs(logged.throttle - replayed.throttle), std::abs(logged.roll - replayed.roll),
                     std::abs(logged.pitch - replayed.pitch), std::abs(logged.yaw - replayed.yaw)});
  }
};

struct ReplayResult {
  std::vector<ReplayLine> lines;
  std::size_t frames_missing = 0;
  std::size_t state_mismatches = 0;
  std::size_t commands_differing = 0;  ///< lines whose max |diff| > tolerance
  double max_abs_diff = 0.0;
  double tolerance = 0.0;
  std::optional<std::size_t> first_divergence;  ///< index into lines

  [[nodiscard]] bool identical() const noexcept { return state_mismatches == 0 && commands_differing == 0; }

  [[nodiscard]] std::string summary() const {
    std::ostringstream o;
    o << "replayed " << lines.size() << " ticks: " << commands_differing << " commands differ (tolerance "
      << tolerance << "), max |diff| " << max_abs_diff << ", " << state_mismatches << " state mismatches, "
      << frames_missing << " ticks without a frame";
    if (first_divergence) {
      const ReplayLine& l = lines[*first_divergence];
      o << "; first divergence at ticks.jsonl:" << l.line << " (seq " << l.seq << "): logged "
        << to_string(l.logged_state) << " {" << l.logged.throttle << ", " << l.logged.roll << ", "
        << l.logged.pitch << ", " << l.logged.yaw << "}, replayed " << to_string(l.replayed_state) << " {"
        << l.replayed.throttle << ", " << l.replayed.roll << ", " << l.replayed.pitch << ", "
        << l.replayed.yaw << "}";
    }
    return o.str();
  }
};

struct ReplayOptions {
  double tolerance = 1e-9;    ///< command components closer than this count as equal
  std::size_t max_ticks = 0;  ///< 0: the whole log
  /// false: do not read the PNGs; each tick gets a 1x1 placeholder image instead (for policies
  /// that do not look at pixels, such as the logged policies below).
  bool load_frames = true;
  /// Called before each tick with the line and the record rebuilt from it (the logged policies
  /// below are pointed at it here).
  std::function<void(const TickLine&, const TickRecord&)> before_tick;
};

/// IMU samples a host logged with a tick (optional extension "imu": [{t, omega, accel, q?}, ...]).
/// Throws naming the field ("ticks.jsonl: field 'imu[2].omega': ...") when a sample is malformed.
inline std::vector<ImuSample> imu_from_json(const nlohmann::json& line,
                                            const json_fields::Source& src = ticks_file_name) {
  namespace jf = json_fields;
  std::vector<ImuSample> out;
  if (!line.contains("imu") || !line["imu"].is_array()) return out;
  const auto& samples = line["imu"];
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::string f = jf::index("imu", i);
    const auto& s = jf::object(samples[i], src, f);
    ImuSample m;
    m.t_s = jf::number(jf::member(s, src, f, "t"), src, f + ".t");
    m.omega_frd_radps = jf::vec3(jf::member(s, src, f, "omega"), src, f + ".omega");
    m.accel_frd_mps2 = jf::vec3(jf::member(s, src, f, "accel"), src, f + ".accel");
    if (s.contains("q")) m.q_wb = jf::quaternion(s["q"], src, f + ".q");
    out.push_back(m);
  }
  return out;
}

/// Replays a read log. The RaceTick should be freshly constructed with the run's configuration.
template <class RaceTickT>
ReplayResult replay(const RunLog& log, RaceTickT& tick, const ReplayOptions& options = {}) {
  ReplayResult result;
  result.tolerance = options.tolerance;
  int width = 640, height = 360;
  if (log.meta.is_object() && log.meta.contains("camera")) {
    const CameraIntrinsics in = camera_from_json(log.meta["camera"]).intrinsics;
    width = in.width_px;
    height = in.height_px;
  }
  for (const TickLine& line : log.ticks) {
    if (options.max_ticks > 0 && result.lines.size() >= options.max_ticks) break;
    const TickRecord logged = tick_from_json(line.json, width, height);
    cv::Mat image;
    if (!options.load_frames) {
      image = cv::Mat(1, 1, CV_8UC3, cv::Scalar(0, 0, 0));
    } else if (!line.frame.empty()) {
      image = cv::imread(log.frame_path(line).string(), cv::IMREAD_COLOR);
    }
    TickInput in;
    in.telemetry = telemetry_from_json(line.json);
    const std::vector<ImuSample> imu = imu_from_json(line.json);
    in.imu_since_last_frame = imu;
    if (!image.empty()) {
      in.frame = view_of(image, line.frame_id, line.json.value("t_capture", line.t_s));
    } else {
      in.frame.frame_id = line.frame_id;
    }
    if (options.before_tick) options.before_tick(line, logged);
    const TickRecord out = tick.tick(in);

    ReplayLine r;
    r.line = line.line;
    r.seq = line.seq.value_or(0);
    r.frame_id = line.frame_id;
    r.logged = logged.command;
    r.replayed = out.command;
    r.logged_state = logged.state;
    r.replayed_state = out.state;
    r.frame_missing = options.load_frames && image.empty();
    if (r.frame_missing) ++result.frames_missing;
    const double d = r.max_abs_diff();
    const bool differs = !(d <= options.tolerance);  // NaN counts as different
    if (differs) ++result.commands_differing;
    if (r.logged_state != r.replayed_state) ++result.state_mismatches;
    if ((differs || r.logged_state != r.replayed_state) && !result.first_divergence) {
      result.first_divergence = result.lines.size();
    }
    result.max_abs_diff = std::max(result.max_abs_diff, std::isfinite(d) ? d : result.max_abs_diff);
    result.lines.push_back(r);
  }
  return result;
}

/// Reads, validates and replays a run directory; throws std::runtime_error with the reader's
/// report when the log is invalid.
template <class RaceTickT>
ReplayResult replay(const std::filesystem::path& run_dir, RaceTickT& tick,
                    const ReplayOptions& options = {}) {
  const RunLog log = read_run(run_dir);
  if (!log.ok()) throw std::runtime_error("racetick replay: invalid log\n" + log.report());
  return replay(log, tick, options);
}

// ---------------------------------------------------------------------------------------------
// Logged policies: each returns what the current line recorded. Point them at one LoggedTick and
// set LoggedTick::record in ReplayOptions::before_tick (make_logged_replay does both).

struct LoggedTick {
  const TickRecord* record = nullptr;
};

struct LoggedDetector {
  const LoggedTick* cursor = nullptr;
  Detections detect(const ImageView&) noexcept {
    return cursor->record ? cursor->record->detections : Detections{};
  }
};
struct LoggedKeypoints {
  const LoggedTick* cursor = nullptr;
  std::optional<GateCorners> locate(const ImageView&, const Detection&) noexcept {
    return cursor->record->corners;
  }
};
struct LoggedPoseSolver {
  const LoggedTick* cursor = nullptr;
  std::optional<GatePose> solve(const PoseQuery&) noexcept { return cursor->record->pnp_pose; }
};
/// SAMD's output as logged: the refined gate_cam_m on the ticks where it replaced PnP.
struct LoggedDepthRefiner {
  const LoggedTick* cursor = nullptr;
  void observe(const DepthObservation&) noexcept {}
  bool has_estimate() const noexcept {
    return cursor->record->depth_refined && cursor->record->gate_cam_m.has_value();
  }
  Eigen::Vector3d estimate() const noexcept {
    return cursor->record->gate_cam_m.value_or(Eigen::Vector3d::Zero());
  }
  void reset() noexcept {}
};
/// The logged fused estimate (what the state machine and controller read).
struct LoggedFuser {
  const LoggedTick* cursor = nullptr;
  void propagate(const ImuSample&) noexcept {}
  void vision_update(const VisionMeasurement&) noexcept {}
  FusedGate estimate(double) const noexcept { return cursor->record ? cursor->record->fused : FusedGate{}; }
  void reset() noexcept {}
  // A map-seeded target is what the log says it was (so the state machine sees the same input).
  void seed_target(const Eigen::Vector3d&, const Eigen::Matrix3d&, const Eigen::Vector3d&, double) noexcept {}
  [[nodiscard]] bool prior_only() const noexcept { return cursor->record && cursor->record->map_prior; }
};
/// The controller's logged raw output (cmd_raw), so the guard and the states are what is replayed.
struct LoggedController {
  const LoggedTick* cursor = nullptr;
  Command compute(const ControlInput&) noexcept { return cursor->record->command_raw; }
  void reset() noexcept {}
};
struct LoggedSelector {
  const LoggedTick* cursor = nullptr;
  std::optional<std::size_t> select(const Detections& d, const SelectionContext&) noexcept {
    const auto& t = cursor->record->target_index;
    return t && *t < d.size() ? t : std::nullopt;
  }
  void on_gate_passed() noexcept {}
  void reset() noexcept {}
};

using LoggedRaceTick = RaceTick<LoggedDetector, LoggedKeypoints, LoggedPoseSolver, LoggedFuser,
                                LoggedController, LoggedDepthRefiner, NullLogger, LoggedSelector>;

/// Replays the decision layer of a run: logged perception, fused estimate and raw commands through
/// a RaceTick built from the run's meta.json configuration. Differences show where the state
/// machine, fixed behaviours or command guard now decide otherwise than when the run was logged.
inline ReplayResult replay_decisions(const RunLog& log, ReplayOptions options = {},
                                     const RaceTickConfig* config_override = nullptr) {
  LoggedTick cursor;
  const RaceTickConfig config = config_override ? *config_override : race_config_from_meta(log.meta);
  LoggedRaceTick tick(config, LoggedDetector{&cursor}, LoggedKeypoints{&cursor}, LoggedPoseSolver{&cursor},
                      LoggedFuser{&cursor}, LoggedController{&cursor}, LoggedDepthRefiner{&cursor},
                      NullLogger{}, LoggedSelector{&cursor});
  TickRecord current;
  options.load_frames = false;
  auto user = options.before_tick;
  options.before_tick = [&](const TickLine& line, const TickRecord& logged) {
    current = logged;
    cursor.record = &current;
    if (user) user(line, logged);
  };
  return replay(log, tick, options);
}

}  // namespace racetick
