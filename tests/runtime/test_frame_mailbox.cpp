#include "racetick/runtime/frame_mailbox.hpp"

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "racetick/runtime/seqlock.hpp"
#include "racetick/runtime/spsc_queue.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {
// A frame whose every pixel byte is (id + row) % 251, with a padded stride.
struct TestFrame {
  int w, h;
  std::size_t stride;
  std::vector<std::uint8_t> bytes;
  TestFrame(int width, int height, std::size_t pad)
      : w(width),
        h(height),
        stride(static_cast<std::size_t>(width) * 3 + pad),
        bytes(stride * static_cast<std::size_t>(height), 0) {}
  ImageView view(std::int64_t id) {
    for (int y = 0; y < h; ++y) {
      for (std::size_t x = 0; x < static_cast<std::size_t>(w) * 3; ++x) {
        bytes[static_cast<std::size_t>(y) * stride + x] = static_cast<std::uint8_t>((id + y) % 251);
      }
    }
    return ImageView{bytes.data(), w, h, stride, id, 0.01 * static_cast<double>(id)};
  }
};

bool slot_matches(const FrameSlot& s) {
  for (int y = 0; y < s.height_px; ++y) {
    const ImageView v = s.view();
    for (int x = 0; x < s.width_px * 3; ++x) {
      if (v.row(y)[x] != static_cast<std::uint8_t>((s.frame_id + y) % 251)) return false;
    }
  }
  return true;
}
}  // namespace

TEST_CASE("the mailbox keeps only the newest frame and counts every stale one it drops") {
  FrameMailbox box(16, 8);
  TestFrame f(16, 8, 5);
  CHECK(box.take() == nullptr);
  for (std::int64_t id = 1; id <= 5; ++id) REQUIRE(box.push(f.view(id)));
  CHECK(box.has_fresh());
  const FrameSlot* s = box.take();
  REQUIRE(s != nullptr);
  CHECK(s->frame_id == 5);
  CHECK(s->t_capture_s == Approx(0.05));
  CHECK(slot_matches(*s));  // copied row by row out of the padded stride
  CHECK(s->view().stride_bytes == 16 * 3);
  CHECK(box.take() == nullptr);  // nothing new: not handed out twice
  FrameMailboxCounters c = box.counters();
  CHECK(c.published == 5);
  CHECK(c.consumed == 1);
  CHECK(c.dropped == 4);

  // Taken frames are not dropped: push, take, push, take drops nothing.
  REQUIRE(box.push(f.view(6)));
  REQUIRE(box.take()->frame_id == 6);
  REQUIRE(box.push(f.view(7)));
  REQUIRE(box.push(f.view(8)));
  c = box.counters();
  CHECK(c.dropped == 5);
  CHECK(c.published == c.consumed + c.dropped + (box.has_fresh() ? 1 : 0));
}

TEST_CASE("a taken slot stays intact while the producer keeps publishing") {
  FrameMailbox box(4, 4);
  TestFrame f(4, 4, 0);
  box.push(f.view(1));
  const FrameSlot* held = box.take();
  for (std::int64_t id = 2; id < 10; ++id) box.push(f.view(id));
  CHECK(held->frame_id == 1);
  CHECK(slot_matches(*held));
  CHECK(box.take()->frame_id == 9);
}

TEST_CASE("frames larger than the buffers, and empty views, are rejected and counted") {
  FrameMailbox box(8, 8);
  TestFrame big(9, 8, 0);
  CHECK_FALSE(box.push(big.view(1)));
  CHECK_FALSE(box.push(ImageView{}));
  CHECK(box.counters().rejected == 2);
  CHECK(box.counters().published == 0);
  CHECK_FALSE(box.has_fresh());
}

TEST_CASE("the zero-copy path publishes a slot the producer filled in place, with telemetry") {
  FrameMailbox box(8, 4);
  FrameSlot& w = box.write_slot();
  REQUIRE(w.pixels.size() == 8 * 4 * 3);
  w.width_px = 8;
  w.height_px = 4;
  w.frame_id = 42;
  w.pixels[0] = 7;
  w.telemetry.t_s = 3.5;
  w.has_telemetry = true;
  box.publish();
  const FrameSlot* s = box.take();
  REQUIRE(s != nullptr);
  CHECK(s->frame_id == 42);
  CHECK(s->pixels[0] == 7);
  CHECK(s->has_telemetry);
  CHECK(s->telemetry.t_s == 3.5);
}

TEST_CASE("under two threads: no torn frame, ids only increase, and the counts add up exactly") {
  FrameMailbox box(8, 4);
  constexpr std::int64_t n = 20000;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    TestFrame f(8, 4, 3);
    for (std::int64_t id = 1; id <= n; ++id) box.push(f.view(id));
    done.store(true);
  });
  std::int64_t last = 0;
  std::uint64_t taken = 0;
  bool torn = false, backwards = false;
  while (!done.load() || box.has_fresh()) {
    if (const FrameSlot* s = box.take()) {
      ++taken;
      torn = torn || !slot_matches(*s);
      backwards = backwards || s->frame_id <= last;
      last = s->frame_id;
    }
  }
  producer.join();
  CHECK_FALSE(torn);
  CHECK_FALSE(backwards);
  CHECK(last == n);  // the newest frame always arrives
  const FrameMailboxCounters c = box.counters();
  CHECK(c.published == static_cast<std::uint64_t>(n));
  CHECK(c.consumed == taken);
  CHECK(c.published == c.consumed + c.dropped);
}

TEST_CASE("the SPSC queue is FIFO across threads and counts overflows when full") {
  SpscQueue<std::int64_t, 64> q;
  for (int i = 0; i < 64; ++i) REQUIRE(q.push(i));
  CHECK_FALSE(q.push(64));
  CHECK(q.overflows() == 1);
  std::int64_t v = -1;
  for (int i = 0; i < 64; ++i) {
    REQUIRE(q.pop(v));
    CHECK(v == i);
  }
  CHECK_FALSE(q.pop(v));

  constexpr std::int64_t n = 20000;
  std::thread producer([&] {
    for (std::int64_t i = 0; i < n;) {
      if (q.push(i)) {
        ++i;
      } else {
        std::this_thread::yield();  // full: let the consumer run (2 shared cores)
      }
    }
  });
  std::int64_t expected = 0;
  bool in_order = true;
  while (expected < n) {
    if (q.pop(v)) {
      in_order = in_order && v == expected;
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  CHECK(in_order);
}

TEST_CASE("seqlock readers always see a value the writer stored whole") {
  struct Triple {
    double a = 0.0, b = 0.0, c = 0.0;
    std::uint64_t n = 0;
  };
  SeqLock<Triple> lock;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= 100000; ++i) {
      const double x = static_cast<double>(i);
      lock.store(Triple{x, 2.0 * x, -x, i});
    }
    done.store(true);
  });
  bool consistent = true, monotonic = true;
  std::uint64_t last = 0;
  while (!done.load()) {
    const Triple t = lock.load();
    const double x = static_cast<double>(t.n);
    consistent = consistent && t.a == x && t.b == 2.0 * x && t.c == -x;
    monotonic = monotonic && t.n >= last;
    last = t.n;
  }
  writer.join();
  CHECK(consistent);
  CHECK(monotonic);
  CHECK(lock.load().n == 100000);
  CHECK(lock.version() == 100001);
}
