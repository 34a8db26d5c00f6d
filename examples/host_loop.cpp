// host_loop: a complete host around racetick::AsyncRuntime, in real time. Three host threads, as on
// a real vehicle: a 500 Hz control loop (flies runtime.command_at(t) on the vehicle, pushes IMU
// samples at 250 Hz), a 30 Hz camera (renders the track with racetick::sim::Renderer and pushes
// frames), and the main thread printing figures; the runtime adds its worker thread.
// It prints end-to-end latency (capture -> command), dropped frames and failsafe engagements;
// --stall-at S freezes the camera for --stall-for seconds to show the failsafe engage and release.
//
// Stand-ins until the simulator's dynamics and the perception stages land on main: the vehicle is a
// small point-mass model below (attitude follows the angle command with a lag), and detection and
// corners come from the renderer's per-frame ground truth. Pose (SquarePnpSolver) and the pilot
// (PidPilot) are the library's.
//
//   host_loop [--seconds 20] [--track circuit] [--look vq1|vq2] [--stall-at 6 --stall-for 0.6]
//             [--json out.json]
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>

#include "racetick/control/attitude_target.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/racetick.hpp"
#include "racetick/runtime/async_runtime.hpp"
#include "racetick/runtime/async_runtime_json.hpp"
#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"

namespace {

using namespace racetick;
using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------- vehicle (stand-in dynamics)

/// Point mass with an attitude that follows the angle-mode command (first-order lag), thrust along
/// body -z scaled so `hover_throttle` holds altitude, linear drag, and a ground.
struct Vehicle {
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world_ned_mps = Eigen::Vector3d::Zero();
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_frd_mps2{0.0, 0.0, -gravity_mps2};
  bool collision = false;

  [[nodiscard]] Eigen::Quaterniond q_wb() const {
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  }
  [[nodiscard]] Eigen::Isometry3d T_world_body() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q_wb().toRotationMatrix();
    T.translation() = p_world_ned_m;
    return T;
  }

  void step(const Command& c, const CommandLimits& limits, double hover_throttle, double dt) {
    const double tau = 0.08;  // attitude response time constant, s
    const double k = std::min(1.0, dt / tau);
    const double roll_sp = c.mode == CommandMode::angle ? c.roll * limits.max_tilt_rad : roll;
    const double pitch_sp = c.mode == CommandMode::angle ? c.pitch * limits.max_tilt_rad : pitch;
    const double yaw_rate = c.yaw * limits.max_yaw_rate_radps;
    const double d_roll = k * (roll_sp - roll), d_pitch = k * (pitch_sp - pitch);
    roll += d_roll;
    pitch += d_pitch;
    yaw += yaw_rate * dt;
    omega_frd_radps = Eigen::Vector3d(d_roll / dt, d_pitch / dt, yaw_rate);

    const Eigen::Matrix3d R = q_wb().toRotationMatrix();
    const double thrust_mps2 = c.throttle / hover_throttle * gravity_mps2;
    const Eigen::Vector3d g(0.0, 0.0, gravity_mps2);
    const Eigen::Vector3d a = R * Eigen::Vector3d(0.0, 0.0, -thrust_mps2) + g - 0.35 * v_world_ned_mps;
    v_world_ned_mps += a * dt;
    p_world_ned_m += v_world_ned_mps * dt;
    collision = false;
    if (p_world_ned_m.z() > 0.0) {  // ground (NED: z down)
      p_world_ned_m.z() = 0.0;
      if (v_world_ned_mps.z() > 2.0) collision = true;
      v_world_ned_mps.setZero();
    }
    accel_frd_mps2 = R.transpose() * (a - g);  // specific force
  }

  [[nodiscard]] Telemetry telemetry(double t_s) const {
    Telemetry tel;
    tel.t_s = t_s;
    tel.q_wb = q_wb();
    tel.omega_frd_radps = omega_frd_radps;
    tel.accel_frd_mps2 = accel_frd_mps2;
    tel.altitude_m = -p_world_ned_m.z();
    tel.p_world_ned_m = p_world_ned_m;  // VQ1 gives position and velocity
    tel.v_world_ned_mps = v_world_ned_mps;
    tel.collision = collision;
    return tel;
  }
};

// ---------------------------------------------------------------- perception stand-ins

/// The renderer's ground truth of recent frames, by frame id (camera thread writes, worker reads).
class TruthRing {
 public:
  void put(std::int64_t frame_id, const sim::FrameTruth& truth) {
    std::lock_guard<std::mutex> lock(mutex_);
    Entry& e = ring_[static_cast<std::size_t>(frame_id) % ring_.size()];
    e.frame_id = frame_id;
    e.gates = truth.gates;  // the camera thread allocates; the worker only reads
  }
  /// Copies the gates of frame_id into out (no allocation once out has capacity).
  bool get(std::int64_t frame_id, std::vector<sim::GateTruth>& out) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const Entry& e = ring_[static_cast<std::size_t>(frame_id) % ring_.size()];
    if (e.frame_id != frame_id) return false;
    out.assign(e.gates.begin(), e.gates.end());
    return true;
  }

 private:
  struct Entry {
    std::int64_t frame_id = -1;
    std::vector<sim::GateTruth> gates;
  };
  mutable std::mutex mutex_;
  std::array<Entry, 8> ring_;
};

struct TruthDetector {
  const TruthRing* truth = nullptr;
  std::vector<sim::GateTruth> scratch = std::vector<sim::GateTruth>(32);
  Detections detect(const ImageView& frame) noexcept {
    Detections out;
    scratch.clear();
    if (!truth->get(frame.frame_id, scratch)) return out;
    for (const auto& g : scratch) {
      if (g.in_front && g.bbox.w > 0.005 && g.bbox.h > 0.005)
        out.push_back(Detection{g.bbox, 0.95, 0, g.gate_id});
    }
    return out;
  }
};

struct TruthKeypoints {
  const TruthRing* truth = nullptr;
  std::vector<sim::GateTruth> scratch = std::vector<sim::GateTruth>(32);
  std::optional<GateCorners> locate(const ImageView& frame, const Detection& d) noexcept {
    scratch.clear();
    if (!truth->get(frame.frame_id, scratch)) return std::nullopt;
    for (const auto& g : scratch) {
      if (g.gate_id != d.gate_id) continue;
      GateCorners c;
      c.px = g.inner_corners_px;
      c.visible = g.corner_in_image;
      c.confidence = 0.95;
      return c;
    }
    return std::nullopt;
  }
};

/// Vision pass-through until IGPP lands: the latest PnP pose in the body frame.
struct PassThroughFuser {
  FusedGate last{};
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  void propagate(const ImuSample& s) noexcept { q_wb = s.q_wb; }
  void vision_update(const VisionMeasurement& m) noexcept {
    last.valid = true;
    last.p_body_gate_m = m.T_body_cam * m.pose_cam.p_cam_gate_m;
    last.n_body_gate = m.T_body_cam.linear() * m.pose_cam.R_cam_gate.col(2);
    last.t_s = m.t_s;
  }
  FusedGate estimate(double t_s) const noexcept {
    FusedGate g = last;
    g.age_s = g.valid ? t_s - last.t_s : 0.0;
    if (g.valid && g.age_s > 0.5) g.valid = false;  // no prediction here: give up after 0.5 s
    return g;
  }
  void reset() noexcept { last = FusedGate{}; }
};

using HostRaceTick = RaceTick<TruthDetector, TruthKeypoints, SquarePnpSolver, PassThroughFuser, PidPilot>;

// ---------------------------------------------------------------- options

struct Options {
  double seconds = 20.0;
  std::string track = "circuit";
  sim::Look look = sim::Look::vq1;
  double stall_at_s = 6.0;
  double stall_for_s = 0.6;
  std::string json_path;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error("host_loop: " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--seconds") {
      o.seconds = std::stod(next());
    } else if (a == "--track") {
      o.track = next();
    } else if (a == "--look") {
      const std::string l = next();
      if (l != "vq1" && l != "vq2")
        throw std::runtime_error("host_loop: --look expects vq1 or vq2, got " + l);
      o.look = l == "vq1" ? sim::Look::vq1 : sim::Look::vq2;
    } else if (a == "--stall-at") {
      o.stall_at_s = std::stod(next());
    } else if (a == "--stall-for") {
      o.stall_for_s = std::stod(next());
    } else if (a == "--json") {
      o.json_path = next();
    } else {
      throw std::runtime_error("host_loop: unknown option " + a +
                               " (options: --seconds --track --look --stall-at --stall-for --json)");
    }
  }
  return o;
}

double ms(double s) {
  return 1e3 * s;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options opt = parse(argc, argv);
    const sim::Track track =
        sim::Track::load(std::string(RACETICK_DATA_DIR) + "/tracks/" + opt.track + ".json");
    TruthRing truth;

    RaceTickConfig config;
    config.state.gate_count = track.gate_count_total();
    const PidPilotConfig pilot_config =
        PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
    config.behaviours.hover_throttle = pilot_config.hover_throttle;
    const CommandLimits limits = config.limits;
    const double hover = pilot_config.hover_throttle;

    AsyncRuntimeConfig rt_config;
    rt_config.max_width_px = config.camera.intrinsics.width_px;
    rt_config.max_height_px = config.camera.intrinsics.height_px;
    rt_config.failsafe.hover_throttle = hover;
    // The vehicle starts airborne at the start pose: hover until the race loop speaks (a vehicle on
    // the ground would keep the default, zero throttle).
    rt_config.failsafe.before_first_command = Command{hover, 0.0, 0.0, 0.0, CommandMode::angle};
    HostRaceTick race_tick(config, TruthDetector{&truth}, TruthKeypoints{&truth}, SquarePnpSolver{},
                           PassThroughFuser{}, PidPilot(pilot_config));
    AsyncRuntime<HostRaceTick> runtime(std::move(race_tick), rt_config);

    // Shared vehicle state: the control loop writes it, the camera reads a copy.
    std::mutex vehicle_mutex;
    Vehicle vehicle;
    vehicle.p_world_ned_m = track.start_p_world_ned_m;
    vehicle.yaw = track.start_yaw_rad;

    std::atomic<bool> quit{false};
    std::atomic<int> last_source{0};
    std::atomic<float> last_thrust{0.0F};
    const double t0 = runtime.now_s();
    runtime.start();

    // 500 Hz host control loop: command_at(t) -> (what would go to MAVLink) -> vehicle; IMU at 250 Hz.
    std::thread control([&] {
      const auto period = std::chrono::microseconds(2000);
      auto next = Clock::now();
      std::uint64_t n = 0;
      while (!quit.load()) {
        const double t = runtime.now_s();
        const HostCommand hc = runtime.command_at(t);
        ImuSample imu;
        {
          std::lock_guard<std::mutex> lock(vehicle_mutex);
          // What a real host would copy into mavlink_set_attitude_target_t (docs/flight_stack.md).
          const AttitudeTarget at = to_attitude_target(hc.command, limits, vehicle.q_wb());
          last_thrust.store(at.thrust);
          vehicle.step(hc.command, limits, hover, 0.002);
          imu = ImuSample{t, vehicle.omega_frd_radps, vehicle.accel_frd_mps2, vehicle.q_wb()};
        }
        if (n++ % 2 == 0) runtime.push_imu(imu);
        last_source.store(static_cast<int>(hc.source));
        next += period;
        std::this_thread::sleep_until(next);
      }
    });

    // 30 Hz camera: render what the vehicle sees, stamp it on the runtime's clock, push it.
    std::thread camera([&] {
      sim::RenderOptions ro;
      ro.look = opt.look;
      sim::Renderer renderer(config.camera, config.gate, ro, 7);
      cv::Mat bgr;
      const auto period = std::chrono::microseconds(33333);
      auto next = Clock::now();
      for (std::int64_t id = 0; !quit.load(); ++id) {
        next += period;
        const double t_rel = runtime.now_s() - t0;
        if (t_rel >= opt.stall_at_s && t_rel < opt.stall_at_s + opt.stall_for_s) {  // camera stall
          std::this_thread::sleep_until(next);
          continue;
        }
        Vehicle v;
        {
          std::lock_guard<std::mutex> lock(vehicle_mutex);
          v = vehicle;
        }
        const double t_capture = runtime.now_s();
        const sim::FrameTruth ft =
            renderer.render(track, v.T_world_body(), static_cast<std::uint64_t>(id), bgr, v.omega_frd_radps);
        truth.put(id, ft);
        const ImageView view{bgr.data, bgr.cols, bgr.rows, bgr.step[0], id, t_capture};
        runtime.push_frame(view, v.telemetry(t_capture));
        std::this_thread::sleep_until(next);
      }
    });

    std::printf(
        "host_loop: track %s (%d gate passes), look %s, %.0f s real time, camera stall at %.1f s for %.1f "
        "s\n",
        track.name.c_str(), track.gate_count_total(), opt.look == sim::Look::vq1 ? "vq1" : "vq2", opt.seconds,
        opt.stall_at_s, opt.stall_for_s);
    std::printf("%6s %-9s %5s %6s %7s %7s %8s %8s %8s %9s %s\n", "t_s", "state", "gates", "alt_m", "ticks",
                "dropped", "e2e_p50", "e2e_p99", "e2e_max", "failsafe", "source");
    const auto start = Clock::now();
    for (int second = 1;; ++second) {
      std::this_thread::sleep_until(start + std::chrono::seconds(second));
      const RuntimeStats s = runtime.stats();
      const PublishedCommand latest = runtime.latest_command();
      double alt_m = 0.0;
      {
        std::lock_guard<std::mutex> lock(vehicle_mutex);
        alt_m = -vehicle.p_world_ned_m.z();
      }
      std::printf("%6d %-9s %5d %6.2f %7llu %7llu %6.2fms %6.2fms %6.2fms %9llu %s\n", second,
                  to_string(latest.state), latest.gates_passed, alt_m,
                  static_cast<unsigned long long>(s.ticks), static_cast<unsigned long long>(s.frames.dropped),
                  ms(s.end_to_end.p50()), ms(s.end_to_end.p99()), ms(s.end_to_end.max()),
                  static_cast<unsigned long long>(s.failsafe_engagements),
                  to_string(static_cast<CommandSource>(last_source.load())));
      std::fflush(stdout);
      if (second >= opt.seconds || latest.state == RaceState::done) break;
    }
    quit.store(true);
    camera.join();
    control.join();
    runtime.stop();

    const RuntimeStats s = runtime.stats();
    const BudgetMonitor& m = runtime.race_tick().budget_monitor();
    std::printf(
        "\nend to end (capture -> command published), %llu ticks: p50 %.2f ms, p99 %.2f ms, max %.2f ms "
        "(budget %.0f ms, %llu over)\n",
        static_cast<unsigned long long>(s.ticks), ms(s.end_to_end.p50()), ms(s.end_to_end.p99()),
        ms(s.end_to_end.max()), ms(s.end_to_end_budget_s),
        static_cast<unsigned long long>(s.end_to_end_overruns));
    std::printf(
        "frames: %llu pushed, %llu ticked, %llu dropped stale; IMU: %llu pushed, %llu overflowed\n",
        static_cast<unsigned long long>(s.frames.published),
        static_cast<unsigned long long>(s.frames.consumed), static_cast<unsigned long long>(s.frames.dropped),
        static_cast<unsigned long long>(s.imu_pushed), static_cast<unsigned long long>(s.imu_overflows));
    std::printf("failsafe: %llu engagements, %llu releases; gates passed %d of %d, final state %s\n",
                static_cast<unsigned long long>(s.failsafe_engagements),
                static_cast<unsigned long long>(s.failsafe_releases), runtime.race_tick().gates_passed(),
                track.gate_count_total(), to_string(runtime.race_tick().state()));
    std::printf("\n%-11s %7s %9s %9s %9s %9s %8s\n", "stage", "count", "p50_us", "p99_us", "max_us",
                "budget_us", "overruns");
    for (std::size_t i = 0; i < stage_count; ++i) {
      const StageStats st = m.stats(static_cast<Stage>(i));
      std::printf("%-11s %7llu %9.1f %9.1f %9.1f %9.0f %8llu\n", stage_names[i],
                  static_cast<unsigned long long>(st.count), 1e6 * st.p50_s, 1e6 * st.p99_s, 1e6 * st.max_s,
                  1e6 * st.budget_s, static_cast<unsigned long long>(st.overruns));
    }
    if (!opt.json_path.empty()) {
      std::ofstream out(opt.json_path);
      if (!out) throw std::runtime_error("host_loop: cannot write " + opt.json_path);
      out << nlohmann::json(s).dump(2) << "\n";
      std::printf("\nwrote %s\n", opt.json_path.c_str());
    }
    (void)last_thrust.load();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
