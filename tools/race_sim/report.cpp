#include "report.hpp"

#include <algorithm>
#include <cstdio>
#include <numbers>

#include "options.hpp"
#include "racetick/planning/min_time_reference.hpp"
#include "racetick/sim/point_mass_limits.hpp"

namespace racetick::race_sim {

void print_result(const harness::RaceResult& r, std::uint64_t seed) {
  std::printf("seed %llu: gates %d/%d (state machine %d), collisions %d, ",
              static_cast<unsigned long long>(seed), r.gates_passed, r.gates_total, r.state_machine_passes,
              r.collisions);
  if (r.finished) {
    std::printf("race %.2f s (lap %.2f s)", r.race_time_s, r.lap_time_s);
  } else {
    std::printf("not finished%s", r.timed_out ? " (timeout)" : "");
  }
  std::printf(", %s\n", r.success ? "SUCCESS" : "FAIL");
  if (r.estimate) {
    const harness::EstimateErrorSummary& e = *r.estimate;
    std::printf(
        "  estimator error over %zu ticks: attitude p50 %.2f / p95 %.2f / max %.2f deg, position p50 %.3f / "
        "p95 "
        "%.3f / max %.3f m, velocity p50 %.3f / p95 %.3f / max %.3f m/s; %lld repeated frames dropped\n",
        e.ticks, e.attitude_rad.median * 180.0 / std::numbers::pi,
        e.attitude_rad.p95 * 180.0 / std::numbers::pi, e.attitude_rad.max * 180.0 / std::numbers::pi,
        e.position_m.median, e.position_m.p95, e.position_m.max, e.velocity_mps.median, e.velocity_mps.p95,
        e.velocity_mps.max, static_cast<long long>(r.frames_repeated));
  }
}

void print_states(const harness::RaceResult& r) {
  std::printf("states:");
  for (RaceState s : r.state_sequence) std::printf(" %s", to_string(s));
  std::printf("\n");
}

void print_latency(const harness::RaceResult& r) {
  std::printf("%-11s %8s %10s %10s %10s %10s\n", "stage", "samples", "p50 ms", "p99 ms", "max ms",
              "budget ms");
  for (std::size_t s = 0; s < stage_count; ++s) {
    const auto& l = r.latency[s];
    if (l.count == 0) continue;
    std::printf("%-11s %8llu %10.3f %10.3f %10.3f %10.3f\n", stage_names[s],
                static_cast<unsigned long long>(l.count), l.p50_s * 1e3, l.p99_s * 1e3, l.max_s * 1e3,
                l.budget_s * 1e3);
  }
}

bool print_log_report(const LogReport& r) {
  const LogCounters& c = r.counters;
  std::printf("run log: %s\n", r.dir.c_str());
  std::printf(
      "  logger: %llu ticks -> %llu lines (%llu write errors), %llu ticks dropped, %llu rejected; frames: "
      "%llu submitted, %llu PNG, %llu spooled raw (%llu converted to PNG), %llu dropped; %llu dropout "
      "records; queue high-water %llu, frame buffers high-water %llu/%llu; paused %.2f s for the "
      "logger, shutdown %.2f s\n",
      static_cast<unsigned long long>(r.ticks), static_cast<unsigned long long>(c.lines_written),
      static_cast<unsigned long long>(c.line_write_errors), static_cast<unsigned long long>(c.ticks_dropped),
      static_cast<unsigned long long>(r.ticks_rejected), static_cast<unsigned long long>(c.frames_submitted),
      static_cast<unsigned long long>(c.frames_png), static_cast<unsigned long long>(c.frames_spooled),
      static_cast<unsigned long long>(c.frames_converted), static_cast<unsigned long long>(c.frames_dropped),
      static_cast<unsigned long long>(c.dropout_records), static_cast<unsigned long long>(c.queue_high_water),
      static_cast<unsigned long long>(c.frame_buffers_high_water),
      static_cast<unsigned long long>(c.frame_buffers), r.waited_s, r.shutdown_s);
  const bool complete = c.lines_written == static_cast<std::uint64_t>(r.ticks) && c.ticks_dropped == 0 &&
                        c.frames_dropped == 0 && c.line_write_errors == 0 && r.extras_truncated == 0 &&
                        c.extras_dropped == 0;
  if (!complete) {
    std::printf(
        "  WARNING: the log is not complete: %lld of %lld ticks have no line, %llu frames were not written, "
        "%llu truth extras did not fit (every gap is a dropout record in ticks.jsonl)\n",
        static_cast<long long>(r.ticks) - static_cast<long long>(c.lines_written),
        static_cast<long long>(r.ticks), static_cast<unsigned long long>(c.frames_dropped),
        static_cast<unsigned long long>(r.extras_truncated + c.extras_dropped));
  }
  return complete;
}

void print_seeds_summary(const Options& o, const sim::Track& track, int successes,
                         std::vector<double> lap_times_s, const sim::QuadConfig& quad,
                         const TrajectoryPilotConfig* pilot) {
  std::sort(lap_times_s.begin(), lap_times_s.end());
  const double median = lap_times_s.empty() ? -1.0 : lap_times_s[lap_times_s.size() / 2];
  const sim::PointMassBound b = sim::point_mass_bound(track, quad);
  const double bound_lap = b.t_min_s / std::max(1, track.laps);
  std::printf(
      "track %s, controller %s, look %s, telemetry %s, pipeline %s%s: success %d/%d, median lap %.2f s, "
      "point-mass "
      "bound %.2f s/lap (L %.1f m/lap, v_max %.1f m/s, a_max %.1f m/s^2), ratio %.2f\n",
      track.name.c_str(), o.controller.c_str(), o.look.c_str(), o.telemetry_or_look().c_str(),
      o.pipeline.c_str(), o.map ? " + map prior" : "", successes, o.seeds, median, bound_lap,
      b.path_length_m / std::max(1, track.laps), b.v_max_mps, b.a_max_mps2,
      median > 0.0 ? median / bound_lap : -1.0);
  const planning::MinTimeReference ref = planning::min_time_reference(track, sim::point_mass_limits(quad));
  std::printf("  time-optimal point-mass reference %.2f s/lap (through the openings, %s), ratio %.2f",
              ref.lap_time_s, ref.complete ? "every gate" : "truncated",
              median > 0.0 ? median / ref.lap_time_s : -1.0);
  if (pilot != nullptr) {
    const planning::MinTimeReference own =
        planning::min_time_reference(track, pilot->limits(), pilot->planner());
    std::printf("; the pilot's own limits and margins, planned over the race %.2f s/lap, ratio %.2f",
                own.lap_time_s, median > 0.0 ? median / own.lap_time_s : -1.0);
  }
  std::printf("\n");
}

}  // namespace racetick::race_sim
