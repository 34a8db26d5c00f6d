// The stages of one tick, their seed budgets, and the per-tick timing record.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace racetick {

enum class Stage : std::uint8_t {
  detector = 0,
  keypoints,
  pnp,
  samd,
  igpp,
  state,
  controller,
  log,
  total,
};
inline constexpr std::size_t stage_count = 9;

inline constexpr std::array<const char*, stage_count> stage_names{
    "detector", "keypoints", "pnp", "samd", "igpp", "state", "controller", "log", "total"};

/// The seed design's per-stage budgets (docs/architecture.md), seconds.
inline constexpr std::array<double, stage_count> stage_budgets_s{5e-3,   3e-3,   0.5e-3, 0.6e-3, 0.1e-3,
                                                                 0.1e-3, 0.5e-3, 0.2e-3, 10e-3};

inline constexpr const char* to_string(Stage s) noexcept {
  return stage_names[static_cast<std::size_t>(s)];
}
inline constexpr double budget_s(Stage s) noexcept {
  return stage_budgets_s[static_cast<std::size_t>(s)];
}

/// Wall time spent in each stage of one tick, seconds. A stage that did not run this tick is 0.
struct StageTimes {
  std::array<double, stage_count> seconds{};
  std::array<bool, stage_count> ran{};

  [[nodiscard]] double operator[](Stage s) const noexcept { return seconds[static_cast<std::size_t>(s)]; }
  void set(Stage s, double t) noexcept {
    seconds[static_cast<std::size_t>(s)] = t;
    ran[static_cast<std::size_t>(s)] = true;
  }
};

}  // namespace racetick
