#include "racetick/runtime/budget_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "racetick/runtime/budget_monitor_json.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {
// Exact quantile with the histogram's definition: the ceil(q * n)-th smallest sample.
double exact_quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::max(1.0, std::ceil(q * static_cast<double>(v.size()))));
  return v[rank - 1];
}
// One log bin is 10^(1/20) = 1.122 wide: a quantile is within 12.2 % of the exact value.
constexpr double bin_ratio = 1.1221;
}  // namespace

TEST_CASE("histogram bins are log-spaced from 1 us to 100 ms with under- and overflow") {
  using H = LatencyHistogram;
  CHECK(H::bin_index(0.0) == 0);
  CHECK(H::bin_index(0.99e-6) == 0);
  CHECK(H::bin_index(1.0e-6) == 1);
  CHECK(H::bin_index(1.0e-5 * 1.0001) == 1 + H::bins_per_decade);
  CHECK(H::bin_index(0.0999) == H::log_bins);
  CHECK(H::bin_index(0.1) == H::log_bins + 1);
  CHECK(H::bin_index(5.0) == H::log_bins + 1);
  for (std::size_t i = 1; i <= H::log_bins; ++i) {
    CHECK(H::bin_upper_s(i) / H::bin_lower_s(i) == Approx(std::pow(10.0, 0.05)));
    const double mid = std::sqrt(H::bin_lower_s(i) * H::bin_upper_s(i));
    CHECK(H::bin_index(mid) == i);
  }
}

TEST_CASE("percentiles of an evenly spaced 1..10 ms distribution are within one bin") {
  LatencyHistogram h;
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i) {
    const double t = 1e-3 + 9e-3 * i / 999.0;
    h.record(t);
    v.push_back(t);
  }
  CHECK(h.count() == 1000);
  CHECK(h.min() == Approx(1e-3));
  CHECK(h.max() == Approx(10e-3));
  CHECK(h.mean_s() == Approx(5.5e-3));
  for (double q : {0.1, 0.5, 0.9, 0.99}) {
    const double exact = exact_quantile(v, q);
    INFO("q = " << q << " exact " << exact << " histogram " << h.quantile(q));
    CHECK(h.quantile(q) <= exact * bin_ratio);
    CHECK(h.quantile(q) >= exact / bin_ratio);
  }
  CHECK(h.quantile(1.0) == h.max());
  CHECK(h.quantile(0.0) == h.min());
}

TEST_CASE("percentiles of a log-normal latency distribution match the exact ones within one bin") {
  std::mt19937 rng(7);
  std::lognormal_distribution<double> dist(std::log(300e-6), 0.8);  // median 300 us, long tail
  LatencyHistogram h;
  std::vector<double> v;
  for (int i = 0; i < 20000; ++i) {
    const double t = dist(rng);
    h.record(t);
    v.push_back(t);
  }
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = exact_quantile(v, q);
    INFO("q = " << q << " exact " << exact << " histogram " << h.quantile(q));
    CHECK(h.quantile(q) <= exact * bin_ratio);
    CHECK(h.quantile(q) >= exact / bin_ratio);
  }
  CHECK(h.max() == *std::max_element(v.begin(), v.end()));
  // p50 of a log-normal is exp(mu): 300 us.
  CHECK(h.p50() == Approx(300e-6).epsilon(0.15));
}

TEST_CASE("samples beyond 100 ms land in the overflow bin and keep an exact max") {
  LatencyHistogram h;
  for (int i = 0; i < 98; ++i) h.record(1e-3);
  h.record(0.3);
  h.record(0.5);
  CHECK(h.counts()[LatencyHistogram::log_bins + 1] == 2);
  CHECK(h.max() == 0.5);
  CHECK(h.quantile(0.995) >= 0.1);
  CHECK(h.quantile(0.995) <= 0.5);
  CHECK(h.p50() <= 1e-3 * bin_ratio);
}

TEST_CASE("negative and non-finite samples are counted as invalid, not binned") {
  LatencyHistogram h;
  h.record(-1.0);
  h.record(std::numeric_limits<double>::quiet_NaN());
  h.record(std::numeric_limits<double>::infinity());
  h.record(2e-3);
  CHECK(h.count() == 1);
  CHECK(h.invalid() == 3);
  CHECK(h.max() == 2e-3);
}

TEST_CASE("an empty histogram reports zeros, merge adds samples") {
  LatencyHistogram a, b;
  CHECK(a.p99() == 0.0);
  CHECK(a.max() == 0.0);
  a.record(1e-3);
  b.record(4e-3);
  b.record(5e-6);
  a.merge(b);
  CHECK(a.count() == 3);
  CHECK(a.max() == 4e-3);
  CHECK(a.min() == 5e-6);
}

TEST_CASE(
    "the monitor counts overruns per stage against the seed budgets; stages that did not run are skipped") {
  BudgetMonitor m;
  StageTimes t;
  t.set(Stage::detector, 6e-3);  // over its 5 ms budget
  t.set(Stage::pnp, 0.2e-3);     // within 0.5 ms
  t.set(Stage::total, 7e-3);     // within 10 ms
  m.record(t);
  StageTimes u;
  u.set(Stage::detector, 4e-3);
  u.set(Stage::total, 11e-3);  // over
  m.record(u);
  CHECK(m.ticks() == 2);
  CHECK(m.overruns(Stage::detector) == 1);
  CHECK(m.overruns(Stage::pnp) == 0);
  CHECK(m.overruns(Stage::total) == 1);
  CHECK(m.histogram(Stage::detector).count() == 2);
  CHECK(m.histogram(Stage::pnp).count() == 1);
  CHECK(m.histogram(Stage::keypoints).count() == 0);  // never ran
  const StageStats s = m.stats(Stage::detector);
  CHECK(s.budget_s == 5e-3);
  CHECK(s.max_s == 6e-3);
  CHECK(s.count == 2);
}

TEST_CASE("configured budgets replace the seed's, a budget <= 0 disables the counter") {
  BudgetMonitor m;
  m.set_budget(Stage::detector, 0.5e-3);  // a tenth of the seed budget
  m.set_budget(Stage::pnp, 0.0);
  StageTimes t;
  t.set(Stage::detector, 1e-3);
  t.set(Stage::pnp, 1.0);
  m.record(t);
  CHECK(m.overruns(Stage::detector) == 1);
  CHECK(m.overruns(Stage::pnp) == 0);
  m.reset();
  CHECK(m.ticks() == 0);
  CHECK(m.overruns(Stage::detector) == 0);
  CHECK(m.budget_of(Stage::detector) == 0.5e-3);  // reset keeps the budgets
}

TEST_CASE("the monitor serialises to JSON with every stage, its budget and percentiles") {
  BudgetMonitor m;
  StageTimes t;
  t.set(Stage::detector, 2e-3);
  t.set(Stage::total, 3e-3);
  m.record(t);
  const nlohmann::json j = m;
  CHECK(j["ticks"] == 1);
  REQUIRE(j["stages"].size() == stage_count);
  CHECK(j["stages"]["detector"]["count"] == 1);
  CHECK(j["stages"]["detector"]["budget_s"].get<double>() == 5e-3);
  CHECK(j["stages"]["detector"]["max_s"].get<double>() == 2e-3);
  CHECK(j["stages"]["detector"]["p99_s"].get<double>() == m.stats(Stage::detector).p99_s);
  CHECK(j["stages"]["keypoints"]["count"] == 0);
  const nlohmann::json with_bins = budget_monitor_json(m, true);
  CHECK(with_bins["stages"]["total"]["bins"]["counts"].size() == LatencyHistogram::bin_count);
  CHECK(with_bins["stages"]["total"]["bins"]["counts"][LatencyHistogram::bin_index(3e-3)] == 1);
}

TEST_CASE("monitors merge: samples, overruns and ticks add up") {
  BudgetMonitor a, b;
  StageTimes t;
  t.set(Stage::detector, 6e-3);
  a.record(t);
  t.set(Stage::detector, 1e-3);
  b.record(t);
  b.record(t);
  a.merge(b);
  CHECK(a.ticks() == 3);
  CHECK(a.histogram(Stage::detector).count() == 3);
  CHECK(a.overruns(Stage::detector) == 1);
  CHECK(a.stats(Stage::detector).max_s == 6e-3);
}
