// bench_planning: per-tick latency (p50 / p99 / max, microseconds) of TrajectoryPilot::compute —
// one replan through the next gates (GateSequencePlanner, warm-started) plus the tracking law — over
// closed-loop flights of the shipped tracks (simulator without rendering, the simulator's gate
// count), and heap allocations per call (operator new is counted; expected 0). Budget p99 <= 500
// us, target <= 100 us (issue 16).
//   build/default/benchmarks/bench_planning [laps_of_each_track]
// Run on an idle machine (taskset -c 1 helps); timings are not asserted anywhere.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/core/command_guard.hpp"
#include "racetick/sim/simulator.hpp"
#include "support/counting_new.hpp"
#include "support/percentiles.hpp"

using namespace racetick;

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3;
  const TrajectoryPilotConfig shipped =
      TrajectoryPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/trajectory_pilot.json");
  // Beside the shipped config, the same without the tube (its path sampling is most of what the
  // planner added in 2026-12): the two rows of a track come from one run on the same flights' states.
  TrajectoryPilotConfig no_tube = shipped;
  no_tube.tube_weight_s_per_m = 0.0;
  std::printf(
      "| track | config | ticks | p50 us | p99 us | max us | allocations/call |\n"
      "|---|---|---|---|---|---|---|\n");
  for (const char* name : {"circuit", "height_turns", "split_s"})
    for (const auto& [label, config] : {std::pair{"shipped", shipped}, std::pair{"tube off", no_tube}}) {
      const TrackMap track = load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json");
      std::vector<double> us;
      long allocs = 0;
      for (int r = 0; r < repeats; ++r) {
        sim::SimConfig sc;
        sc.render_frames = false;
        sc.seed = static_cast<std::uint64_t>(r + 1);
        sim::Simulator simulator(sc, track);
        TrajectoryPilotConfig tc = config;
        tc.vehicle.thrust_accel_max_mps2 = sc.quad.max_thrust_n() / sc.quad.mass_kg;
        TrajectoryPilot pilot(tc, track, sc.limits);
        CommandLimits limits = sc.limits;
        limits.hover_throttle = sc.quad.hover_throttle();
        CommandGuard guard(limits);
        const FusedGate gate;
        const std::optional<GateCorners> corners;
        Command last{};
        const sim::SimStep* s = &simulator.reset();
        us.reserve(us.size() + 3000);
        for (int k = 0; k < 30 * 40 && !s->finished; ++k) {
          const DroneState d = DroneState::from_telemetry(s->telemetry);
          const ControlInput in{
              s->telemetry,    d,         gate, corners, sc.camera, last, RaceState::approach, true,
              s->gates_passed, 1.0 / 30.0};
          const long a0 = bench::heap_allocations.load();
          const auto t0 = std::chrono::steady_clock::now();
          const Command c = pilot.compute(in);
          const auto t1 = std::chrono::steady_clock::now();
          allocs += bench::heap_allocations.load() - a0;
          us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
          last = guard.apply(c, 1.0 / 30.0);
          s = &simulator.step(last);
        }
      }
      const std::size_t n = us.size();
      const bench::Percentiles p = bench::percentiles(std::move(us));
      std::printf("| %s | %s | %zu | %.1f | %.1f | %.1f | %.3f |\n", name, label, n, p.p50, p.p99, p.max,
                  static_cast<double>(allocs) / static_cast<double>(n));
    }
  return 0;
}
