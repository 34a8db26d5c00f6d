#include "budget_suite.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/runtime/budget_monitor_json.hpp"
#include "racetick/sim/point_mass_bound.hpp"

namespace racetick::bench {

using json = nlohmann::json;

Variant reference_variant(const Setup& su) {
  using PidTick = harness::VisionRaceTick<PidPilot>;
  return {"colour 0.5 + SAMD + PID (reference)", "total", [&su](const Scene& s, VariantResult& r) {
            auto t = std::make_unique<PidTick>(su.tick_config, ColorGateDetector{}, GateCornerModel{},
                                               SquarePnpSolver{}, IgppFuser{}, PidPilot(su.pilot),
                                               SamdDepthRefiner{});
            run_scene(s, *t, r);
          }};
}

void print_scene_table(const std::vector<Scene>& scenes, const VariantResult& ref) {
  std::printf("%-9s %5s %8s %6s %7s %6s %8s %8s %8s  %s\n", "scene", "ticks", "detected", "posed", "refined",
              "cmd", "p50_us", "p99_us", "max_us", "states (ticks)");
  for (const Scene& s : scenes) {
    const int n = ref.ticks.at(s.name);
    const LatencyHistogram& h = ref.scenes.at(s.name).histogram(Stage::total);
    std::string states;
    for (const auto& [st, c] : ref.states.at(s.name)) states += st + ":" + std::to_string(c) + " ";
    auto pct = [n](const std::map<std::string, int>& m, const std::string& k) {
      return 100.0 * m.at(k) / std::max(1, n);
    };
    std::printf("%-9s %5d %7.0f%% %5.0f%% %6.0f%% %5.0f%% %8.1f %8.1f %8.1f  %s\n", s.name.c_str(), n,
                pct(ref.detected, s.name), pct(ref.posed, s.name), pct(ref.refined, s.name),
                pct(ref.controller_ran, s.name), us(h.p50()), us(h.p99()), us(h.max()), states.c_str());
  }
}

double target_of(std::size_t stage, const BudgetMonitor& m) {
  return static_cast<Stage>(stage) == Stage::total ? 1e-3 : 0.1 * m.budget_of(static_cast<Stage>(stage));
}

void print_stage_table(const BudgetMonitor& m) {
  std::printf("%-10s %6s %8s %8s %8s %9s %7s %9s %6s %8s\n", "stage", "runs", "p50_us", "p99_us", "max_us",
              "budget_us", "p99/bud", "target_us", "met", "overruns");
  for (std::size_t i = 0; i < stage_count; ++i) {
    const StageStats st = m.stats(static_cast<Stage>(i));
    const double target = target_of(i, m);
    std::printf("%-10s %6llu %8.1f %8.1f %8.1f %9.0f %7.3f %9.0f %6s %8llu\n", stage_names[i],
                static_cast<unsigned long long>(st.count), us(st.p50_s), us(st.p99_s), us(st.max_s),
                us(st.budget_s), st.budget_s > 0.0 ? st.p99_s / st.budget_s : 0.0, us(target),
                st.count == 0 ? "n/a" : (st.p99_s <= target ? "yes" : "NO"),
                static_cast<unsigned long long>(st.overruns));
  }
}

BudgetCheck check_budgets(const BudgetMonitor& ref) {
  BudgetCheck c;
  json& failures = c.failures;
  json& target_misses = c.target_misses;
  json& targets = c.targets;
  std::printf("\n");
  for (std::size_t i = 0; i < stage_count; ++i) {
    const StageStats st = ref.stats(static_cast<Stage>(i));
    if (st.count == 0) continue;
    if (st.p99_s > st.budget_s) {
      char line[160];
      std::snprintf(line, sizeof(line), "%s: p99 %.1f us > budget %.0f us", stage_names[i], us(st.p99_s),
                    us(st.budget_s));
      failures.push_back(line);
    }
    const double target = target_of(i, ref);
    const bool met = st.p99_s <= target;
    targets[stage_names[i]] = {{"p99_s", st.p99_s}, {"target_s", target}, {"met", met}};
    if (!met) target_misses.push_back(stage_names[i]);
  }
  std::printf("budget check (every stage p99 <= its seed budget): %s\n", failures.empty() ? "pass" : "FAIL");
  for (const auto& f : failures) std::printf("  over budget: %s\n", f.get<std::string>().c_str());
  const StageStats total = ref.stats(Stage::total);
  std::printf("target: full tick p99 <= 1 ms: %s (%.1f us)\n", total.p99_s <= 1e-3 ? "met" : "MISSED",
              us(total.p99_s));
  std::printf("target: every stage p99 <= budget/10: %s", target_misses.empty() ? "met\n" : "MISSED by");
  for (const auto& m : target_misses) {
    if (m.get<std::string>() != "total") std::printf(" %s", m.get<std::string>().c_str());
  }
  if (!target_misses.empty()) std::printf("\n");
  return c;
}

json variant_json(const VariantResult& r, const VariantResult& ref, const std::vector<Scene>& scenes) {
  json jv = budget_monitor_json(r.all);
  jv["name"] = r.name;
  jv["differs"] = r.differs;
  jv["cold_first_tick"] = histogram_summary_json(r.cold_first_tick);
  const double p0 = ref.all.histogram(Stage::total).p99();
  jv["total_p99_ratio"] = p0 > 0.0 ? r.all.histogram(Stage::total).p99() / p0 : 0.0;
  json js = json::object();
  for (const Scene& s : scenes) {
    json x = budget_monitor_json(r.scenes.at(s.name));
    const double n = std::max(1, r.ticks.at(s.name));
    x["range_m"] = s.range_m;
    x["look"] = s.look == sim::Look::vq1 ? "vq1" : "vq2";
    x["detected_rate"] = r.detected.at(s.name) / n;
    x["posed_rate"] = r.posed.at(s.name) / n;
    x["refined_rate"] = r.refined.at(s.name) / n;
    x["controller_rate"] = r.controller_ran.at(s.name) / n;
    x["states"] = r.states.at(s.name);
    js[s.name] = x;
  }
  jv["scenes"] = js;
  return jv;
}

}  // namespace racetick::bench
