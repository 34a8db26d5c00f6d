#include "racetick/log/detail/idle_backoff.hpp"

#include <chrono>
#include <vector>

#include "support/catch.hpp"

using racetick::detail::IdleBackoff;
using std::chrono::nanoseconds;

TEST_CASE("idle back-off: max / 16, doubling, capped at max; reset starts again", "[log]") {
  // 1.5 ms: 93 750 ns, then 187 500, 375 000, 750 000, and 1 500 000 from then on.
  IdleBackoff b(0.0015);
  CHECK(b.max_sleep() == nanoseconds(1500000));
  std::vector<long long> sleeps;
  for (int i = 0; i < 4; ++i) {
    sleeps.push_back(b.next_sleep().count());
    // Sleeping is what doubles it; the real sleeps here add up to under 3 ms.
    b.sleep();
  }
  CHECK(sleeps == std::vector<long long>{93750, 187500, 375000, 750000});
  CHECK(b.next_sleep() == nanoseconds(1500000));
  b.sleep();
  CHECK(b.next_sleep() == nanoseconds(1500000));
  b.reset();
  CHECK(b.next_sleep() == nanoseconds(93750));
}

TEST_CASE("idle back-off: a max that 16 does not divide starts truncated and still caps at max", "[log]") {
  // 1 us = 1000 ns: 1000 / 16 = 62 (integer nanoseconds), 124, 248, 496, 992, then capped at 1000.
  IdleBackoff b(1e-6);
  std::vector<long long> sleeps;
  for (int i = 0; i < 6; ++i) {
    sleeps.push_back(b.next_sleep().count());
    b.sleep();
  }
  CHECK(sleeps == std::vector<long long>{62, 124, 248, 496, 992, 1000});
}
