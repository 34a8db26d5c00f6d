// JSON for the async runtime's figures (nlohmann::json, by ADL: `json j = runtime.stats();`), for
// the log's run summary and the examples. Seconds throughout (suffix _s).
#pragma once

#include <nlohmann/json.hpp>

#include "racetick/runtime/async_runtime.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"

namespace racetick {

inline void to_json(nlohmann::json& j, const FrameMailboxCounters& c) {
  j = nlohmann::json{
      {"published", c.published}, {"consumed", c.consumed}, {"dropped", c.dropped}, {"rejected", c.rejected}};
}

/// {"ticks", "frames": {...}, "imu": {...}, "failsafe": {...}, "end_to_end": {count, p50_s, ...,
///  budget_s, overruns}, "frame_wait": {...}, "tick": {...}, "budget": <BudgetMonitor>}
inline void to_json(nlohmann::json& j, const RuntimeStats& s) {
  nlohmann::json e2e = histogram_summary_json(s.end_to_end);
  e2e["budget_s"] = s.end_to_end_budget_s;
  e2e["overruns"] = s.end_to_end_overruns;
  j = nlohmann::json{
      {"ticks", s.ticks},
      {"frames", s.frames},
      {"imu", {{"pushed", s.imu_pushed}, {"overflows", s.imu_overflows}}},
      {"failsafe", {{"engagements", s.failsafe_engagements}, {"releases", s.failsafe_releases}}},
      {"end_to_end", std::move(e2e)},
      {"frame_wait", histogram_summary_json(s.frame_wait)},
      {"tick", histogram_summary_json(s.tick)},
      {"budget", budget_monitor_json(s.budget)}};
}

}  // namespace racetick
