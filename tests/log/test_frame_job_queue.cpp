#include "racetick/log/detail/frame_job_queue.hpp"

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "support/catch.hpp"

using racetick::detail::FrameJobQueue;

TEST_CASE("frame job queue: jobs are claimed oldest first, then it reports empty", "[log]") {
  FrameJobQueue q(4);
  std::uint64_t job = 0;
  CHECK(q.try_claim(job) == FrameJobQueue::Claim::empty);
  CHECK(q.all_claimed());
  q.push(7);
  q.push(3);
  CHECK_FALSE(q.all_claimed());
  REQUIRE(q.try_claim(job) == FrameJobQueue::Claim::won);
  CHECK(job == 7);
  REQUIRE(q.try_claim(job) == FrameJobQueue::Claim::won);
  CHECK(job == 3);
  CHECK(q.try_claim(job) == FrameJobQueue::Claim::empty);
  CHECK(q.all_claimed());
  // Wraps around its capacity.
  for (std::uint64_t k = 10; k < 14; ++k) q.push(k);
  for (std::uint64_t k = 10; k < 14; ++k) {
    REQUIRE(q.try_claim(job) == FrameJobQueue::Claim::won);
    CHECK(job == k);
  }
}

TEST_CASE("frame job queue: four consumers claim every job exactly once", "[log]") {
  constexpr std::uint64_t count = 20000;
  constexpr std::size_t capacity = 8;
  FrameJobQueue q(capacity);
  std::vector<std::atomic<int>> claims(count);
  std::atomic<std::uint64_t> claimed{0};
  std::atomic<bool> done{false};
  std::vector<std::thread> consumers;
  for (int t = 0; t < 4; ++t) {
    consumers.emplace_back([&] {
      std::uint64_t job = 0;
      while (!done.load(std::memory_order_acquire) || !q.all_claimed()) {
        if (q.try_claim(job) == FrameJobQueue::Claim::won) {
          claims[job].fetch_add(1, std::memory_order_release);
          claimed.fetch_add(1, std::memory_order_release);
        } else {
          std::this_thread::yield();
        }
      }
    });
  }
  for (std::uint64_t i = 0; i < count; ++i) {
    // The caller's contract: job i reuses the slot of job i - capacity, which must have been read.
    // (Counting handled jobs is not enough: one consumer can still be reading an older slot.)
    if (i >= capacity) {
      while (claims[i - capacity].load(std::memory_order_acquire) == 0) std::this_thread::yield();
    }
    q.push(i);
  }
  done.store(true, std::memory_order_release);
  for (auto& t : consumers) t.join();
  int once = 0;
  for (const auto& c : claims) once += c.load() == 1 ? 1 : 0;
  CHECK(once == static_cast<int>(count));
  CHECK(claimed.load() == count);
}
