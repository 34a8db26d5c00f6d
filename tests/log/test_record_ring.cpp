#include "racetick/log/detail/record_ring.hpp"

#include <cstdint>
#include <thread>
#include <vector>

#include "support/catch.hpp"

using racetick::detail::RecordRing;

TEST_CASE("record ring: full at capacity, a freed slot is reused for the next position", "[log]") {
  RecordRing<int> ring(3);
  for (int v : {10, 11, 12}) {
    REQUIRE(ring.in_flight() < ring.capacity());
    ring.next() = v;
    ring.publish();
  }
  CHECK(ring.in_flight() == 3);
  CHECK(ring.waiting() == 3);
  CHECK(ring.head() == 3);

  int* front = ring.front();
  REQUIRE(front != nullptr);
  CHECK(*front == 10);
  ring.pop();
  CHECK(ring.in_flight() == 2);
  // Position 3 is the slot position 0 had.
  CHECK(&ring.next() == &ring.at(0));
  ring.next() = 13;
  ring.publish();

  std::vector<int> seen;
  while (int* f = ring.front()) {
    seen.push_back(*f);
    ring.pop();
  }
  CHECK(seen == std::vector<int>{11, 12, 13});
  CHECK(ring.waiting() == 0);
  CHECK(ring.front() == nullptr);
}

TEST_CASE("record ring: wait_until_consumed returns once the consumer passed the position", "[log]") {
  RecordRing<int> ring(2);
  ring.next() = 1;
  ring.publish();
  std::thread consumer([&] {
    while (ring.front() == nullptr) std::this_thread::yield();
    ring.pop();
  });
  ring.wait_until_consumed(ring.head());
  CHECK(ring.waiting() == 0);
  consumer.join();
}

TEST_CASE("record ring: a producer and a consumer thread pass every value once, in order", "[log]") {
  constexpr std::uint64_t count = 5000;
  RecordRing<std::uint64_t> ring(4);
  std::vector<std::uint64_t> got;
  got.reserve(count);
  std::thread consumer([&] {
    while (got.size() < count) {
      if (std::uint64_t* v = ring.front()) {
        got.push_back(*v);
        ring.pop();
      } else {
        std::this_thread::yield();
      }
    }
  });
  for (std::uint64_t i = 0; i < count; ++i) {
    ring.wait_for_room();
    ring.next() = i * 7 + 1;
    ring.publish();
  }
  consumer.join();
  REQUIRE(got.size() == count);
  bool in_order = true;
  for (std::uint64_t i = 0; i < count; ++i) in_order = in_order && got[i] == i * 7 + 1;
  CHECK(in_order);
}
