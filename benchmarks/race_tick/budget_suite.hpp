// bench_race_tick's per-stage budget suite: the vision race's pipeline (harness::VisionRaceTick: colour
// detector, corner model, square PnP, SAMD, IGPP, PID pilot) run over every scene on fresh RaceTicks,
// its BudgetMonitor figures per scene and per stage against the seed budgets, and the check of the
// budgets and of the targets (total p99 <= 1 ms, every stage p99 <= a tenth of its budget).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/runtime/budget_monitor.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "scene.hpp"

namespace racetick::bench {

inline double us(double s) {
  return 1e6 * s;
}

/// One pipeline variant over all scenes: RaceTick's own BudgetMonitor per scene, outcome counts.
struct VariantResult {
  std::string name;
  std::string differs;  ///< the stage this variant changes (for the ratio table)
  BudgetMonitor all;
  std::map<std::string, BudgetMonitor> scenes;
  /// By look ("vq1", "vq2"): the headline keeps them apart, because the colour detector finds no
  /// gate in the vq2 look and its ticks skip every stage after detection (cheap, and not the race).
  std::map<std::string, BudgetMonitor> looks;
  LatencyHistogram cold_first_tick;  ///< the first tick of each fresh RaceTick (warm-up; not in `all`)
  std::map<std::string, int> ticks, detected, posed, refined, controller_ran;
  std::map<std::string, std::map<std::string, int>> states;
};

/// Runs one scene on a fresh RaceTick: the first tick warms up (buffers are sized on first use; the
/// hot path does not allocate after that) and is kept apart; the rest feeds the variant's figures.
template <class TickT>
void run_scene(const Scene& s, TickT& tick, VariantResult& r) {
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    TickInput in;
    in.frame = view_of(s.frames[k], static_cast<std::int64_t>(k), s.telemetry[k].t_s);
    in.telemetry = s.telemetry[k];
    in.imu_since_last_frame = s.imu[k];
    const TickRecord rec = tick.tick(in);
    if (k == 0) {
      r.cold_first_tick.record(rec.times[Stage::total]);
      tick.budget_monitor().reset();
      continue;
    }
    ++r.ticks[s.name];
    r.detected[s.name] += rec.target_index ? 1 : 0;
    r.posed[s.name] += rec.pnp_pose ? 1 : 0;
    r.refined[s.name] += rec.depth_refined ? 1 : 0;
    r.controller_ran[s.name] += rec.times.ran[static_cast<std::size_t>(Stage::controller)] ? 1 : 0;
    ++r.states[s.name][to_string(rec.state)];
  }
  r.all.merge(tick.budget_monitor());
  r.scenes[s.name].merge(tick.budget_monitor());
  r.looks[s.look == sim::Look::vq1 ? "vq1" : "vq2"].merge(tick.budget_monitor());
}

/// What every pipeline variant is built from: the vision race's configuration, PID gains, policy.
struct Setup {
  RaceTickConfig tick_config;
  PidPilotConfig pilot;
  PolicyControllerConfig policy_config;
  MlpWeights policy_weights;
};

/// A variant: a name, the stage it changes, and how to run one scene on a fresh RaceTick of it.
struct Variant {
  std::string name;
  std::string differs;
  std::function<void(const Scene&, VariantResult&)> run;
};

/// The reference pipeline: colour detector at half scale, SAMD, PID pilot (differs: "total").
Variant reference_variant(const Setup& su);

/// Per scene: ticks, how often each stage found something, tick p50/p99/max, the states.
void print_scene_table(const std::vector<Scene>& scenes, const VariantResult& ref);

/// The target of a stage: a tenth of its budget; 1 ms for the whole tick.
double target_of(std::size_t stage, const BudgetMonitor& m);

void print_stage_table(const BudgetMonitor& m);

/// The budget check and the targets of the reference pipeline (printed as they are evaluated).
struct BudgetCheck {
  nlohmann::json failures = nlohmann::json::array();       ///< "stage: p99 .. us > budget .. us"
  nlohmann::json target_misses = nlohmann::json::array();  ///< stage names
  nlohmann::json targets = nlohmann::json::object();       ///< per stage: p99_s, target_s, met
};
BudgetCheck check_budgets(const BudgetMonitor& ref);

/// A variant's figures: its BudgetMonitor, the ratio to the reference, and per scene the rates.
nlohmann::json variant_json(const VariantResult& r, const VariantResult& ref,
                            const std::vector<Scene>& scenes);

}  // namespace racetick::bench
