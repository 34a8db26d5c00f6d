// Fuzz target: RaceTick with the default vision pipeline (colour detector, corner model, square PnP,
// SAMD, IGPP, PID pilot) fed random bytes as frames (any size up to 48x36, any stride, any pixels),
// telemetry and IMU samples (any bit pattern: NaN, inf, denormals, zero quaternions). Every command
// must be finite and inside the guard's limits, and IDLE must command no thrust.

// GCC 12 at -O2 reports the empty std::optional<TrackMap> of a default RaceTickConfig as maybe
// uninitialized where RaceTick's constructor copies it (a false positive of its inliner, in this TU
// only since the constructor grew; -Werror would fail the build).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include "fuzz_support.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"

namespace {

using Tick = racetick::harness::VisionRaceTick<racetick::PidPilot>;

Eigen::Vector3d take_vec(racetick::fuzz::Bytes& in) {
  const double x = in.take<double>(), y = in.take<double>(), z = in.take<double>();
  return {x, y, z};
}
Eigen::Quaterniond take_quat(racetick::fuzz::Bytes& in) {
  const double w = in.take<double>(), x = in.take<double>(), y = in.take<double>(), z = in.take<double>();
  return Eigen::Quaterniond(w, x, y, z);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  racetick::fuzz::Bytes in(data, size);
  racetick::RaceTickConfig config;
  config.state.gate_count = in.small(0, 3);
  Tick tick(config);
  const racetick::CommandLimits& limits = tick.guard().limits();
  std::vector<std::uint8_t> pixels;
  std::array<racetick::ImuSample, 8> imu{};
  for (int t = 0; t < 64 && in.left() > 0; ++t) {
    racetick::TickInput input;
    const int w = in.small(0, 48), h = in.small(0, 36);
    const std::size_t stride = static_cast<std::size_t>(w) * 3 + static_cast<std::size_t>(in.small(0, 7));
    const bool short_stride = in.small(0, 15) == 0;
    pixels.assign(stride * static_cast<std::size_t>(h) + 8, 0);
    const std::string_view px = in.bytes(static_cast<std::size_t>(w * h * 3));
    std::copy(px.begin(), px.end(), pixels.begin());
    if (w > 0 || h > 0) {
      input.frame =
          racetick::ImageView{pixels.data(), w, h, short_stride && stride > 0 ? stride - 1 : stride, t, 0.0};
    }
    racetick::Telemetry& tel = input.telemetry;
    const std::uint8_t flags = in.take<std::uint8_t>();
    tel.t_s = (flags & 0x80) ? in.take<double>() : t / 30.0;
    tel.q_wb = (flags & 0x40) ? take_quat(in) : Eigen::Quaterniond::Identity();
    tel.omega_frd_radps = take_vec(in);
    tel.accel_frd_mps2 = take_vec(in);
    if (flags & 1) tel.altitude_m = in.take<double>();
    if (flags & 2) tel.p_world_ned_m = take_vec(in);
    if (flags & 4) tel.v_world_ned_mps = take_vec(in);
    tel.collision = (flags & 8) != 0;
    const int n_imu = in.small(0, static_cast<int>(imu.size()));
    for (int i = 0; i < n_imu; ++i) {
      imu[static_cast<std::size_t>(i)] =
          racetick::ImuSample{in.take<double>(), take_vec(in), take_vec(in), take_quat(in)};
    }
    input.imu_since_last_frame =
        std::span<const racetick::ImuSample>(imu.data(), static_cast<std::size_t>(n_imu));

    const racetick::TickRecord r = tick.tick(input);
    const racetick::Command& c = r.command;
    RACETICK_FUZZ_CHECK(std::isfinite(c.throttle) && std::isfinite(c.roll) && std::isfinite(c.pitch) &&
                        std::isfinite(c.yaw));
    RACETICK_FUZZ_CHECK(c.throttle >= limits.throttle_min && c.throttle <= limits.throttle_max);
    RACETICK_FUZZ_CHECK(std::abs(c.roll) <= 1.0 && std::abs(c.pitch) <= 1.0 && std::abs(c.yaw) <= 1.0);
    RACETICK_FUZZ_CHECK(c.mode == racetick::CommandMode::angle || c.mode == racetick::CommandMode::rate);
    if (r.state == racetick::RaceState::idle) RACETICK_FUZZ_CHECK(c.throttle == 0.0);
    if (r.fused.valid) RACETICK_FUZZ_CHECK(r.fused.p_body_gate_m.allFinite());
  }
  return 0;
}
