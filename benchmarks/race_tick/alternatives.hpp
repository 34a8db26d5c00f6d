// bench_race_tick's side-by-side alternatives, as ratios to a reference on the same inputs: whole-tick
// variants of the pipeline (policy controller, SAMD off, detection at full scale; interleaved with
// the reference per scene) and stages alone (detector scale, PnP methods, PID vs policy controller).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "budget_suite.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/runtime/budget_monitor.hpp"
#include "scene.hpp"
#include "support/realtime.hpp"

namespace racetick::bench {

/// The whole-tick variants after the reference: policy controller, SAMD off, detection at scale 1.0.
std::vector<Variant> alternative_variants(const Setup& su);

/// Tick and changed-stage p50/p99 of each variant, as ratios to results.front() (the reference).
void print_variant_table(const std::vector<VariantResult>& results);

/// One alternative of an isolated comparison (same inputs, interleaved with the others so load on
/// the shared machine hits all of them alike).
struct Alternative {
  std::string name;
  LatencyHistogram h;
  int runs = 0;
  int ok = 0;            ///< useful outputs (a box on the true gate, a pose, a finite command)
  double err_sum = 0.0;  ///< PnP: sum of |range - true range| (m)
  double rot_err_sum = 0.0;
  int err_n = 0;
};

nlohmann::json alt_json(const Alternative& a, const Alternative& ref);
/// Every alternative of one comparison, ratios to the first.
nlohmann::json alternatives_json(const std::vector<Alternative>& alts);

/// ColorGateDetector at the default half scale vs full resolution; success = a box on the target
/// gate, counted over frames where the target's opening is fully visible (`per_scene`: by scene).
std::vector<Alternative> bench_detector(const std::vector<Scene>& scenes, int reps, nlohmann::json& per_scene,
                                        RtThrottleGuard& guard);
/// PnP methods on the same corners of fully visible targets; accuracy against the renderer's truth.
std::vector<Alternative> bench_pnp(const std::vector<Scene>& scenes, int reps, const Camera& camera,
                                   const GateModel& gate, RtThrottleGuard& guard);
/// PID pilot vs the policy controller on the same truth-fed inputs in APPROACH.
std::vector<Alternative> bench_controllers(const std::vector<Scene>& scenes, int reps, const Camera& camera,
                                           const Setup& su, const std::string& policy_name,
                                           RtThrottleGuard& guard);

void print_alternatives(const char* title, const std::vector<Alternative>& alts, bool with_error);
void print_detector_by_scene(const std::vector<Scene>& scenes, const std::vector<Alternative>& det,
                             const nlohmann::json& per_scene);

}  // namespace racetick::bench
