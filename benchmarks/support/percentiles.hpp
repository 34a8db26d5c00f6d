// Exact percentiles of a benchmark's samples (all of them kept, sorted once): the sample at rank
// floor(q * (n - 1)), so p100 is the maximum.
#pragma once

#include <algorithm>
#include <cstddef>
#include <numeric>
#include <vector>

namespace racetick::bench {

/// `sorted` ascending and not empty; q in [0, 1].
inline double percentile_of_sorted(const std::vector<double>& sorted, double q) {
  return sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
}

/// The sample at quantile q (0 for no samples).
inline double percentile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0.0;
  std::sort(samples.begin(), samples.end());
  return percentile_of_sorted(samples, q);
}

struct Percentiles {
  double p50 = 0.0, p99 = 0.0, max = 0.0, mean = 0.0;
};

/// p50, p99, max and mean of `samples` (all zero for no samples).
inline Percentiles percentiles(std::vector<double> samples) {
  Percentiles p;
  if (samples.empty()) return p;
  std::sort(samples.begin(), samples.end());
  p.p50 = percentile_of_sorted(samples, 0.5);
  p.p99 = percentile_of_sorted(samples, 0.99);
  p.max = samples.back();
  p.mean = std::accumulate(samples.begin(), samples.end(), 0.0) / static_cast<double>(samples.size());
  return p;
}

}  // namespace racetick::bench
