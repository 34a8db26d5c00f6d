// JSON for the budget monitor and latency histograms (nlohmann::json, found by ADL: `json j = monitor;`).
// Kept out of budget_monitor.hpp so RaceTick and the light core do not pull nlohmann in. Seconds
// throughout (SI, suffix _s). The log writes this into its run summary; the benchmarks use it too.
#pragma once

#include <nlohmann/json.hpp>

#include "racetick/runtime/budget_monitor.hpp"

namespace racetick {

/// Summary of one histogram: count, p50, p99, max, mean, min (seconds).
inline nlohmann::json histogram_summary_json(const LatencyHistogram& h) {
  return nlohmann::json{{"count", h.count()}, {"p50_s", h.p50()},     {"p99_s", h.p99()},
                        {"max_s", h.max()},   {"mean_s", h.mean_s()}, {"min_s", h.min()}};
}

/// The full histogram, for offline merging: bin layout and counts (index 0 underflow, last overflow).
inline nlohmann::json histogram_bins_json(const LatencyHistogram& h) {
  return nlohmann::json{{"bin_min_s", LatencyHistogram::min_s},
                        {"bin_max_s", LatencyHistogram::max_s},
                        {"bins_per_decade", LatencyHistogram::bins_per_decade},
                        {"counts", h.counts()}};
}

inline void to_json(nlohmann::json& j, const LatencyHistogram& h) {
  j = histogram_summary_json(h);
}

inline void to_json(nlohmann::json& j, const StageStats& s) {
  j = nlohmann::json{{"count", s.count},  {"overruns", s.overruns}, {"budget_s", s.budget_s},
                     {"p50_s", s.p50_s},  {"p99_s", s.p99_s},       {"max_s", s.max_s},
                     {"mean_s", s.mean_s}};
}

/// {"ticks": N, "stages": {"detector": {count, overruns, budget_s, p50_s, p99_s, max_s, mean_s}, ...}}
/// With include_bins, each stage also carries its "bins" (histogram_bins_json).
inline nlohmann::json budget_monitor_json(const BudgetMonitor& m, bool include_bins = false) {
  nlohmann::json stages = nlohmann::json::object();
  for (std::size_t i = 0; i < stage_count; ++i) {
    const auto s = static_cast<Stage>(i);
    nlohmann::json js = m.stats(s);
    if (include_bins) js["bins"] = histogram_bins_json(m.histogram(s));
    stages[to_string(s)] = std::move(js);
  }
  return nlohmann::json{{"ticks", m.ticks()}, {"stages", std::move(stages)}};
}

inline void to_json(nlohmann::json& j, const BudgetMonitor& m) {
  j = budget_monitor_json(m);
}

}  // namespace racetick
