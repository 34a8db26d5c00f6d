// BudgetMonitor: per-stage latency histograms and deadline-overrun counters for RaceTick, against
// the seed's stage budgets (core/stage.hpp) or configured ones. LatencyHistogram is fixed-size
// (log-spaced bins, 1 us .. 100 ms), so recording is allocation-free and O(1) on the hot path.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "racetick/core/stage.hpp"

namespace racetick {

/// Latency histogram with log-spaced bins: 20 bins per decade from 1 us to 100 ms (each bin is
/// 12.2 % wide, which bounds the relative error of a quantile), plus an underflow bin [0, 1 us)
/// and an overflow bin [100 ms, inf). Count, sum, min and max are exact. Negative or non-finite
/// samples are not binned; they are counted in invalid().
class LatencyHistogram {
 public:
  static constexpr double min_s = 1e-6;
  static constexpr double max_s = 0.1;
  static constexpr int bins_per_decade = 20;
  static constexpr int decades = 5;  ///< log10(max_s / min_s)
  static constexpr std::size_t log_bins = static_cast<std::size_t>(bins_per_decade * decades);
  /// [0] underflow, [1 .. log_bins] log bins, [log_bins + 1] overflow.
  static constexpr std::size_t bin_count = log_bins + 2;

  void record(double seconds) noexcept {
    if (!std::isfinite(seconds) || seconds < 0.0) {
      ++invalid_;
      return;
    }
    ++counts_[bin_index(seconds)];
    ++count_;
    sum_s_ += seconds;
    min_s_ = std::min(min_s_, seconds);
    max_s_ = std::max(max_s_, seconds);
  }

  void reset() noexcept { *this = LatencyHistogram{}; }

  /// Adds another histogram's samples (same bin layout by construction).
  void merge(const LatencyHistogram& other) noexcept {
    for (std::size_t i = 0; i < bin_count; ++i) counts_[i] += other.counts_[i];
    count_ += other.count_;
    invalid_ += other.invalid_;
    sum_s_ += other.sum_s_;
    min_s_ = std::min(min_s_, other.min_s_);
    max_s_ = std::max(max_s_, other.max_s_);
  }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::uint64_t invalid() const noexcept { return invalid_; }
  [[nodiscard]] double sum_s() const noexcept { return sum_s_; }
  [[nodiscard]] double mean_s() const noexcept {
    return count_ == 0 ? 0.0 : sum_s_ / static_cast<double>(count_);
  }
  /// Exact extremes; 0 when empty.
  [[nodiscard]] double min() const noexcept { return count_ == 0 ? 0.0 : min_s_; }
  [[nodiscard]] double max() const noexcept { return count_ == 0 ? 0.0 : max_s_; }
  [[nodiscard]] const std::array<std::uint64_t, bin_count>& counts() const noexcept { return counts_; }

  /// Lower edge of bin i (seconds); bin 0 starts at 0.
  [[nodiscard]] static double bin_lower_s(std::size_t i) noexcept {
    if (i == 0) return 0.0;
    if (i > log_bins) return max_s;
    return min_s * std::pow(10.0, static_cast<double>(i - 1) / bins_per_decade);
  }
  /// Upper edge of bin i (seconds); the overflow bin ends at +inf.
  [[nodiscard]] static double bin_upper_s(std::size_t i) noexcept {
    if (i > log_bins) return std::numeric_limits<double>::infinity();
    return bin_lower_s(i + 1);
  }

  [[nodiscard]] static std::size_t bin_index(double seconds) noexcept {
    if (!(seconds >= min_s)) return 0;
    if (seconds >= max_s) return log_bins + 1;
    const double position = std::log10(seconds / min_s) * bins_per_decade;
    const auto i = static_cast<std::size_t>(std::max(0.0, std::floor(position)));
    return 1 + std::min(i, log_bins - 1);
  }

  /// The q-quantile (q in [0, 1]) in seconds: the bin holding the ceil(q * count)-th smallest
  /// sample, interpolated geometrically inside it (linearly in the under- and overflow bins) and
  /// clamped to the exact [min, max]. q = 1 is the exact max. 0 when empty.
  [[nodiscard]] double quantile(double q) const noexcept {
    if (count_ == 0) return 0.0;
    if (!(q > 0.0)) return min();
    if (q >= 1.0) return max();
    const double n = static_cast<double>(count_);
    const double rank = std::max(1.0, std::ceil(q * n));
    double below = 0.0;
    for (std::size_t i = 0; i < bin_count; ++i) {
      const double in_bin = static_cast<double>(counts_[i]);
      if (in_bin == 0.0 || below + in_bin < rank) {
        below += in_bin;
        continue;
      }
      const double fraction = (rank - below) / in_bin;  // (0, 1]
      double value;
      if (i == 0) {
        value = min_s_ + fraction * (std::min(max_s_, min_s) - min_s_);
      } else if (i > log_bins) {
        value = max_s + fraction * (max_s_ - max_s);
      } else {
        const double lo = bin_lower_s(i);
        value = lo * std::pow(bin_upper_s(i) / lo, fraction);
      }
      return std::clamp(value, min_s_, max_s_);
    }
    return max();
  }
  [[nodiscard]] double p50() const noexcept { return quantile(0.50); }
  [[nodiscard]] double p99() const noexcept { return quantile(0.99); }

 private:
  std::array<std::uint64_t, bin_count> counts_{};
  std::uint64_t count_ = 0;
  std::uint64_t invalid_ = 0;
  double sum_s_ = 0.0;
  double min_s_ = std::numeric_limits<double>::infinity();
  double max_s_ = 0.0;
};

/// One stage's figures, seconds.
struct StageStats {
  std::uint64_t count = 0;     ///< ticks in which the stage ran
  std::uint64_t overruns = 0;  ///< of those, ticks where it took longer than its budget
  double budget_s = 0.0;
  double p50_s = 0.0;
  double p99_s = 0.0;
  double max_s = 0.0;
  double mean_s = 0.0;
};

/// Per-stage histograms and overrun counters. RaceTick records every tick's StageTimes at the end
/// of tick(); a stage that did not run that tick (no target: no keypoints, no PnP) is not
/// recorded. Not thread-safe: the thread that ticks owns it; the async runtime hands the host
/// snapshots (copies).
class BudgetMonitor {
 public:
  using Budgets = std::array<double, stage_count>;

  BudgetMonitor() noexcept = default;  ///< the seed's budgets
  explicit BudgetMonitor(const Budgets& budgets_s) noexcept : budgets_s_(budgets_s) {}

  /// Records each stage that ran in one tick and counts the tick.
  void record(const StageTimes& times) noexcept {
    ++ticks_;
    for (std::size_t i = 0; i < stage_count; ++i) {
      if (times.ran[i]) record(static_cast<Stage>(i), times.seconds[i]);
    }
  }

  /// Records one stage's time.
  void record(Stage s, double seconds) noexcept {
    const auto i = static_cast<std::size_t>(s);
    histograms_[i].record(seconds);
    // A budget <= 0 (or NaN) disables the overrun counter for that stage.
    if (budgets_s_[i] > 0.0 && std::isfinite(seconds) && seconds > budgets_s_[i]) ++overruns_[i];
  }

  /// A budget <= 0 disables the overrun counter of that stage.
  void set_budget(Stage s, double seconds) noexcept { budgets_s_[static_cast<std::size_t>(s)] = seconds; }
  void set_budgets(const Budgets& budgets_s) noexcept { budgets_s_ = budgets_s; }
  [[nodiscard]] double budget_of(Stage s) const noexcept { return budgets_s_[static_cast<std::size_t>(s)]; }
  [[nodiscard]] const Budgets& budgets() const noexcept { return budgets_s_; }

  [[nodiscard]] std::uint64_t ticks() const noexcept { return ticks_; }
  [[nodiscard]] std::uint64_t overruns(Stage s) const noexcept {
    return overruns_[static_cast<std::size_t>(s)];
  }
  [[nodiscard]] const LatencyHistogram& histogram(Stage s) const noexcept {
    return histograms_[static_cast<std::size_t>(s)];
  }

  [[nodiscard]] StageStats stats(Stage s) const noexcept {
    const LatencyHistogram& h = histogram(s);
    return StageStats{h.count(), overruns(s), budget_of(s), h.p50(), h.p99(), h.max(), h.mean_s()};
  }

  /// Adds another monitor's samples, overruns and ticks (e.g. several runs). The overruns were
  /// counted against the other monitor's budgets.
  void merge(const BudgetMonitor& other) noexcept {
    for (std::size_t i = 0; i < stage_count; ++i) {
      histograms_[i].merge(other.histograms_[i]);
      overruns_[i] += other.overruns_[i];
    }
    ticks_ += other.ticks_;
  }

  /// Forgets every sample and counter; keeps the budgets.
  void reset() noexcept {
    for (auto& h : histograms_) h.reset();
    overruns_.fill(0);
    ticks_ = 0;
  }

 private:
  Budgets budgets_s_ = stage_budgets_s;
  std::array<LatencyHistogram, stage_count> histograms_{};
  std::array<std::uint64_t, stage_count> overruns_{};
  std::uint64_t ticks_ = 0;
};

}  // namespace racetick
