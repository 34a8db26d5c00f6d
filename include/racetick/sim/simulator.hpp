// Lockstep simulator: one racetick::Command in, one camera period of flight out (frame, telemetry, the
// IMU samples in between, ground truth). Runs the flight controller at ~1 kHz over the rigid-body model,
// resolves contacts with gate bars and the ground, and detects gate passes in race order.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <utility>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/command.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"
#include "racetick/core/image_view_mat.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/sim/flight_controller.hpp"
#include "racetick/sim/imu.hpp"
#include "racetick/sim/quadrotor.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// What the simulated host reports besides the camera. vq1: attitude (in every IMU sample and the
/// telemetry), position, velocity and altitude; vq2 (the AI Grand Prix VQ2 host): the IMU's
/// accelerometer and gyro only.
enum class TelemetryProfile { vq1, vq2 };

struct SimConfig {
  Camera camera = Camera::ai_grand_prix();
  GateModel gate{};
  QuadConfig quad{};
  CommandLimits limits{};
  FlightControllerConfig fc{};
  RenderConfig render{};
  ImuConfig imu{};  ///< noise model; its rate is imu_rate_hz below
  double imu_rate_hz = 120.0;
  TelemetryProfile telemetry = TelemetryProfile::vq1;
  /// Chance that a step delivers the previous frame again (same frame id and capture time, the
  /// camera's image unchanged), as the VQ2 host's camera does; the host loop drops it.
  double repeated_frame_probability = 0.0;
  /// Chance that a step's frame is late: it shows the scene of d before the step's time and carries
  /// that capture time (d uniform in (0, late_frame_max_delay_s], quantised to the inner loop's
  /// ticks, drawn from the seed and the frame id: frame_late_delay_s), while the IMU samples up to
  /// the step's time come with it.
  double late_frame_probability = 0.0;
  double late_frame_max_delay_s = 0.0;
  double fc_rate_hz = 1000.0;      ///< inner loop; the camera period is split into whole FC ticks
  double command_latency_s = 0.0;  ///< a command acts this long after step() receives it
  /// vq1: white noise on the reported position and velocity (the attitude's is ImuConfig's); 0 = exact.
  double telemetry_position_noise_std_m = 0.0;
  double telemetry_velocity_noise_std_mps = 0.0;
  std::uint64_t seed = 1;
  bool start_hovering = true;  ///< motors at hover speed at reset (else idle: the drone drops)
  bool render_frames = true;   ///< false: dynamics only (no frame, no frame truth), for fast tests
  /// Contact response: normal restitution, tangential speed kept at impact, decay rates while touching.
  double restitution = 0.3;         ///< gate bars
  double ground_restitution = 0.1;  ///< grass
  double impact_tangential_keep = 0.5;
  double contact_damping_per_s = 6.0;
  double min_impact_speed_mps = 0.25;  ///< a new contact approaching slower than this is not counted
  double collision_debounce_s = 0.3;   ///< contacts closer together than this are one collision (bounces)
};

/// How late frame `frame_id` is (0: on time): with probability p a delay uniform in (0, max_delay_s],
/// a pure function of its arguments (the race's other draws do not move it).
[[nodiscard]] inline double frame_late_delay_s(std::uint64_t seed, std::int64_t frame_id, double p,
                                               double max_delay_s) noexcept {
  if (!(p > 0.0) || !(max_delay_s > 0.0)) return 0.0;
  const auto id = static_cast<std::uint64_t>(frame_id);
  if (!(unit_of(hash_words(seed, 0x6c617465ull, id)) < p)) return 0.0;
  return max_delay_s * (1.0 - unit_of(hash_words(seed, 0x64656c61ull, id)));
}

/// Everything one step produces.
struct SimStep {
  cv::Mat frame_bgr;
  std::int64_t frame_id = 0;
  Telemetry telemetry;  ///< as SimConfig::telemetry gives it (vq1: attitude, position, velocity, altitude)
  std::vector<ImuSample> imu_since_last_frame;
  FrameTruth truth;
  /// Id and capture time of the image in frame_bgr: frame_id and t_s, or an earlier step's when
  /// the camera repeated its frame (SimConfig::repeated_frame_probability), or an earlier time when
  /// the frame is late (SimConfig::late_frame_probability; truth is then the scene at that time).
  std::int64_t image_frame_id = 0;
  double image_t_s = 0.0;
  bool repeated_frame = false;
  QuadState state;
  int next_gate_index = 0;  ///< index into Track::gates of the gate to fly next
  int gates_passed = 0;     ///< over all laps
  bool gate_passed_this_step = false;
  int passed_gate_id = -1;  ///< id of the gate passed this step (-1 if none)
  int collisions = 0;       ///< contact events since reset
  bool collided_this_step = false;
  double t_s = 0.0;
  bool finished = false;  ///< all laps done
  double finish_time_s = -1.0;

  /// The frame as the library's ImageView (valid while this SimStep lives and is not stepped).
  [[nodiscard]] ImageView view() const noexcept {
    return frame_bgr.empty() ? ImageView{} : view_of(frame_bgr, image_frame_id, image_t_s);
  }
};

/// Contact of a sphere with an axis-aligned box (box frame): the closest point, the outward normal and
/// the penetration depth (> 0 when touching).
struct SphereBoxContact {
  bool touching = false;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< from the box towards the sphere centre
  double penetration_m = 0.0;
};
[[nodiscard]] inline SphereBoxContact sphere_box_contact(const Eigen::Vector3d& c, double r,
                                                         const Eigen::Vector3d& box_c,
                                                         const Eigen::Vector3d& half) noexcept {
  SphereBoxContact out;
  const Eigen::Vector3d d = c - box_c;
  const Eigen::Vector3d q = d.cwiseMax(-half).cwiseMin(half);
  const Eigen::Vector3d delta = d - q;
  const double dist = delta.norm();
  if (dist > 1e-12) {
    if (dist >= r) return out;
    out.touching = true;
    out.normal = delta / dist;
    out.penetration_m = r - dist;
    return out;
  }
  // Centre inside the box: push out along the axis of least penetration.
  Eigen::Index axis = 0;
  const Eigen::Vector3d room = half - d.cwiseAbs();
  room.minCoeff(&axis);
  out.touching = true;
  out.normal = Eigen::Vector3d::Zero();
  out.normal[axis] = d[axis] >= 0.0 ? 1.0 : -1.0;
  out.penetration_m = room[axis] + r;
  return out;
}

class Simulator {
 public:
  Simulator(SimConfig config, Track track)
      : config_(std::move(config)),
        track_(std::move(track)),
        quad_(config_.quad),
        fc_(config_.quad, config_.limits, config_.fc),
        imu_(with_rate(config_.imu, config_.imu_rate_hz), config_.seed),
        renderer_(config_.camera, config_.gate, config_.render, config_.seed) {
    if (track_.gates.empty()) throw std::runtime_error("Simulator: track '" + track_.name + "' has no gates");
    if (!(config_.camera.rate_hz > 0.0)) throw std::runtime_error("Simulator: camera.rate_hz must be > 0");
    if (!(config_.imu_rate_hz > 0.0)) throw std::runtime_error("Simulator: imu_rate_hz must be > 0");
    const double hi = 0.5 * config_.gate.inner_size_m, ho = 0.5 * config_.gate.outer_size_m;
    const double w = ho - hi, d = 0.5 * config_.gate.depth_m, mid = hi + 0.5 * w;
    bars_ = {{{Eigen::Vector3d(0, -mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)},
              {Eigen::Vector3d(0, mid, 0), Eigen::Vector3d(ho, 0.5 * w, d)},
              {Eigen::Vector3d(-mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)},
              {Eigen::Vector3d(mid, 0, 0), Eigen::Vector3d(0.5 * w, hi, d)}}};
    T_gate_world_.reserve(track_.gates.size());
    for (std::size_t i = 0; i < track_.gates.size(); ++i)
      T_gate_world_.push_back(track_.T_world_gate(i).inverse());
    step_.imu_since_last_frame.reserve(
        static_cast<std::size_t>(config_.imu_rate_hz / config_.camera.rate_hz) + 4);
    if (config_.late_frame_probability > 0.0 && config_.late_frame_max_delay_s > 0.0)
      past_.resize(static_cast<std::size_t>(std::ceil(config_.late_frame_max_delay_s * config_.fc_rate_hz)) +
                   2);
    reset();
  }

  [[nodiscard]] const SimConfig& config() const noexcept { return config_; }
  [[nodiscard]] const Track& track() const noexcept { return track_; }
  [[nodiscard]] const SimStep& last() const noexcept { return step_; }
  [[nodiscard]] const QuadState& state() const noexcept { return quad_.state(); }
  [[nodiscard]] const FlightController& flight_controller() const noexcept { return fc_; }
  [[nodiscard]] Renderer& renderer() noexcept { return renderer_; }
  [[nodiscard]] double camera_period_s() const noexcept { return 1.0 / config_.camera.rate_hz; }
  /// Normalised hover collective of the simulated vehicle (for pilots' configs).
  [[nodiscard]] double hover_throttle() const noexcept { return config_.quad.hover_throttle(); }

  /// Back to the start pose (level, at rest), time 0, frame 0; returns frame 0.
  const SimStep& reset() {
    QuadState s;
    s.p_world_ned_m = track_.start_p_world_ned_m;
    s.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(track_.start_yaw_rad, Eigen::Vector3d::UnitZ()));
    const double w0 =
        config_.start_hovering ? config_.quad.hover_omega_radps() : config_.quad.motor_omega_min_radps;
    s.motor_omega_radps = {w0, w0, w0, w0};
    s.specific_force_frd_mps2 = Eigen::Vector3d(0, 0, -gravity_mps2);
    quad_.set_state(s);
    fc_.reset();
    imu_.reset();
    pending_.clear();
    active_ = Command{config_.start_hovering ? config_.quad.hover_throttle() : 0.0, 0.0, 0.0, 0.0,
                      CommandMode::angle};
    t_s_ = 0.0;
    next_imu_t_s_ = 0.0;
    in_contact_ = false;
    last_contact_t_s_ = -1e9;
    step_.frame_id = 0;
    step_.gates_passed = 0;
    step_.next_gate_index = 0;
    step_.collisions = 0;
    step_.finished = false;
    step_.finish_time_s = -1.0;
    step_.imu_since_last_frame.clear();
    step_.imu_since_last_frame.push_back(imu_.sample(0.0, quad_.state()));
    imu_count_ = 1;
    next_imu_t_s_ = imu_.period_s();
    step_.gate_passed_this_step = false;
    step_.passed_gate_id = -1;
    step_.collided_this_step = false;
    past_count_ = 0;
    remember_state();
    frame_rng_ = Rng(hash_words(config_.seed, 0x66726d72ull));
    telemetry_rng_ = Rng(hash_words(config_.seed, 0x74656c6dull));
    finish_step(false);
    return step_;
  }

  /// Teleports the vehicle (tests, scripted starts); keeps time, counters and the pending commands.
  void set_state(const QuadState& s) {
    quad_.set_state(s);
    in_contact_ = false;
    step_.state = s;
  }

  /// Scripted starts part-way through the race (trainers, tests): counts `gates_passed` gates as
  /// flown, so the next gate to pass is gates_passed % gates. Keeps time and the vehicle's state.
  void set_gates_passed(int gates_passed) {
    const int total = track_.gate_count_total();
    step_.gates_passed = std::clamp(gates_passed, 0, std::max(0, total - 1));
    step_.next_gate_index = step_.gates_passed % static_cast<int>(track_.gates.size());
    step_.finished = false;
    step_.finish_time_s = -1.0;
  }

  /// Applies cmd (after the configured latency) and advances one camera period.
  const SimStep& step(const Command& cmd) {
    pending_.emplace_back(t_s_ + config_.command_latency_s, cmd);
    const double period = camera_period_s();
    const int n_sub = std::max(1, static_cast<int>(std::floor(period * config_.fc_rate_hz + 1e-9)));
    const double h = period / n_sub;
    step_.imu_since_last_frame.clear();
    step_.gate_passed_this_step = false;
    step_.passed_gate_id = -1;
    step_.collided_this_step = false;
    const double t_end = static_cast<double>(step_.frame_id + 1) * period;
    for (int k = 0; k < n_sub; ++k) {
      while (!pending_.empty() && pending_.front().first <= t_s_ + 1e-9) {
        active_ = pending_.front().second;
        pending_.pop_front();
      }
      const QuadState before = quad_.state();
      const auto motors = fc_.update(active_, before.q_wb, before.omega_frd_radps, h);
      quad_.step(h, motors);
      resolve_contacts(h);
      QuadState& s = quad_.mutable_state();
      // Accelerometer truth from the actual velocity change, so contact forces show up too.
      s.specific_force_frd_mps2 = s.q_wb.conjugate() * ((s.v_world_ned_mps - before.v_world_ned_mps) / h -
                                                        Eigen::Vector3d(0, 0, gravity_mps2));
      check_gate_pass(before.p_world_ned_m, s.p_world_ned_m, t_s_ + h);
      t_s_ = (k + 1 == n_sub) ? t_end : t_s_ + h;
      remember_state();
      while (next_imu_t_s_ <= t_s_ + 1e-9) {
        step_.imu_since_last_frame.push_back(imu_.sample(next_imu_t_s_, quad_.state()));
        next_imu_t_s_ = static_cast<double>(++imu_count_) * imu_.period_s();  // no drift
      }
    }
    ++step_.frame_id;
    const bool repeat =
        config_.repeated_frame_probability > 0.0 && frame_rng_.uniform() < config_.repeated_frame_probability;
    finish_step(repeat);
    return step_;
  }

 private:
  static ImuConfig with_rate(ImuConfig p, double rate) {
    p.rate_hz = rate;
    return p;
  }

  void resolve_contacts(double h) {
    QuadState& s = quad_.mutable_state();
    const double r = config_.quad.collision_radius_m;
    bool touching = false;
    double approach = 0.0;  // fastest normal approach speed among this substep's contacts
    auto respond = [&](const Eigen::Vector3d& n_world, double penetration, double restitution) {
      touching = true;
      s.p_world_ned_m += n_world * penetration;
      const double vn = s.v_world_ned_mps.dot(n_world);
      if (vn < 0.0) {
        approach = std::max(approach, -vn);
        Eigen::Vector3d vt = s.v_world_ned_mps - vn * n_world;
        if (!in_contact_) vt *= config_.impact_tangential_keep;
        s.v_world_ned_mps = vt - restitution * vn * n_world;
      }
    };
    // Ground: the plane z = 0 (NED; up is -z).
    if (s.p_world_ned_m.z() + r > 0.0)
      respond(Eigen::Vector3d(0, 0, -1), s.p_world_ned_m.z() + r, config_.ground_restitution);
    // Gate bars.
    for (std::size_t g = 0; g < T_gate_world_.size(); ++g) {
      const Eigen::Vector3d pg = T_gate_world_[g] * s.p_world_ned_m;
      if (pg.norm() > 0.5 * config_.gate.outer_size_m * 1.5 + r) continue;
      for (const auto& bar : bars_) {
        const SphereBoxContact c = sphere_box_contact(pg, r, bar.first, bar.second);
        if (!c.touching) continue;
        respond(T_gate_world_[g].linear().transpose() * c.normal, c.penetration_m, config_.restitution);
      }
    }
    if (touching) {
      const double decay = std::exp(-config_.contact_damping_per_s * h);
      s.omega_frd_radps *= decay;
      if (in_contact_) s.v_world_ned_mps *= decay;
      if (!in_contact_ && approach >= config_.min_impact_speed_mps &&
          t_s_ - last_contact_t_s_ > config_.collision_debounce_s) {
        ++step_.collisions;
        step_.collided_this_step = true;
      }
      last_contact_t_s_ = t_s_;
    }
    in_contact_ = touching;
  }

  void check_gate_pass(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double t) {
    if (step_.finished) return;
    const std::size_t gi = static_cast<std::size_t>(step_.next_gate_index);
    const Eigen::Vector3d a = T_gate_world_[gi] * p0, b = T_gate_world_[gi] * p1;
    if (!(a.z() < 0.0 && b.z() >= 0.0)) return;  // must cross the plane in the through direction
    const double f = -a.z() / (b.z() - a.z());
    const Eigen::Vector3d x = a + f * (b - a);
    const double hi = 0.5 * config_.gate.inner_size_m;
    if (std::abs(x.x()) >= hi || std::abs(x.y()) >= hi) return;
    ++step_.gates_passed;
    step_.gate_passed_this_step = true;
    step_.passed_gate_id = track_.gates[gi].id;
    step_.next_gate_index = step_.gates_passed % static_cast<int>(track_.gates.size());
    if (step_.gates_passed >= track_.gate_count_total()) {
      step_.finished = true;
      step_.finish_time_s = t;
    }
  }

  // Late frames: the true state after each inner-loop tick over the longest delay (a ring).
  void remember_state() {
    if (past_.empty()) return;
    past_[past_count_ % past_.size()] = {t_s_, quad_.state()};
    ++past_count_;
  }
  // The state the camera captured this step: now, or for a late frame the earliest remembered state
  // at or after now - delay (the delay rounded down to the inner loop's tick; its time becomes the
  // capture time t_capture_s).
  const QuadState& captured_state(double& t_capture_s) const {
    const double d = frame_late_delay_s(config_.seed, step_.frame_id, config_.late_frame_probability,
                                        config_.late_frame_max_delay_s);
    if (!(d > 0.0) || past_count_ == 0) return quad_.state();
    const std::pair<double, QuadState>* seen = nullptr;
    for (std::size_t i = 0; i < std::min(past_count_, past_.size()); ++i) {
      const auto& entry = past_[(past_count_ - 1 - i) % past_.size()];
      if (entry.first < t_s_ - d - 1e-9) break;
      seen = &entry;
    }
    if (seen == nullptr) return quad_.state();
    t_capture_s = seen->first;
    return seen->second;
  }

  void finish_step(bool repeat_frame) {
    const QuadState& s = quad_.state();
    step_.state = s;
    step_.t_s = t_s_;
    Telemetry& tel = step_.telemetry;
    tel.t_s = t_s_;
    const ImuSample& last =
        step_.imu_since_last_frame.empty() ? last_imu_ : step_.imu_since_last_frame.back();
    if (!step_.imu_since_last_frame.empty()) last_imu_ = step_.imu_since_last_frame.back();
    tel.q_wb = last.q_wb;
    tel.omega_frd_radps = last.omega_frd_radps;
    tel.accel_frd_mps2 = last.accel_frd_mps2;
    tel.altitude_m = -s.p_world_ned_m.z();
    tel.p_world_ned_m = s.p_world_ned_m;
    tel.v_world_ned_mps = s.v_world_ned_mps;
    tel.collision = step_.collided_this_step;
    // Drawn only when asked for, so that exact telemetry stays bit-identical to before the option.
    // (A braced list evaluates left to right: the same draws on every compiler.)
    auto normal3 = [](Rng& r) { return Eigen::Vector3d{r.normal(), r.normal(), r.normal()}; };
    if (config_.telemetry_position_noise_std_m > 0.0)
      *tel.p_world_ned_m += config_.telemetry_position_noise_std_m * normal3(telemetry_rng_);
    if (config_.telemetry_velocity_noise_std_mps > 0.0)
      *tel.v_world_ned_mps += config_.telemetry_velocity_noise_std_mps * normal3(telemetry_rng_);
    if (config_.telemetry == TelemetryProfile::vq2) {
      tel.q_wb.reset();
      tel.altitude_m.reset();
      tel.p_world_ned_m.reset();
      tel.v_world_ned_mps.reset();
      for (ImuSample& m : step_.imu_since_last_frame) m.q_wb.reset();
    }
    step_.repeated_frame = repeat_frame;
    if (repeat_frame) return;  // the camera's previous image, id and truth stay
    step_.image_frame_id = step_.frame_id;
    step_.image_t_s = t_s_;
    const QuadState& seen = captured_state(step_.image_t_s);
    if (config_.render_frames) {
      step_.truth = renderer_.render(track_, seen.T_world_body(), static_cast<std::uint64_t>(step_.frame_id),
                                     step_.frame_bgr, seen.omega_frd_radps, seen.v_world_ned_mps);
    } else {
      step_.truth = FrameTruth{};
    }
  }

  SimConfig config_;
  Track track_;
  Quadrotor quad_;
  FlightController fc_;
  Imu imu_;
  Rng frame_rng_{1};      ///< repeated frames; its own stream, so the other draws do not move
  Rng telemetry_rng_{1};  ///< vq1 position and velocity noise; its own stream likewise
  Renderer renderer_;
  std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 4> bars_{};
  std::vector<Eigen::Isometry3d> T_gate_world_;
  std::deque<std::pair<double, Command>> pending_;
  Command active_{};
  double t_s_ = 0.0;
  double next_imu_t_s_ = 0.0;
  std::int64_t imu_count_ = 0;
  bool in_contact_ = false;
  double last_contact_t_s_ = -1e9;
  ImuSample last_imu_{};
  std::vector<std::pair<double, QuadState>> past_;  ///< late frames only: (time, state) ring
  std::size_t past_count_ = 0;
  SimStep step_;
};

}  // namespace racetick::sim
