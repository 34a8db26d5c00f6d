// ObservationBuilder: the VQ2 policy's observation vector, layout "racetick.obs.v1" (42 numbers) or
// "racetick.obs.v2" (49: v1's 42, then the gate after the target, which a racing policy needs to set
// up a sharp turn before the pass; from the map). Any trainer builds its observations with this
// class, unchanged, so a policy trained offline sees exactly what it sees in flight. The layout is
// below as constexpr indices and in docs/racing.md. Allocation-free and noexcept (hot path);
// non-finite inputs become 0 and are counted.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "racetick/concepts/controller.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick::obs {

inline constexpr const char* layout_name = "racetick.obs.v1";

// Index of the first element of each block, and its size. Frames: body FRD.
inline constexpr std::size_t gate_position = 0;  ///< 3: fused gate centre / position_scale_m (0 if invalid)
inline constexpr std::size_t gate_axis = 3;      ///< 3: fused gate through-axis n (unit; 0 if invalid)
inline constexpr std::size_t gate_valid = 6;     ///< 1: fused estimate valid (0/1)
inline constexpr std::size_t velocity = 7;  ///< 3: fused drone velocity / velocity_scale_mps (0 if invalid)
inline constexpr std::size_t corner_bearings =
    10;                                         ///< 12: TL TR BR BL unit bearings (x y z each), 0 if unseen
inline constexpr std::size_t detected = 22;     ///< 1: target detected in this frame (0/1)
inline constexpr std::size_t gravity = 23;      ///< 3: gravity direction in body, R_wb^T (0,0,1)
inline constexpr std::size_t omega = 26;        ///< 3: gyro / omega_scale_radps
inline constexpr std::size_t accel = 29;        ///< 3: specific force / g
inline constexpr std::size_t last_action = 32;  ///< 4: previous guarded command (throttle, roll, pitch, yaw)
inline constexpr std::size_t state_one_hot = 36;  ///< 6: IDLE SEEK APPROACH TRANSIT RECOVER DONE
inline constexpr std::size_t size = 42;           ///< racetick.obs.v1 ends here

// racetick.obs.v2: v1, then the gate after the target (race order), from the map and the drone
// state estimate; 0 when there is none (the last gate, no map, no estimate).
inline constexpr const char* layout_v2_name = "racetick.obs.v2";
inline constexpr std::size_t next_gate_position = 42;  ///< 3: its centre, body FRD / position_scale_m
inline constexpr std::size_t next_gate_axis = 45;      ///< 3: its through-axis (unit), body FRD
inline constexpr std::size_t next_gate_valid = 48;     ///< 1: 1 when there is one
inline constexpr std::size_t size_v2 = 49;

inline constexpr double position_scale_m = 10.0;
inline constexpr double velocity_scale_mps = 10.0;
inline constexpr double omega_scale_radps = 10.0;

static_assert(state_one_hot + race_state_count == size, "observation layout must be contiguous");
static_assert(next_gate_valid + 1 == size_v2, "observation layout v2 must be contiguous");

/// Room for the longest layout (v2); a v1 policy reads the first `size` numbers.
using Vector = std::array<double, size_v2>;

/// One named block of the layout (for the docs table and for trainers that print it).
struct Block {
  const char* name;
  std::size_t offset;
  std::size_t length;
  const char* meaning;
};
/// v1's 11 blocks, then v2's 3.
inline constexpr std::array<Block, 14> blocks{{
    {"gate_position", gate_position, 3,
     "fused gate centre, body FRD, / 10 m; 0 when the estimate is invalid"},
    {"gate_axis", gate_axis, 3,
     "fused gate through-axis (unit), body FRD, oriented away from the drone; 0 if invalid"},
    {"gate_valid", gate_valid, 1, "1 when the fused estimate is valid"},
    {"velocity", velocity, 3, "fused drone velocity, body FRD, / 10 m/s; 0 if invalid"},
    {"corner_bearings", corner_bearings, 12,
     "this frame's target inner corners TL TR BR BL as unit bearings in body FRD; 0 if not seen"},
    {"detected", detected, 1, "1 when the target was detected this frame"},
    {"gravity", gravity, 3, "gravity direction in body FRD from q_wb: R_wb^T (0, 0, 1)"},
    {"omega", omega, 3, "gyro, body FRD, / 10 rad/s"},
    {"accel", accel, 3, "specific force, body FRD, / 9.80665 m/s^2 (about (0, 0, -1) at rest)"},
    {"last_action", last_action, 4, "previous guarded command: throttle, roll, pitch, yaw (normalised)"},
    {"state_one_hot", state_one_hot, 6, "race state one-hot: IDLE SEEK APPROACH TRANSIT RECOVER DONE"},
    {"next_gate_position", next_gate_position, 3,
     "v2: the gate after the target (map, drone state estimate), body FRD, / 10 m; 0 if none"},
    {"next_gate_axis", next_gate_axis, 3, "v2: its through-axis (unit), body FRD; 0 if none"},
    {"next_gate_valid", next_gate_valid, 1, "v2: 1 when there is a gate after the target"},
}};

}  // namespace racetick::obs

namespace racetick {

/// Undistorts a pixel to normalised image coordinates by fixed-point iteration (the same model as
/// Camera::project; converges in a few steps for the moderate distortion of racing cameras).
inline Eigen::Vector2d undistort_normalised(const Camera& camera, const Eigen::Vector2d& px) noexcept {
  const auto& k = camera.intrinsics;
  const Eigen::Vector2d xd((px.x() - k.cx_px) / k.fx_px, (px.y() - k.cy_px) / k.fy_px);
  if (!k.has_distortion()) return xd;
  const auto& d = k.distortion;
  Eigen::Vector2d x = xd;
  for (int it = 0; it < 8; ++it) {
    const double r2 = x.squaredNorm();
    const double radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    const double dx = 2.0 * d[2] * x.x() * x.y() + d[3] * (r2 + 2.0 * x.x() * x.x());
    const double dy = d[2] * (r2 + 2.0 * x.y() * x.y()) + 2.0 * d[3] * x.x() * x.y();
    if (!(std::abs(radial) > 1e-9)) break;
    x = Eigen::Vector2d((xd.x() - dx) / radial, (xd.y() - dy) / radial);
  }
  return x;
}

class ObservationBuilder {
 public:
  /// Builds the observation of one tick: v1's blocks from `in`, v2's from `next_gate` (the gate
  /// after the target in body FRD; nullptr or invalid: zero). Never allocates, never throws.
  const obs::Vector& build(const ControlInput& in, const FusedGate* next_gate = nullptr) noexcept {
    obs_.fill(0.0);
    if (next_gate != nullptr && next_gate->valid && next_gate->p_body_gate_m.allFinite() &&
        next_gate->n_body_gate.allFinite() && next_gate->n_body_gate.norm() > 1e-6) {
      put(obs::next_gate_position, next_gate->p_body_gate_m / obs::position_scale_m);
      put(obs::next_gate_axis, next_gate->n_body_gate.normalized());
      obs_[obs::next_gate_valid] = 1.0;
    }
    const Eigen::Quaterniond q = finite_unit(in.drone.q_wb);
    const FusedGate& g = in.gate;
    if (g.valid && g.p_body_gate_m.allFinite()) {
      put(obs::gate_position, g.p_body_gate_m / obs::position_scale_m);
      Eigen::Vector3d n = g.n_body_gate;
      if (n.allFinite() && n.norm() > 1e-6) {
        n.normalize();
        if (n.dot(g.p_body_gate_m) < 0.0) n = -n;  // away from the drone, as the pilot uses it
        put(obs::gate_axis, n);
      }
      obs_[obs::gate_valid] = 1.0;
      put(obs::velocity, g.v_body_mps / obs::velocity_scale_mps);
    }
    if (in.corners) {
      const Eigen::Matrix3d R_body_cam = in.camera.T_body_cam.linear();
      for (int c = 0; c < corner_count; ++c) {
        const auto i = static_cast<std::size_t>(c);
        if (!in.corners->visible[i]) continue;
        const Eigen::Vector2d xn = undistort_normalised(in.camera, in.corners->px[i]);
        const Eigen::Vector3d b = (R_body_cam * Eigen::Vector3d(xn.x(), xn.y(), 1.0)).normalized();
        put(obs::corner_bearings + 3 * i, b);
      }
    }
    obs_[obs::detected] = in.target_detected ? 1.0 : 0.0;
    put(obs::gravity, q.inverse() * Eigen::Vector3d::UnitZ());
    put(obs::omega, in.telemetry.omega_frd_radps / obs::omega_scale_radps);
    put(obs::accel, in.telemetry.accel_frd_mps2 / gravity_mps2);
    put_scalar(obs::last_action + 0, in.last_command.throttle);
    put_scalar(obs::last_action + 1, in.last_command.roll);
    put_scalar(obs::last_action + 2, in.last_command.pitch);
    put_scalar(obs::last_action + 3, in.last_command.yaw);
    const auto s = static_cast<std::size_t>(in.state);
    if (s < race_state_count) obs_[obs::state_one_hot + s] = 1.0;
    return obs_;
  }

  [[nodiscard]] const obs::Vector& observation() const noexcept { return obs_; }
  [[nodiscard]] std::uint64_t non_finite_inputs() const noexcept { return non_finite_; }

 private:
  static Eigen::Quaterniond finite_unit(const Eigen::Quaterniond& q) noexcept {
    if (!q.coeffs().allFinite() || q.norm() < 1e-6) return Eigen::Quaterniond::Identity();
    return q.normalized();
  }
  void put_scalar(std::size_t i, double v) noexcept {
    if (std::isfinite(v)) {
      obs_[i] = v;
    } else {
      obs_[i] = 0.0;
      ++non_finite_;
    }
  }
  void put(std::size_t at, const Eigen::Vector3d& v) noexcept {
    for (Eigen::Index k = 0; k < 3; ++k) put_scalar(at + static_cast<std::size_t>(k), v[k]);
  }

  obs::Vector obs_{};
  std::uint64_t non_finite_ = 0;
};

}  // namespace racetick
