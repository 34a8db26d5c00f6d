// race_sim's command line: what to fly (track, controller, look, pipeline, seeds), what to write
// (run log, trace CSV) or which logged run to replay. parse_options exits with the usage text (status 2)
// on a bad option.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/sim/host_config.hpp"

namespace racetick::race_sim {

struct Options {
  std::string track = "circuit";
  std::string controller = "pid";
  std::string look = "vq1";
  std::string telemetry;      ///< vq1 (attitude, position, velocity) or vq2 (IMU only); empty: as the look
  double imu_rate_hz = 55.0;  ///< vq2: the IMU's rate (vq1 keeps the simulator's 120 Hz)
  double repeated_frames = 0.05;  ///< vq2: chance that the camera delivers a frame twice
  std::string pipeline = "vision";
  std::string detector;  ///< color or learned (GateNet, --model); empty: learned for the vq2 look, else color
  std::string model = std::string(RACETICK_DATA_DIR) + "/models/gate_net.onnx";
  /// The learned detector's operating point (GateNetConfig; docs/perception.md, "Operating points").
  float gate_confidence = dnn::GateNetConfig{}.confidence_threshold;
  double gate_min_box_px = dnn::GateNetConfig{}.min_box_px;
  double gate_duplicate_ratio = dnn::GateNetConfig{}.duplicate_size_ratio;
  std::string selector_after_pass = "track";  ///< "track" or "seed" (race_tick.hpp)
  bool map = true;
  std::uint64_t seed = 1;
  int seeds = 1;
  std::string out;
  std::string weights = std::string(RACETICK_DATA_DIR) + "/weights/vq2_policy.json";
  std::string pilot_config = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
  std::string trajectory_config = std::string(RACETICK_DATA_DIR) + "/config/trajectory_pilot.json";
  /// EskfConfig fields over the simulator's (harness::eskf_config_for) for a VQ2-telemetry run.
  /// Empty: with the learned detector, the model's sidecar (MODEL with .eskf.json for .onnx: the
  /// gate-fix noise measured for that model) when it exists, else none. Unknown fields are an error.
  std::string eskf_config;
  /// The file eskf_config or the model's sidecar names; empty: none.
  [[nodiscard]] std::string eskf_config_or_sidecar() const {
    if (!eskf_config.empty() || detector_or_look() != "learned") return eskf_config;
    const std::filesystem::path sidecar = std::filesystem::path(model).replace_extension(".eskf.json");
    return std::filesystem::exists(sidecar) ? sidecar.string() : std::string();
  }
  std::string vehicle;  ///< a vehicle preset (data/quad/NAME.json or a file); empty: the simulator's default
  bool frames = true;
  bool log = true;
  bool quiet = false;
  double max_time_s = 120.0;
  std::string trace;                       ///< CSV of the flight (one row per tick), for tuning
  std::string replay;                      ///< a run directory to replay instead of flying
  std::string csv;                         ///< --replay: per-tick diffs
  std::string sim_config;                  ///< --sim-config FILE
  std::optional<sim::SimHostConfig> host;  ///< its contents: the simulated host (camera, IMU, telemetry, ...)

  /// The vision pipeline's detector: --detector, or as the look (vq2: learned, vq1: color).
  [[nodiscard]] std::string detector_or_look() const {
    if (!detector.empty()) return detector;
    return look == "vq2" ? "learned" : "color";
  }
  /// The telemetry the race loop gets: --telemetry, the sim config's profile, or as the look.
  [[nodiscard]] const std::string& telemetry_or_look() const {
    if (!telemetry.empty()) return telemetry;
    return host ? host->telemetry.profile : look;
  }
};

Options parse_options(int argc, char** argv);

/// A track name (data/tracks/NAME.json) or a file; throws when it is neither.
std::string track_path(const std::string& track);
/// A vehicle name (data/quad/NAME.json) or a file; throws when it is neither.
std::string vehicle_path(const std::string& vehicle);

}  // namespace racetick::race_sim
