// host_loop: end to end in real time: a complete host around racetick::AsyncRuntime, flying
// racetick::sim through the vision race's pipeline (harness::VisionRaceTick: rendered frame -> colour
// detector -> corner model -> square PnP -> SAMD -> IGPP -> state machine -> PID pilot). Host threads as on a
// real vehicle: a 500 Hz control loop (runtime.command_at(t), mapped to SET_ATTITUDE_TARGET fields
// as a flight-stack link would send them), a 30 Hz camera + vehicle thread (sim::Simulator: flight
// controller, dynamics, IMU, renderer; it pushes the IMU samples and the frame), and the main thread
// printing figures once a second; the runtime adds its worker thread.
// It prints end-to-end latency (frame capture -> command published) against the seed's 50 ms
// sensorimotor budget, stale-frame drops and failsafe engagements; --stall-at S freezes the camera
// for --stall-for seconds (the vehicle keeps flying) to show the failsafe engage and release.
//
//   host_loop [--seconds 20] [--track circuit] [--look vq1|vq2] [--seed 1]
//             [--stall-at 6 --stall-for 0.6] [--rt] [--json out.json]
// --rt runs every thread at SCHED_FIFO priority 10 (root or CAP_SYS_NICE), as a flight computer
// would run its race loop; they sleep most of the time, so the kernel's RT throttling never bites.
//
// The simulator steps one camera period at a time with the command the control loop holds at that
// moment (a zero-order hold over 33 ms; the simulated flight controller inside runs at 1 kHz). A
// frame is stamped with its exposure time (the simulator's time on the runtime clock) and pushed
// when the simulator has rendered it, so end to end includes the render, standing in for camera
// readout and transfer; the render time is printed apart.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <thread>

#include "racetick/control/attitude_target.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/racetick.hpp"
#include "racetick/runtime/async_runtime.hpp"
#include "racetick/runtime/async_runtime_json.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/sim/track.hpp"
#include "support/options.hpp"
#include "support/realtime.hpp"

namespace {

using namespace racetick;
using Clock = std::chrono::steady_clock;

using HostRaceTick = harness::VisionRaceTick<PidPilot>;

struct Options {
  double seconds = 20.0;
  std::string track = "circuit";
  sim::Look look = sim::Look::vq1;
  std::uint64_t seed = 1;
  double stall_at_s = 6.0;
  double stall_for_s = 0.6;
  std::string json_path;
  bool realtime = false;
};

Options parse(int argc, char** argv) {
  Options o;
  bench::Args args("host_loop", argc, argv);
  while (args.advance()) {
    const std::string a = args.option();
    if (a == "--seconds") {
      o.seconds = args.next_double();
    } else if (a == "--track") {
      o.track = args.next();
    } else if (a == "--look") {
      const std::string l = args.next();
      if (l != "vq1" && l != "vq2")
        throw std::runtime_error("host_loop: --look expects vq1 or vq2, got " + l);
      o.look = l == "vq1" ? sim::Look::vq1 : sim::Look::vq2;
    } else if (a == "--seed") {
      o.seed = static_cast<std::uint64_t>(std::max(0.0, args.next_double()));
    } else if (a == "--stall-at") {
      o.stall_at_s = args.next_double();
    } else if (a == "--stall-for") {
      o.stall_for_s = args.next_double();
    } else if (a == "--rt") {
      o.realtime = true;
    } else if (a == "--json") {
      o.json_path = args.next();
    } else {
      throw std::runtime_error(
          "host_loop: unknown option " + a +
          " (options: --seconds --track --look --seed --stall-at --stall-for --rt --json)");
    }
  }
  return o;
}

double ms(double s) {
  return 1e3 * s;
}

/// What the vehicle thread shares with the others (under a mutex: a few copies per frame).
struct VehicleStatus {
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  double altitude_m = 0.0;
  double speed_mps = 0.0;
  int gates_passed = 0;  ///< the simulator's geometric pass count
  int collisions = 0;
  bool finished = false;
  std::uint64_t frames_pushed = 0;
  std::uint64_t frames_withheld = 0;  ///< camera stall
  std::uint64_t late_steps = 0;       ///< the simulator fell behind real time
};

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options opt = parse(argc, argv);
    const std::string track_file = std::string(RACETICK_DATA_DIR) + "/tracks/" + opt.track + ".json";
    const sim::Track track = racetick::load_track_map(track_file);

    // The vision race's configuration, as race_sim --pipeline vision composes it.
    sim::SimConfig sc;
    sc.seed = opt.seed;
    sc.render.look = opt.look;
    sim::Simulator simulator(sc, track);
    const RaceTickConfig config = harness::race_tick_config_for(simulator);
    PidPilotConfig pilot_config =
        PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
    pilot_config.hover_throttle = simulator.hover_throttle();
    const CommandLimits limits = config.limits;
    const double hover = simulator.hover_throttle();
    const bool vq1_telemetry = opt.look == sim::Look::vq1;  // VQ2 hosts have no position or velocity

    AsyncRuntimeConfig rt_config;
    rt_config.max_width_px = config.camera.intrinsics.width_px;
    rt_config.max_height_px = config.camera.intrinsics.height_px;
    rt_config.failsafe.hover_throttle = hover;
    // The vehicle starts hovering at the start pose: hover until the race loop speaks (a vehicle on
    // the ground would keep the default, zero throttle).
    rt_config.failsafe.before_first_command = Command{hover, 0.0, 0.0, 0.0, CommandMode::angle};
    HostRaceTick race_tick(config, ColorGateDetector{}, GateCornerModel{}, SquarePnpSolver{}, IgppFuser{},
                           PidPilot(pilot_config), SamdDepthRefiner{});
    AsyncRuntime<HostRaceTick> runtime(std::move(race_tick), rt_config);

    std::mutex shared_mutex;
    VehicleStatus status;
    Command fly_command = rt_config.failsafe.before_first_command;  // what the control loop holds
    std::atomic<int> last_source{0};
    std::atomic<bool> quit{false};
    std::atomic<bool> vehicle_done{false};
    LatencyHistogram render_time;  // simulator step + render, vehicle thread only (read after join)
    std::uint64_t control_cycles = 0;
    float last_thrust = 0.0F;

    // Threads created from here on (the runtime's worker, the control loop, the vehicle) inherit it.
    if (opt.realtime) bench::use_sched_fifo("host_loop");
    runtime.start();

    // 500 Hz host control loop: command_at(t) -> the fields of SET_ATTITUDE_TARGET (what a real host
    // copies into its MAVLink message, docs/flight_stack.md) -> held for the vehicle.
    std::thread control([&] {
      const auto period = std::chrono::microseconds(2000);
      auto next = Clock::now();
      while (!quit.load()) {
        const HostCommand hc = runtime.command_at(runtime.now_s());
        {
          std::lock_guard<std::mutex> lock(shared_mutex);
          const AttitudeTarget at = to_attitude_target(hc.command, limits, status.q_wb);
          last_thrust = at.thrust;
          fly_command = hc.command;
          ++control_cycles;
        }
        last_source.store(static_cast<int>(hc.source));
        next += period;
        std::this_thread::sleep_until(next);
      }
    });

    // 30 Hz camera + vehicle: each camera period, at the frame's exposure time, the simulator flies the
    // held command for one period (1 kHz flight controller, dynamics, IMU at 120 Hz), renders the
    // frame; the IMU samples and the frame go to the runtime, stamped on its clock.
    std::thread vehicle([&] {
      const auto wall_t0 = Clock::now();
      const double t0 = runtime.now_s();  // simulator time 0 on the runtime clock
      const auto period = std::chrono::duration<double>(simulator.camera_period_s());
      const sim::SimStep* step = &simulator.reset();
      for (std::int64_t k = 0; !quit.load(); ++k) {
        if (k > 0) {
          const auto due =
              wall_t0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(k));
          if (Clock::now() > due + std::chrono::milliseconds(5)) {
            std::lock_guard<std::mutex> lock(shared_mutex);
            ++status.late_steps;
          }
          std::this_thread::sleep_until(due);
          Command cmd;
          {
            std::lock_guard<std::mutex> lock(shared_mutex);
            cmd = fly_command;
          }
          const auto r0 = Clock::now();
          step = &simulator.step(cmd);
          render_time.record(std::chrono::duration<double>(Clock::now() - r0).count());
        }
        for (ImuSample s : step->imu_since_last_frame) {
          s.t_s += t0;
          runtime.push_imu(s);
        }
        const bool stalled = step->t_s >= opt.stall_at_s && step->t_s < opt.stall_at_s + opt.stall_for_s;
        if (!stalled) {
          Telemetry tel = step->telemetry;
          tel.t_s += t0;
          if (!vq1_telemetry) {
            tel.p_world_ned_m.reset();
            tel.v_world_ned_mps.reset();
          }
          ImageView view = step->view();
          view.t_capture_s = t0 + step->t_s;
          runtime.push_frame(view, tel);
        }
        {
          std::lock_guard<std::mutex> lock(shared_mutex);
          status.q_wb = step->state.q_wb;
          status.altitude_m = -step->state.p_world_ned_m.z();
          status.speed_mps = step->state.v_world_ned_mps.norm();
          status.gates_passed = step->gates_passed;
          status.collisions = step->collisions;
          status.finished = step->finished;
          ++(stalled ? status.frames_withheld : status.frames_pushed);
        }
        if (step->finished) {
          vehicle_done.store(true);
          break;
        }
      }
    });

    std::printf(
        "host_loop: track %s (%d gate passes), look %s, seed %llu, up to %.0f s real time, camera stall at "
        "%.1f s "
        "for %.1f s, %s\npipeline: sim frame -> ColorGateDetector -> GateCornerModel -> SquarePnpSolver -> "
        "SamdDepthRefiner -> IgppFuser -> state machine -> PidPilot (AsyncRuntime worker thread)\n",
        track.name.c_str(), track.gate_count_total(), opt.look == sim::Look::vq1 ? "vq1" : "vq2",
        static_cast<unsigned long long>(opt.seed), opt.seconds, opt.stall_at_s, opt.stall_for_s,
        opt.realtime ? "threads at SCHED_FIFO 10" : "threads at normal priority");
    std::printf("%4s %-9s %5s %5s %6s %6s %6s %7s %8s %8s %8s %8s %-16s\n", "t_s", "state", "gates", "sim_g",
                "alt_m", "v_mps", "ticks", "dropped", "e2e_p50", "e2e_p99", "e2e_max", "failsafe", "source");
    const auto start = Clock::now();
    for (int second = 1;; ++second) {
      std::this_thread::sleep_until(start + std::chrono::seconds(second));
      const RuntimeStats s = runtime.stats();
      const PublishedCommand latest = runtime.latest_command();
      VehicleStatus v;
      {
        std::lock_guard<std::mutex> lock(shared_mutex);
        v = status;
      }
      std::printf("%4d %-9s %5d %5d %6.2f %6.2f %6llu %7llu %6.2fms %6.2fms %6.2fms %8llu %-16s\n", second,
                  to_string(latest.state), latest.gates_passed, v.gates_passed, v.altitude_m, v.speed_mps,
                  static_cast<unsigned long long>(s.ticks), static_cast<unsigned long long>(s.frames.dropped),
                  ms(s.end_to_end.p50()), ms(s.end_to_end.p99()), ms(s.end_to_end.max()),
                  static_cast<unsigned long long>(s.failsafe_engagements),
                  to_string(static_cast<CommandSource>(last_source.load())));
      std::fflush(stdout);
      if (second >= opt.seconds || latest.state == RaceState::done || vehicle_done.load()) break;
    }
    quit.store(true);
    vehicle.join();
    control.join();
    runtime.stop();

    const RuntimeStats s = runtime.stats();
    const BudgetMonitor& m = runtime.race_tick().budget_monitor();
    VehicleStatus v;
    {
      std::lock_guard<std::mutex> lock(shared_mutex);
      v = status;
    }
    const bool e2e_met = s.end_to_end.p99() <= s.end_to_end_budget_s;
    std::printf(
        "\nend to end (frame capture -> command published), %llu ticks: p50 %.2f ms, p99 %.2f ms, max %.2f "
        "ms "
        "against the %.0f ms budget: p99 %s, %llu ticks over\n",
        static_cast<unsigned long long>(s.ticks), ms(s.end_to_end.p50()), ms(s.end_to_end.p99()),
        ms(s.end_to_end.max()), ms(s.end_to_end_budget_s), e2e_met ? "within" : "OVER",
        static_cast<unsigned long long>(s.end_to_end_overruns));
    std::printf(
        "  of which: simulator step + render (camera readout stand-in) p50 %.2f ms, p99 %.2f ms; mailbox "
        "wait "
        "p50 %.2f ms; tick p50 %.2f ms, p99 %.2f ms\n",
        ms(render_time.p50()), ms(render_time.p99()), ms(s.frame_wait.p50()), ms(s.tick.p50()),
        ms(s.tick.p99()));
    std::printf(
        "frames: %llu pushed, %llu withheld (camera stall), %llu ticked, %llu dropped stale; simulator late "
        "%llu times; IMU: %llu pushed, %llu overflowed\n",
        static_cast<unsigned long long>(s.frames.published),
        static_cast<unsigned long long>(v.frames_withheld),
        static_cast<unsigned long long>(s.frames.consumed), static_cast<unsigned long long>(s.frames.dropped),
        static_cast<unsigned long long>(v.late_steps), static_cast<unsigned long long>(s.imu_pushed),
        static_cast<unsigned long long>(s.imu_overflows));
    std::printf("failsafe: %llu engagements, %llu releases; control loop %llu cycles (last thrust %.3f)\n",
                static_cast<unsigned long long>(s.failsafe_engagements),
                static_cast<unsigned long long>(s.failsafe_releases),
                static_cast<unsigned long long>(control_cycles), static_cast<double>(last_thrust));
    std::printf("race: simulator gates passed %d of %d, state machine %d, collisions %d, final state %s%s\n",
                v.gates_passed, track.gate_count_total(), runtime.race_tick().gates_passed(), v.collisions,
                to_string(runtime.race_tick().state()), v.finished ? ", finished" : "");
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
      nlohmann::json j = s;
      j["render_time"] = histogram_summary_json(render_time);
      j["race"] = {{"track", opt.track},
                   {"look", opt.look == sim::Look::vq1 ? "vq1" : "vq2"},
                   {"sim_gates_passed", v.gates_passed},
                   {"state_machine_gates_passed", runtime.race_tick().gates_passed()},
                   {"gates_total", track.gate_count_total()},
                   {"collisions", v.collisions},
                   {"frames_withheld", v.frames_withheld},
                   {"late_steps", v.late_steps}};
      out << j.dump(2) << "\n";
      std::printf("\nwrote %s\n", opt.json_path.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
